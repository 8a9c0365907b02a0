/* The cuts of the cell decomposition in C: planners.cells._cut from its candidates on.
 *
 * Every reflex vertex has two candidate cuts, rays along its two edges. Python finds (1) where
 * each ray first meets the outline, in stages of growing reach, each stage a minimum over the
 * outline segments whose envelopes meet the ray's (an STR-tree query), (2) the crossings between
 * candidates whose envelopes meet, and (3) walks the vertices, shortest candidate first, cutting
 * each from the shorter of its candidates as far as the outline or an earlier cut. Each step is a
 * minimum over the segments or candidates whose envelopes meet: a uniform grid with the same
 * inclusive envelope test finds the same ones, and the arithmetic is the same, operation for
 * operation (compiled without fused multiply-adds), so the cuts are the same bit for bit.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double x0, y0, x1, y1;
} Box;

static inline Box box_of(double ax, double ay, double bx, double by) {
    Box b = {ax < bx ? ax : bx, ay < by ? ay : by, ax < bx ? bx : ax, ay < by ? by : ay};
    return b;
}

/* GEOS's Envelope::intersects: touching counts. */
static inline int meets(const Box *a, const Box *b) {
    return !(b->x0 > a->x1 || b->x1 < a->x0 || b->y0 > a->y1 || b->y1 < a->y0);
}

static inline double cross(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

/* A uniform grid of boxes: cell (i, j) lists the boxes that overlap it. Cell indices are a
 * monotone function of the coordinate, clamped to the grid, so two boxes that meet share a cell. */
typedef struct {
    double x0, y0, size;
    Py_ssize_t nx, ny;
    Py_ssize_t *start; /* nx * ny + 1 */
    int32_t *item;
    int32_t *stamp; /* per box: the query that saw it last */
    int32_t query;
} Grid;

static inline Py_ssize_t cell_of(double v, double v0, double size, Py_ssize_t n) {
    if (n == 1) return 0;
    double f = floor((v - v0) / size);
    return !(f >= 0) ? 0 : f >= (double)n ? n - 1 : (Py_ssize_t)f; /* nan: 0 */
}

static inline Py_ssize_t cell_x(const Grid *g, double x) { return cell_of(x, g->x0, g->size, g->nx); }
static inline Py_ssize_t cell_y(const Grid *g, double y) { return cell_of(y, g->y0, g->size, g->ny); }

static void grid_free(Grid *g) {
    free(g->start);
    free(g->item);
    free(g->stamp);
    memset(g, 0, sizeof(*g));
}

static int grid_build(Grid *g, const Box *boxes, Py_ssize_t n, const Box *area, double size) {
    memset(g, 0, sizeof(*g));
    g->x0 = area->x0;
    g->y0 = area->y0;
    g->size = size;
    double wx = ceil((area->x1 - area->x0) / size) + 1, wy = ceil((area->y1 - area->y0) / size) + 1;
    if (!(wx * wy <= 4e6)) wx = wy = 1, g->size = INFINITY;  /* degenerate extent: one cell */
    g->nx = (Py_ssize_t)wx;
    g->ny = (Py_ssize_t)wy;
    Py_ssize_t cells = g->nx * g->ny;
    g->start = (Py_ssize_t *)calloc((size_t)cells + 1, sizeof(Py_ssize_t));
    g->stamp = (int32_t *)calloc((size_t)(n ? n : 1), sizeof(int32_t));
    if (!g->start || !g->stamp) return -1;
    for (Py_ssize_t k = 0; k < n; k++) {
        Py_ssize_t i0 = cell_x(g, boxes[k].x0), i1 = cell_x(g, boxes[k].x1), j0 = cell_y(g, boxes[k].y0), j1 = cell_y(g, boxes[k].y1);
        for (Py_ssize_t j = j0; j <= j1; j++)
            for (Py_ssize_t i = i0; i <= i1; i++) g->start[j * g->nx + i + 1]++;
    }
    for (Py_ssize_t c = 0; c < cells; c++) g->start[c + 1] += g->start[c];
    g->item = (int32_t *)malloc((size_t)(g->start[cells] ? g->start[cells] : 1) * sizeof(int32_t));
    Py_ssize_t *fill = (Py_ssize_t *)malloc((size_t)cells * sizeof(Py_ssize_t));
    if (!g->item || !fill) {
        free(fill);
        return -1;
    }
    memcpy(fill, g->start, (size_t)cells * sizeof(Py_ssize_t));
    for (Py_ssize_t k = 0; k < n; k++) {
        Py_ssize_t i0 = cell_x(g, boxes[k].x0), i1 = cell_x(g, boxes[k].x1), j0 = cell_y(g, boxes[k].y0), j1 = cell_y(g, boxes[k].y1);
        for (Py_ssize_t j = j0; j <= j1; j++)
            for (Py_ssize_t i = i0; i <= i1; i++) g->item[fill[j * g->nx + i]++] = (int32_t)k;
    }
    free(fill);
    return 0;
}

/* The boxes of the grid that meet q (GEOS's inclusive test), each once, into found (room for
 * every box); their number. */
static Py_ssize_t grid_find(Grid *g, const Box *q, const Box *boxes, int32_t *found) {
    Py_ssize_t n = 0;
    g->query++;
    Py_ssize_t i0 = cell_x(g, q->x0), i1 = cell_x(g, q->x1), j0 = cell_y(g, q->y0), j1 = cell_y(g, q->y1);
    for (Py_ssize_t j = j0; j <= j1; j++) {
        for (Py_ssize_t i = i0; i <= i1; i++) {
            Py_ssize_t c = j * g->nx + i;
            for (Py_ssize_t m = g->start[c]; m < g->start[c + 1]; m++) {
                int32_t k = g->item[m];
                if (g->stamp[k] == g->query) continue;
                g->stamp[k] = g->query;
                if (meets(q, &boxes[k])) found[n++] = k;
            }
        }
    }
    return n;
}

/* ------------------------------------------------------------------ vertex keys */

typedef struct {
    int64_t x, y;
    int32_t i;
} Key;

static int key_cmp(const void *a, const void *b) {
    const Key *p = (const Key *)a, *q = (const Key *)b;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    if (p->y != q->y) return p->y < q->y ? -1 : 1;
    return p->i < q->i ? -1 : p->i > q->i;
}

/* A vertex's key, as np.round(v * 1e7).astype(np.int64) makes it: out of range (or nan), numpy's
 * cast gives INT64_MIN. */
static inline int64_t key_of_vertex(double v) { return fabs(v) < 0x1p63 ? llrint(v) : INT64_MIN; }

/* A cut end's key, as cells._key makes it (Python's exact int): out of range it matches no
 * vertex's key, but for -2**63 itself, which is INT64_MIN. Returns 0 for no match. */
static inline int key_of_end(double v, int64_t *out) {
    if (fabs(v) < 0x1p63) {
        *out = llrint(v);
        return 1;
    }
    if (v == -0x1p63) {
        *out = INT64_MIN;
        return 1;
    }
    return 0;
}

/* The vertex with this key (the last of equal ones, as a dict built in order keeps), or -1. */
static int32_t key_find(const Key *keys, Py_ssize_t n, int64_t x, int64_t y) {
    Py_ssize_t lo = 0, hi = n; /* first key > (x, y) */
    while (lo < hi) {
        Py_ssize_t mid = (lo + hi) / 2;
        if (keys[mid].x < x || (keys[mid].x == x && keys[mid].y <= y)) lo = mid + 1;
        else hi = mid;
    }
    if (lo > 0 && keys[lo - 1].x == x && keys[lo - 1].y == y) return keys[lo - 1].i;
    return -1;
}

/* cells._ccw_angle */
static inline double ccw_angle(double ax, double ay, double bx, double by) {
    double ang = atan2(ax * by - ay * bx, ax * bx + ay * by);
    return ang >= 0 ? ang : ang + 2 * M_PI;
}

/* How far candidate k (from o along d, its cut t so far) may go past candidate b, an earlier cut
 * (chosen[b]: its length, -inf: not made) that crosses it: the pass's step for one crossing. */
static inline double past(double t, const double *o, const double *d, const double *p, const double *pe, double tb_b, double chosen_b) {
    if (chosen_b == -INFINITY) return t; /* not made: -inf >= anything is false */
    double ex = pe[0] - p[0], ey = pe[1] - p[1];
    double wx = p[0] - o[0], wy = p[1] - o[1];
    double denom = cross(d[0], d[1], ex, ey);
    if (fabs(denom) <= 1e-12) return t;
    double ta = cross(wx, wy, ex, ey) / denom, sb = cross(wx, wy, d[0], d[1]) / denom;
    if (!(ta > 1e-7 && sb >= -1e-9 && sb <= 1 + 1e-9)) return t;
    double tba = sb * tb_b;
    return chosen_b >= tba - 1e-9 && ta < t ? ta : t;
}

/* The pairs of boxes that meet, as lists per box (CSR: pair[pstart[k] .. pstart[k + 1]]): a sweep
 * over the boxes sorted by their left side, each against those that start before it ends. For
 * boxes a grid would visit over and over (long diagonal ones that share many cells). */
static const Box *sweep_boxes;

static int by_left(const void *a, const void *b) {
    int32_t i = *(const int32_t *)a, j = *(const int32_t *)b;
    double x = sweep_boxes[i].x0, y = sweep_boxes[j].x0;
    return x < y ? -1 : x > y ? 1 : (i > j) - (i < j);
}

static int sweep_pairs(const Box *box, Py_ssize_t n, Py_ssize_t **pstart_out, int32_t **pair_out) {
    int32_t *idx = (int32_t *)malloc((size_t)(n ? n : 1) * sizeof(int32_t));
    Py_ssize_t *pstart = (Py_ssize_t *)calloc((size_t)n + 1, sizeof(Py_ssize_t));
    Py_ssize_t *fill = NULL;
    int32_t *pair = NULL;
    if (!idx || !pstart) goto fail;
    for (Py_ssize_t k = 0; k < n; k++) idx[k] = (int32_t)k;
    sweep_boxes = box;
    qsort(idx, (size_t)n, sizeof(int32_t), by_left);
    for (int pass = 0; pass < 2; pass++) {
        for (Py_ssize_t a = 0; a < n; a++) {
            const Box *p = &box[idx[a]];
            for (Py_ssize_t b = a + 1; b < n && box[idx[b]].x0 <= p->x1; b++) {
                const Box *q = &box[idx[b]];
                if (q->y0 > p->y1 || q->y1 < p->y0) continue;
                if (pass == 0) {
                    pstart[idx[a] + 1]++;
                    pstart[idx[b] + 1]++;
                } else {
                    pair[fill[idx[a]]++] = idx[b];
                    pair[fill[idx[b]]++] = idx[a];
                }
            }
        }
        if (pass == 0) {
            for (Py_ssize_t k = 0; k < n; k++) pstart[k + 1] += pstart[k];
            pair = (int32_t *)malloc((size_t)(pstart[n] ? pstart[n] : 1) * sizeof(int32_t));
            fill = (Py_ssize_t *)malloc((size_t)(n ? n : 1) * sizeof(Py_ssize_t));
            if (!pair || !fill) goto fail;
            memcpy(fill, pstart, (size_t)n * sizeof(Py_ssize_t));
        }
    }
    free(idx);
    free(fill);
    *pstart_out = pstart;
    *pair_out = pair;
    return 0;
fail:
    free(idx);
    free(pstart);
    free(fill);
    free(pair);
    return -1;
}

/* ------------------------------------------------------------------ the function */

/* Whether a buffer format is a native float64 ("d", "@d", "=d", or "<d" / ">d" as this machine is). */
static int native_double(const char *f) {
    const uint16_t one = 1;
    int little = *(const uint8_t *)&one == 1;
    if (f[0] == '@' || f[0] == '=' || f[0] == (little ? '<' : '>') || (!little && f[0] == '!')) f++;
    return strcmp(f, "d") == 0;
}

static int get_points(PyObject *obj, Py_buffer *b, Py_ssize_t *n, const char *what) {
    b->obj = NULL;
    if (PyObject_GetBuffer(obj, b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    const char *f = b->format ? b->format : "B";
    if (b->itemsize != 8 || !native_double(f) || b->ndim != 2 || b->shape[1] != 2 || ((uintptr_t)b->buf % 8) != 0) {
        PyErr_Format(PyExc_ValueError, "%s: float64 points (n x 2), C-contiguous", what);
        PyBuffer_Release(b);
        b->obj = NULL;
        return -1;
    }
    *n = b->len / 16;
    return 0;
}

PyDoc_STRVAR(cuts_doc,
"cuts(v, u, w, cd, seg_p, seg_q, reach, sweep_above=2e7) -> bytes\n\n"
"cells._cut's cuts from its candidates: v, u, w the reflex vertices and the vertices before and\n"
"after them, cd the candidates' unit directions (the incoming edges' for 0 .. nv - 1, then the\n"
"outgoing ones'), seg_p and seg_q the outline's segments, all float64 arrays of points. The\n"
"cuts, each as four float64 (from x, y, to x, y; overshooting by 1e-6 m), in the order made.\n"
"sweep_above: the candidates' crossings are found by a sweep instead of a grid when the grid would\n"
"visit more boxes than that (the same crossings; for tests).");

static PyObject *cuts(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *ov, *ou, *ow, *ocd, *op, *oq;
    double reach, sweep_above = 2e7;
    if (!PyArg_ParseTuple(args, "OOOOOOd|d", &ov, &ou, &ow, &ocd, &op, &oq, &reach, &sweep_above)) return NULL;
    Py_buffer bv = {0}, bu = {0}, bw = {0}, bcd = {0}, bp = {0}, bq = {0};
    Py_ssize_t nv = 0, nu = 0, nw = 0, ncd = 0, ns = 0, nq = 0;
    PyObject *result = NULL;
    Box *sbox = NULL, *cbox = NULL;
    double *tb = NULL, *ends = NULL, *chosen = NULL, *out = NULL, *inc = NULL;
    int32_t *order = NULL, *inc_head = NULL, *inc_next = NULL;
    Key *keys = NULL;
    Grid gs = {0}, gc = {0};
    Py_ssize_t *pstart = NULL;
    int32_t *pair = NULL, *found = NULL;
    Py_ssize_t nout = 0, ninc = 0;
    if (get_points(ov, &bv, &nv, "v") < 0 || get_points(ou, &bu, &nu, "u") < 0 || get_points(ow, &bw, &nw, "w") < 0 ||
        get_points(ocd, &bcd, &ncd, "cd") < 0 || get_points(op, &bp, &ns, "seg_p") < 0 || get_points(oq, &bq, &nq, "seg_q") < 0)
        goto done;
    if (nu != nv || nw != nv || ncd != 2 * nv || nq != ns) {
        PyErr_SetString(PyExc_ValueError, "v, u, w: one point per vertex; cd: two per vertex; seg_p, seg_q: one per segment");
        goto done;
    }
    if (!isfinite(reach) || !(reach > 0)) {
        PyErr_SetString(PyExc_ValueError, "reach: a positive number of metres");
        goto done;
    }
    if (nv >= INT32_MAX / 8 || ns >= INT32_MAX) {
        PyErr_SetString(PyExc_ValueError, "too many vertices");
        goto done;
    }
    const double *v = (const double *)bv.buf, *u = (const double *)bu.buf, *w = (const double *)bw.buf;
    const double *cd = (const double *)bcd.buf, *sp = (const double *)bp.buf, *sq = (const double *)bq.buf;
    Py_ssize_t nc = 2 * nv;
#define CO(k) (v + 2 * ((k) % nv)) /* candidate k starts at vertex k mod nv */
    {
        const double *all[6] = {v, u, w, cd, sp, sq};
        const Py_ssize_t count[6] = {nv, nv, nv, nc, ns, ns};
        for (int a = 0; a < 6; a++) {
            for (Py_ssize_t i = 0; i < 2 * count[a]; i++) {
                if (!isfinite(all[a][i])) {
                    PyErr_SetString(PyExc_ValueError, "points: not finite");
                    goto done;
                }
            }
        }
    }
    if (nv == 0) {
        result = PyBytes_FromStringAndSize(NULL, 0);
        goto done;
    }
    /* (1) the first hit of every candidate on the outline, in stages of growing reach */
    sbox = (Box *)malloc((size_t)(ns ? ns : 1) * sizeof(Box));
    tb = (double *)malloc((size_t)nc * sizeof(double));
    ends = (double *)malloc((size_t)nc * 2 * sizeof(double));
    cbox = (Box *)malloc((size_t)nc * sizeof(Box));
    found = (int32_t *)malloc((size_t)(ns > nc ? ns : nc) * sizeof(int32_t));
    if (!sbox || !tb || !ends || !cbox || !found) goto nomem;
    Box area = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (Py_ssize_t s = 0; s < ns; s++) {
        sbox[s] = box_of(sp[2 * s], sp[2 * s + 1], sq[2 * s], sq[2 * s + 1]);
        if (sbox[s].x0 < area.x0) area.x0 = sbox[s].x0;
        if (sbox[s].y0 < area.y0) area.y0 = sbox[s].y0;
        if (sbox[s].x1 > area.x1) area.x1 = sbox[s].x1;
        if (sbox[s].y1 > area.y1) area.y1 = sbox[s].y1;
    }
    for (Py_ssize_t k = 0; k < nv; k++) {
        if (v[2 * k] < area.x0) area.x0 = v[2 * k];
        if (v[2 * k + 1] < area.y0) area.y0 = v[2 * k + 1];
        if (v[2 * k] > area.x1) area.x1 = v[2 * k];
        if (v[2 * k + 1] > area.y1) area.y1 = v[2 * k + 1];
    }
    if (!(area.x1 >= area.x0 && area.y1 >= area.y0) || !isfinite(area.x0) || !isfinite(area.y0) || !isfinite(area.x1) || !isfinite(area.y1)) {
        PyErr_SetString(PyExc_ValueError, "points: not finite");
        goto done;
    }
    double extent = (area.x1 - area.x0) * (area.y1 - area.y0);
    double size = sqrt((extent > 0 ? extent : 1.0) / (double)(ns > 64 ? ns : 64)) * 1.5;
    if (!(size > 0)) size = 1.0;
    if (grid_build(&gs, sbox, ns, &area, size) < 0) goto nomem;
    double stages[4];
    int nstages = 0;
    const double firsts[3] = {3.0, 12.0, 48.0};
    for (int i = 0; i < 3; i++)
        if (firsts[i] < reach) stages[nstages++] = firsts[i];
    stages[nstages++] = reach;
    for (Py_ssize_t k = 0; k < nc; k++) {
        const double *o = CO(k), *d = cd + 2 * k;
        double best = INFINITY;
        for (int st = 0; st < nstages && !(best < INFINITY); st++) {
            double r = stages[st];
            Box q = box_of(o[0], o[1], o[0] + d[0] * r, o[1] + d[1] * r);
            Py_ssize_t nf = grid_find(&gs, &q, sbox, found);
            for (Py_ssize_t f = 0; f < nf; f++) {
                int32_t s = found[f];
                /* cells._hits: ray o + t d against segment p + s (q - p) */
                double ex = sq[2 * s] - sp[2 * s], ey = sq[2 * s + 1] - sp[2 * s + 1];
                double wx = sp[2 * s] - o[0], wy = sp[2 * s + 1] - o[1];
                double denom = cross(d[0], d[1], ex, ey);
                if (fabs(denom) <= 1e-12) continue;
                double t = cross(wx, wy, ex, ey) / denom, sg = cross(wx, wy, d[0], d[1]) / denom;
                if (t > 1e-7 && t <= r && sg >= -1e-9 && sg <= 1 + 1e-9 && t < best) best = t;
            }
        }
        tb[k] = isfinite(best) ? best : 0.0;
        ends[2 * k] = o[0] + d[0] * tb[k];
        ends[2 * k + 1] = o[1] + d[1] * tb[k];
        cbox[k] = box_of(o[0], o[1], ends[2 * k], ends[2 * k + 1]);
    }
    /* (2) the candidates in a grid of their own, for their crossings; each query visits every box
     * in the cells of its own box, sum(count**2) visits in all: past a bound, a sweep instead */
    if (grid_build(&gc, cbox, nc, &area, size) < 0) goto nomem;
    {
        double visits = 0;
        for (Py_ssize_t c = 0; c < gc.nx * gc.ny; c++) {
            double m = (double)(gc.start[c + 1] - gc.start[c]);
            visits += m * m;
        }
        if (visits > sweep_above) {
            grid_free(&gc);
            if (sweep_pairs(cbox, nc, &pstart, &pair) < 0) goto nomem;
        }
    }
    /* (3) the sequential pass: vertices by their shorter candidate, then by index */
    order = (int32_t *)malloc((size_t)nv * sizeof(int32_t));
    keys = (Key *)malloc((size_t)nv * sizeof(Key));
    chosen = (double *)malloc((size_t)nc * sizeof(double));
    out = (double *)malloc((size_t)nv * 4 * sizeof(double));
    inc_head = (int32_t *)malloc((size_t)nv * sizeof(int32_t));
    inc_next = (int32_t *)malloc((size_t)nv * sizeof(int32_t));
    inc = (double *)malloc((size_t)nv * 2 * sizeof(double));
    if (!order || !keys || !chosen || !out || !inc_head || !inc_next || !inc) goto nomem;
    {
        /* order = np.lexsort((arange(nv), minimum(tb[:nv], tb[nv:]))): a stable sort by the key */
        double *len = (double *)malloc((size_t)nv * sizeof(double));
        int32_t *tmp = (int32_t *)malloc((size_t)nv * sizeof(int32_t));
        if (!len || !tmp) {
            free(len);
            free(tmp);
            goto nomem;
        }
        for (Py_ssize_t i = 0; i < nv; i++) {
            double a = tb[i], b = tb[nv + i];
            len[i] = b < a ? b : a; /* np.minimum: no nan here (tb is finite) */
            order[i] = (int32_t)i;
        }
        /* bottom-up merge sort, stable */
        for (Py_ssize_t width = 1; width < nv; width *= 2) {
            for (Py_ssize_t lo = 0; lo < nv; lo += 2 * width) {
                Py_ssize_t mid = lo + width < nv ? lo + width : nv, hi = lo + 2 * width < nv ? lo + 2 * width : nv;
                Py_ssize_t a = lo, b = mid, t = lo;
                while (a < mid && b < hi) tmp[t++] = len[order[b]] < len[order[a]] ? order[b++] : order[a++];
                while (a < mid) tmp[t++] = order[a++];
                while (b < hi) tmp[t++] = order[b++];
            }
            memcpy(order, tmp, (size_t)nv * sizeof(int32_t));
        }
        free(len);
        free(tmp);
    }
    for (Py_ssize_t i = 0; i < nv; i++) {
        keys[i].x = key_of_vertex(v[2 * i] * 1e7);
        keys[i].y = key_of_vertex(v[2 * i + 1] * 1e7);
        keys[i].i = (int32_t)i;
        inc_head[i] = -1;
    }
    qsort(keys, (size_t)nv, sizeof(Key), key_cmp);
    for (Py_ssize_t k = 0; k < nc; k++) chosen[k] = -INFINITY;
    for (Py_ssize_t oi = 0; oi < nv; oi++) {
        Py_ssize_t i = order[oi];
        double vx = v[2 * i], vy = v[2 * i + 1];
        double ox = w[2 * i] - vx, oy = w[2 * i + 1] - vy;
        double theta = ccw_angle(ox, oy, u[2 * i] - vx, u[2 * i + 1] - vy);
        int resolved = 0;
        for (int32_t e = inc_head[i]; e >= 0; e = inc_next[e]) {
            double phi = ccw_angle(ox, oy, inc[2 * e], inc[2 * e + 1]);
            if (1e-9 < phi && phi <= M_PI + 1e-9 && theta - phi <= M_PI + 1e-9) {
                resolved = 1;
                break;
            }
        }
        if (resolved) continue;
        double best_t = INFINITY;
        Py_ssize_t best_k = -1;
        for (int which = 0; which < 2; which++) {
            Py_ssize_t k = which ? nv + i : i;
            double t = tb[k];
            const double *o = CO(k), *d = cd + 2 * k;
            /* the earlier cuts this candidate crosses (candidates whose envelopes meet its own) */
            const Box *q = &cbox[k];
            if (pair) {
                for (Py_ssize_t m = pstart[k]; m < pstart[k + 1]; m++) {
                    int32_t b = pair[m];
                    if (b % nv != k % nv) t = past(t, o, d, CO(b), ends + 2 * b, tb[b], chosen[b]);
                }
            } else {
                Py_ssize_t nf = grid_find(&gc, q, cbox, found);
                for (Py_ssize_t f = 0; f < nf; f++) {
                    int32_t b = found[f];
                    if (b % nv != k % nv) t = past(t, o, d, CO(b), ends + 2 * b, tb[b], chosen[b]);
                }
            }
            if (t > 1e-7 && t < best_t) {
                best_t = t;
                best_k = k;
            }
        }
        if (best_k < 0) continue;
        chosen[best_k] = best_t;
        double dx = cd[2 * best_k], dy = cd[2 * best_k + 1];
        double ex = vx + dx * best_t, ey = vy + dy * best_t;
        int64_t kx, ky;
        int32_t j = key_of_end(ex * 1e7, &kx) && key_of_end(ey * 1e7, &ky) ? key_find(keys, nv, kx, ky) : -1;
        if (j >= 0) {
            inc[2 * ninc] = vx - ex;
            inc[2 * ninc + 1] = vy - ey;
            inc_next[ninc] = inc_head[j];
            inc_head[j] = (int32_t)ninc;
            ninc++;
        }
        out[4 * nout] = vx;
        out[4 * nout + 1] = vy;
        out[4 * nout + 2] = vx + dx * (best_t + 1e-6);
        out[4 * nout + 3] = vy + dy * (best_t + 1e-6);
        nout++;
    }
    result = PyBytes_FromStringAndSize((const char *)out, (Py_ssize_t)(nout * 4 * sizeof(double)));
    goto done;
nomem:
    PyErr_NoMemory();
done:
#undef CO
    grid_free(&gs);
    grid_free(&gc);
    free(pstart);
    free(pair);
    free(found);
    free(sbox);
    free(cbox);
    free(tb);
    free(ends);
    free(chosen);
    free(out);
    free(inc);
    free(order);
    free(inc_head);
    free(inc_next);
    free(keys);
    if (bv.obj) PyBuffer_Release(&bv);
    if (bu.obj) PyBuffer_Release(&bu);
    if (bw.obj) PyBuffer_Release(&bw);
    if (bcd.obj) PyBuffer_Release(&bcd);
    if (bp.obj) PyBuffer_Release(&bp);
    if (bq.obj) PyBuffer_Release(&bq);
    return result;
}

static PyMethodDef methods[] = {
    {"cuts", cuts, METH_VARARGS, cuts_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "planners._cells",
    .m_doc = "The cell decomposition's cuts in C (see planners.cells._cut, its reference).",
    .m_size = -1,
    .m_methods = methods,
};

PyMODINIT_FUNC PyInit__cells(void) { return PyModule_Create(&module); }
