/* A rectangle's coverage in C: planners.coverage.rectangle_coverage, step for step.
 *
 * Nearly every cell of a building is a rectangle, and its paths are a few dozen points: in Python
 * the work is all interpreter overhead. This builds the same two open paths (line 0 from either
 * end) and the same closed paths from each door, with the same arithmetic in the same order
 * (lengths are sqrt(dx * dx + dy * dy), built without fused multiply-adds; a distance rounded to 9
 * decimals as Python's round() does), so both give the same points bit for bit; tests compare
 * them on random rectangles.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double x, y;
} P;

typedef struct {
    P *v;
    Py_ssize_t n, cap;
} Vec;

static int vpush(Vec *a, double x, double y) {
    if (a->n == a->cap) {
        Py_ssize_t cap = a->cap ? 2 * a->cap : 32;
        P *v = (P *)realloc(a->v, (size_t)cap * sizeof(P));
        if (!v) return -1;
        a->v = v;
        a->cap = cap;
    }
    a->v[a->n].x = x;
    a->v[a->n].y = y;
    a->n++;
    return 0;
}

static void vfree(Vec *a) {
    free(a->v);
    a->v = NULL;
    a->n = a->cap = 0;
}

static inline double norm(double x, double y) { return sqrt(x * x + y * y); }

/* Python's min(a, b) and max(a, b): the first unless the second is smaller (larger). */
static inline double pmin(double a, double b) { return b < a ? b : a; }
static inline double pmax(double a, double b) { return b > a ? b : a; }

/* round(x, 9) as Python rounds: the nearest decimal of 9 places, read back. From 2**43 on, a
 * double is a multiple of 2**-9 = 0.001953125, which has 9 decimals: round() gives it back. */
static double round9(double x) {
    if (!(fabs(x) < 0x1p43)) return x;
    char buf[64];
    snprintf(buf, sizeof buf, "%.9f", x);
    return strtod(buf, NULL);
}

/* coverage._span: the first and last depth and the number of lines (a whole number, as a double:
 * Python's int, exact while below 2**53; callers check it before they count with it). */
static double span(double width, double spacing, int lo_shared, int hi_shared, double *a_out, double *b_out) {
    double a = lo_shared ? spacing : 0.0;
    double b = hi_shared ? width - spacing : width;
    if (a > b) {
        a = b = lo_shared && hi_shared ? width / 2 : (lo_shared ? width : 0.0);
    }
    if (a_out) *a_out = a;
    if (b_out) *b_out = b;
    return ceil((b - a) / spacing - 1e-9) + 1;
}

/* coverage._loop_cut */
static double loop_cut(double spacing, double gap) {
    double h = spacing / 2;
    double half = gap / 2;
    return half < h - 1e-9 ? h + sqrt((h - half) * (h + half)) : h;
}

/* coverage._rectangle_loop_cost */
static double loop_cost(double n, double d, double width, double spacing, double turn) {
    double gap = width / (n - 1);
    double shrt = d - pmin(loop_cut(spacing, gap), d);
    return (2 * (n - 1)) * gap + 2 * d + (n - 2 + fmod(n, 2)) * shrt + turn * (n - 1);
}

/* coverage._rectangle_bases */
static void bases(const double *ln, double spacing, double turn, unsigned shared, int *base, int *loop_base) {
    double cost[2], odd[2];
    for (int i = 0; i < 2; i++) {
        double a, b;
        double n = span(ln[i + 1], spacing, (shared >> i) & 1, (shared >> (i + 2)) & 1, &a, &b);
        cost[i] = n * ln[i] + b - a + turn * (n - 1);
    }
    for (int i = 0; i < 2; i++) {
        double n = span(ln[i + 1], spacing, 0, 0, NULL, NULL);
        odd[i] = n * ln[i] + ln[i + 1] + turn * (n - 1) + (fmod(n, 2) != 0 ? ln[i] : 0.0);
    }
    *base = cost[0] <= cost[1] ? 0 : 1;
    *loop_base = odd[0] <= odd[1] ? 0 : 1;
}

/* rectangle_coverage's lines(): the ends of the lines along side i (lo on side i, hi on the
 * opposite one) and their direction. */
static int lines(const P *p, const double *ln, int i, int extra, unsigned sides, double spacing, Vec *lo, Vec *hi, P *u) {
    double ax = p[i].x, ay = p[i].y, bx = p[i + 1].x, by = p[i + 1].y, cx = p[(i + 2) % 4].x, cy = p[(i + 2) % 4].y;
    double ux = (bx - ax) / ln[i], uy = (by - ay) / ln[i];
    double nx = -uy, ny = ux;
    double width = (cx - bx) * nx + (cy - by) * ny;
    double a, b;
    double count = span(width, spacing, (sides >> i) & 1, (sides >> (i + 2)) & 1, &a, &b) + extra;
    if (!(count <= 10000000)) {
        PyObject *v = PyFloat_FromDouble(count);
        if (v) {
            PyErr_Format(PyExc_ValueError, "%R sweep lines in one rectangle: the spacing is too small", v);
            Py_DECREF(v);
        }
        return -1;
    }
    Py_ssize_t n = (Py_ssize_t)count;
    u->x = ux;
    u->y = uy;
    if (n < 2) {
        if (vpush(lo, ax + a * nx, ay + a * ny) < 0 || vpush(hi, bx + a * nx, by + a * ny) < 0) goto nomem;
        return 0;
    }
    double step = (b - a) / (double)(n - 1);
    for (Py_ssize_t j = 0; j < n; j++) {
        double o = j < n - 1 ? a + (double)j * step : b;
        if (vpush(lo, ax + o * nx, ay + o * ny) < 0 || vpush(hi, bx + o * nx, by + o * ny) < 0) goto nomem;
    }
    return 0;
nomem:
    PyErr_NoMemory();
    return -1;
}

/* _Sweep._loop_order: indices into near + far + short. */
static Py_ssize_t loop_order(Py_ssize_t n, const Py_ssize_t *idx, Py_ssize_t *order) {
    Py_ssize_t m = 0;
    for (Py_ssize_t q = n - 1; q >= 0; q--) order[m++] = idx[q];
    order[m++] = n + idx[0];
    int on_far = 1;
    if (n % 2) {
        order[m++] = 2 * n + idx[0];
        on_far = 0;
    }
    for (Py_ssize_t q = 1; q < n; q++) {
        Py_ssize_t k = idx[q];
        if (on_far) {
            order[m++] = n + k;
            order[m++] = q == n - 1 ? k : 2 * n + k;
        } else {
            order[m++] = 2 * n + k;
            order[m++] = n + k;
        }
        on_far = !on_far;
    }
    return m;
}

/* coverage.nearest_on_points */
static void nearest(const Vec *pts, double px, double py, Py_ssize_t *j_out, P *q_out, double *d_out) {
    double best = INFINITY;
    Py_ssize_t bj = 0;
    P bq = pts->v[0];
    for (Py_ssize_t j = 0; j + 1 < pts->n; j++) {
        double ax = pts->v[j].x, ay = pts->v[j].y, bx = pts->v[j + 1].x, by = pts->v[j + 1].y;
        double dx = bx - ax, dy = by - ay;
        double t = ((px - ax) * dx + (py - ay) * dy) / pmax(dx * dx + dy * dy, 1e-24);
        t = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
        double fx = ax + dx * t, fy = ay + dy * t;
        double d = norm(fx - px, fy - py);
        if (d < best) {
            best = d;
            bj = j;
            bq.x = fx;
            bq.y = fy;
        }
    }
    *j_out = bj;
    *q_out = bq;
    *d_out = best;
}

/* coverage._clean_xy with its default tolerance: repeats and straight-run points dropped. */
static int clean_xy(const Vec *pts, Vec *out) {
    const double tol = 1e-9;
    Vec p = {0};
    int rc = -1;
    if (vpush(&p, pts->v[0].x, pts->v[0].y) < 0) goto done;
    for (Py_ssize_t i = 0; i + 1 < pts->n; i++) {
        P a = pts->v[i], b = pts->v[i + 1];
        if (norm(b.x - a.x, b.y - a.y) > tol && vpush(&p, b.x, b.y) < 0) goto done;
    }
    if (vpush(out, p.v[0].x, p.v[0].y) < 0) goto done;
    for (Py_ssize_t i = 0; i + 2 < p.n; i++) {
        P a = p.v[i], b = p.v[i + 1], c = p.v[i + 2];
        double abx = b.x - a.x, aby = b.y - a.y, bcx = c.x - b.x, bcy = c.y - b.y;
        double scale = norm(abx, aby) * norm(bcx, bcy);
        if (!(fabs(abx * bcy - aby * bcx) <= tol * pmax(scale, tol) && abx * bcx + aby * bcy > 0)) {
            if (vpush(out, b.x, b.y) < 0) goto done;
        }
    }
    if (p.n > 1 && vpush(out, p.v[p.n - 1].x, p.v[p.n - 1].y) < 0) goto done;
    rc = 0;
done:
    vfree(&p);
    if (rc < 0) PyErr_NoMemory();
    return rc;
}

/* coverage._rectangle_loop: the closed path over the lines lo -> hi that starts and ends nearest
 * to the door's middle (mx, my). */
static int rectangle_loop(const Vec *lo, const Vec *hi, double spacing, double mx, double my, Vec *out) {
    Py_ssize_t n = lo->n;
    if (n < 2) {
        if (vpush(out, lo->v[0].x, lo->v[0].y) < 0 || vpush(out, hi->v[0].x, hi->v[0].y) < 0 || vpush(out, lo->v[0].x, lo->v[0].y) < 0) {
            PyErr_NoMemory();
            return -1;
        }
        return 0;
    }
    double d = norm(hi->v[0].x - lo->v[0].x, hi->v[0].y - lo->v[0].y);
    double cut = loop_cut(spacing, norm(lo->v[1].x - lo->v[0].x, lo->v[1].y - lo->v[0].y));
    double f = pmin(cut, d) / (d > 1e-12 ? d : 1.0);
    int rc = -1;
    P *pts = (P *)malloc((size_t)(3 * n) * sizeof(P));
    Py_ssize_t *idx = (Py_ssize_t *)malloc((size_t)n * sizeof(Py_ssize_t));
    Py_ssize_t *order = (Py_ssize_t *)malloc((size_t)(3 * n + 1) * sizeof(Py_ssize_t));
    Vec raw = {0}, best_raw = {0}, tmp = {0};
    double best_d = 0.0;
    int have = 0;
    Py_ssize_t best_j = 0;
    P best_q = {0.0, 0.0};
    if (!pts || !idx || !order) goto nomem;
    for (int plus_side = 0; plus_side < 2; plus_side++) {
        const Vec *nr = plus_side ? hi : lo, *fr = plus_side ? lo : hi;
        double dx = fr->v[0].x - nr->v[0].x, dy = fr->v[0].y - nr->v[0].y;
        for (Py_ssize_t k = 0; k < n; k++) {
            pts[k] = nr->v[k];
            pts[n + k] = fr->v[k];
            pts[2 * n + k].x = nr->v[k].x + dx * f;
            pts[2 * n + k].y = nr->v[k].y + dy * f;
        }
        for (int rev = 0; rev < (n % 2 ? 2 : 1); rev++) {
            for (Py_ssize_t k = 0; k < n; k++) idx[k] = rev ? n - 1 - k : k;
            Py_ssize_t m = loop_order(n, idx, order);
            raw.n = 0;
            if (vpush(&raw, pts[order[0]].x, pts[order[0]].y) < 0) goto nomem;
            for (Py_ssize_t k = n - 1; k < m; k++) {
                if (vpush(&raw, pts[order[k]].x, pts[order[k]].y) < 0) goto nomem;
            }
            Py_ssize_t j;
            P q;
            double dist;
            nearest(&raw, mx, my, &j, &q, &dist);
            dist = round9(dist);
            if (!have || dist < best_d) {
                have = 1;
                best_d = dist;
                best_j = j;
                best_q = q;
                Vec t = best_raw;  /* keep this raw, reuse the old buffer for the next */
                best_raw = raw;
                raw = t;
            }
            if (dist == 0.0) break;
        }
        if (have && best_d == 0.0) break;
    }
    /* out = [q, *raw[j + 1:], *raw[1:j + 1], q] */
    Vec *dst = d <= cut + 1e-9 ? &tmp : out;
    if (vpush(dst, best_q.x, best_q.y) < 0) goto nomem;
    for (Py_ssize_t k = best_j + 1; k < best_raw.n; k++) {
        if (vpush(dst, best_raw.v[k].x, best_raw.v[k].y) < 0) goto nomem;
    }
    for (Py_ssize_t k = 1; k <= best_j; k++) {
        if (vpush(dst, best_raw.v[k].x, best_raw.v[k].y) < 0) goto nomem;
    }
    if (vpush(dst, best_q.x, best_q.y) < 0) goto nomem;
    if (dst == &tmp) {
        if (clean_xy(&tmp, out) < 0) goto done;
    } else {
        /* every other vertex is a corner: only the start may fall on a neighbour */
        if (norm(out->v[1].x - best_q.x, out->v[1].y - best_q.y) <= 1e-9) {
            memmove(out->v + 1, out->v + 2, (size_t)(out->n - 2) * sizeof(P));
            out->n--;
        }
        if (out->n > 2 && norm(out->v[out->n - 2].x - best_q.x, out->v[out->n - 2].y - best_q.y) <= 1e-9) {
            out->v[out->n - 2] = out->v[out->n - 1];
            out->n--;
        }
    }
    out->v[out->n - 1] = best_q;
    rc = 0;
    goto done;
nomem:
    PyErr_NoMemory();
done:
    free(pts);
    free(idx);
    free(order);
    vfree(&raw);
    vfree(&best_raw);
    vfree(&tmp);
    return rc;
}

static double length_of(const Vec *a) {
    double s = 0.0;
    for (Py_ssize_t i = 0; i + 1 < a->n; i++) s += norm(a->v[i + 1].x - a->v[i].x, a->v[i + 1].y - a->v[i].y);
    return s;
}

static PyObject *points_tuple(const P *v, Py_ssize_t n) {
    PyObject *out = PyTuple_New(n);
    if (!out) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *xy = Py_BuildValue("(dd)", v[i].x, v[i].y);
        if (!xy) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, xy);
    }
    return out;
}

/* Sequences are read from immutable copies (tuples): converting an item may run Python code (its
 * __float__), which must not change them under us. */
static int read_point(PyObject *obj, P *p, const char *what) {
    PyObject *fast = PySequence_Tuple(obj);
    if (!fast) return -1;
    int rc = -1;
    if (PyTuple_GET_SIZE(fast) != 2) {
        PyErr_Format(PyExc_ValueError, "%s: a point is two numbers", what);
        goto done;
    }
    p->x = PyFloat_AsDouble(PyTuple_GET_ITEM(fast, 0));
    if (p->x == -1.0 && PyErr_Occurred()) goto done;
    p->y = PyFloat_AsDouble(PyTuple_GET_ITEM(fast, 1));
    if (p->y == -1.0 && PyErr_Occurred()) goto done;
    rc = 0;
done:
    Py_DECREF(fast);
    return rc;
}

PyDoc_STRVAR(rectangle_doc,
"rectangle(ring, spacing, turn_cost, doors, shared) -> (p0, p1, direction, loops, loop_lines, loop_direction, length, loop_lengths)\n\n"
"coverage.rectangle_coverage's paths of the rectangle ring (four corners, counter-clockwise):\n"
"the two open paths as tuples of (x, y), the lines' direction, a closed path per door ((a, b)\n"
"pairs), the loops' line count and direction, the open paths' length and the loops' lengths.\n"
"shared: the sides left to the neighbours, as bits (1 << side).");

static PyObject *rectangle(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *ring_obj, *doors_obj;
    double spacing, turn;
    unsigned int shared;
    if (!PyArg_ParseTuple(args, "OddOI", &ring_obj, &spacing, &turn, &doors_obj, &shared)) return NULL;
    if (!(spacing > 0.0) || !isfinite(spacing)) {
        PyErr_Format(PyExc_ValueError, "spacing %R is not a positive number", PyTuple_GET_ITEM(args, 1));
        return NULL;
    }
    P p[4];
    PyObject *ring = PySequence_Tuple(ring_obj);
    if (!ring) return NULL;
    if (PyTuple_GET_SIZE(ring) != 4) {
        Py_DECREF(ring);
        PyErr_SetString(PyExc_ValueError, "ring: a rectangle has four corners");
        return NULL;
    }
    for (int i = 0; i < 4; i++) {
        if (read_point(PyTuple_GET_ITEM(ring, i), &p[i], "ring") < 0) {
            Py_DECREF(ring);
            return NULL;
        }
    }
    Py_DECREF(ring);
    double ln[4];
    for (int i = 0; i < 4; i++) {
        ln[i] = norm(p[(i + 1) % 4].x - p[i].x, p[(i + 1) % 4].y - p[i].y);
        if (!(ln[i] > 0.0) || !isfinite(ln[i])) {
            PyObject *v = PyFloat_FromDouble(ln[i]);
            if (v) {
                PyErr_Format(PyExc_ValueError, "ring: side %d is %R m long", i, v);
                Py_DECREF(v);
            }
            return NULL;
        }
    }
    PyObject *doors = PySequence_Tuple(doors_obj);
    if (!doors) return NULL;
    Py_ssize_t nd = PyTuple_GET_SIZE(doors);
    PyObject *result = NULL, *loops = NULL, *loop_lengths = NULL, *t0 = NULL, *t1 = NULL;
    Vec lo = {0}, hi = {0}, p0 = {0}, p1 = {0}, llo = {0}, lhi = {0}, lp = {0};
    int base, loop_base;
    bases(ln, spacing, turn, shared, &base, &loop_base);
    P u, loop_u;
    if (lines(p, ln, base, 0, shared, spacing, &lo, &hi, &u) < 0) goto done;
    for (Py_ssize_t j = 0; j < lo.n; j++) {
        P a = lo.v[j], b = hi.v[j];
        int even = j % 2 == 0;
        if (vpush(&p0, even ? a.x : b.x, even ? a.y : b.y) < 0 || vpush(&p0, even ? b.x : a.x, even ? b.y : a.y) < 0 ||
            vpush(&p1, even ? b.x : a.x, even ? b.y : a.y) < 0 || vpush(&p1, even ? a.x : b.x, even ? a.y : b.y) < 0) {
            PyErr_NoMemory();
            goto done;
        }
    }
    double length = length_of(&p0);
    loop_u = u;
    Py_ssize_t loop_lines = lo.n;
    loops = PyTuple_New(nd);
    loop_lengths = PyTuple_New(nd);
    if (!loops || !loop_lengths) goto done;
    if (nd) {
        double n0 = span(ln[loop_base + 1], spacing, 0, 0, NULL, NULL);
        int extra = n0 >= 2 && loop_cost(n0 + 1, ln[loop_base], ln[loop_base + 1], spacing, turn) <
                                    loop_cost(n0, ln[loop_base], ln[loop_base + 1], spacing, turn) - 1e-9
                         ? 1
                         : 0;
        if (lines(p, ln, loop_base, extra, 0, spacing, &llo, &lhi, &loop_u) < 0) goto done;
        loop_lines = llo.n;
        for (Py_ssize_t k = 0; k < nd; k++) {
            PyObject *door = PySequence_Tuple(PyTuple_GET_ITEM(doors, k));
            if (!door) goto done;
            P a, b;
            int bad = PyTuple_GET_SIZE(door) != 2 || read_point(PyTuple_GET_ITEM(door, 0), &a, "doors") < 0 ||
                      read_point(PyTuple_GET_ITEM(door, 1), &b, "doors") < 0;
            Py_DECREF(door);
            if (bad) {
                if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "doors: a door is two points");
                goto done;
            }
            lp.n = 0;
            if (rectangle_loop(&llo, &lhi, spacing, (a.x + b.x) / 2, (a.y + b.y) / 2, &lp) < 0) goto done;
            PyObject *pts = points_tuple(lp.v, lp.n);
            PyObject *len = pts ? PyFloat_FromDouble(length_of(&lp)) : NULL;
            if (!pts || !len) {
                Py_XDECREF(pts);
                goto done;
            }
            PyTuple_SET_ITEM(loops, k, pts);
            PyTuple_SET_ITEM(loop_lengths, k, len);
        }
    }
    t0 = points_tuple(p0.v, p0.n);
    t1 = t0 ? points_tuple(p1.v, p1.n) : NULL;
    if (!t1) goto done;
    result = Py_BuildValue("(OO(dd)On(dd)dO)", t0, t1, u.x, u.y, loops, loop_lines, loop_u.x, loop_u.y, length, loop_lengths);
done:
    Py_XDECREF(t0);
    Py_XDECREF(t1);
    Py_XDECREF(loops);
    Py_XDECREF(loop_lengths);
    Py_DECREF(doors);
    vfree(&lo);
    vfree(&hi);
    vfree(&p0);
    vfree(&p1);
    vfree(&llo);
    vfree(&lhi);
    vfree(&lp);
    return result;
}

static PyMethodDef methods[] = {
    {"rectangle", rectangle, METH_VARARGS, rectangle_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "planners._coverage",
    .m_doc = "A rectangle's coverage in C (see planners.coverage.rectangle_coverage, its reference).",
    .m_size = -1,
    .m_methods = methods,
};

PyMODINIT_FUNC PyInit__coverage(void) { return PyModule_Create(&module); }
