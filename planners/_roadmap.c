/* The road map's search in C: planners.roadmap.RoadMap._search, point for point.
 *
 * The graph is the road map's points (on soft edges); from a point, every point on the other
 * soft edges of the cells beside it is one straight step away (the cells are convex). A search is
 * A* (towards a point, or towards the box of several goals) or Dijkstra, bounded by the best total
 * found so far. It visits the points in exactly the order of the Python search, with the same
 * arithmetic (a distance is sqrt(dx * dx + dy * dy), built without fused multiply-adds), so both
 * give the same routes bit for bit; tests compare them on random maps.
 *
 * Three kinds of goal:
 *   route()  the points next to a goal point, each with its cost to it (A* towards the goal);
 *   entry()  the entries of the cells still to visit (greedy_order's nearest entry);
 *   tree()   none: every point's cost and parent (a station's tree).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double f, g;
    int32_t k;
} Item;

typedef struct {
    PyObject_HEAD
    int ready; /* built: every array below allocated */
    Py_ssize_t n, ncells, nedges;
    double *x, *y;
    int32_t *edge;   /* point -> its soft edge */
    int32_t *ecell;  /* edge -> its two cells (ascending; -1: none) */
    int32_t *cptr;   /* cell -> its points: cidx[cptr[c] .. cptr[c + 1]] */
    int32_t *cidx;
    /* scratch, reset after every search */
    double *g, *goal;
    int32_t *parent, *via, *touched;
    uint8_t *done, *seen, *start;
    Py_ssize_t ntouched;
    Item *heap;
    Py_ssize_t hlen, hcap;
} Graph;

enum { GOAL_NONE = 0, GOAL_POINTS = 1, GOAL_ENTRIES = 2 };

typedef struct {
    double sx, sy;
    const int32_t *starts;
    Py_ssize_t nstarts;
    int astar;
    double tx, ty;
    int many;
    double x0, y0, x1, y1;
    double bound;
    const uint8_t *within; /* NULL: every cell */
    int mode;
    const uint8_t *todo;   /* GOAL_ENTRIES: the cells whose entries count */
    const int32_t *span;   /* GOAL_ENTRIES: cell c's entries are exy[2 * i], exy[2 * i + 1], span[2 c] <= i < span[2 c + 1] */
    const double *exy;
} Opts;

static inline double dist(double dx, double dy) { return sqrt(dx * dx + dy * dy); }

static inline int less(const Item *a, const Item *b) {
    if (a->f != b->f) return a->f < b->f;
    if (a->g != b->g) return a->g < b->g;
    return a->k < b->k;
}

static int push(Graph *G, double f, double g, int32_t k) {
    if (G->hlen == G->hcap) {
        Py_ssize_t cap = G->hcap ? 2 * G->hcap : 1024;
        Item *h = (Item *)realloc(G->heap, (size_t)cap * sizeof(Item));
        if (!h) return -1;
        G->heap = h;
        G->hcap = cap;
    }
    Item it = {f, g, k};
    Py_ssize_t i = G->hlen++;
    while (i > 0) {
        Py_ssize_t up = (i - 1) / 2;
        if (!less(&it, &G->heap[up])) break;
        G->heap[i] = G->heap[up];
        i = up;
    }
    G->heap[i] = it;
    return 0;
}

static Item pop(Graph *G) {
    Item top = G->heap[0], last = G->heap[--G->hlen];
    Py_ssize_t i = 0, n = G->hlen;
    for (;;) {
        Py_ssize_t l = 2 * i + 1, r = l + 1, m = i;
        const Item *best = &last;
        if (l < n && less(&G->heap[l], best)) { m = l; best = &G->heap[l]; }
        if (r < n && less(&G->heap[r], best)) { m = r; }
        if (m == i) break;
        G->heap[i] = G->heap[m];
        i = m;
    }
    if (n > 0) G->heap[i] = last;
    return top;
}

static inline void touch(Graph *G, int32_t k) {
    if (!G->seen[k]) {
        G->seen[k] = 1;
        G->touched[G->ntouched++] = k;
    }
}

static void reset(Graph *G, const Opts *o) {
    for (Py_ssize_t i = 0; i < G->ntouched; i++) {
        int32_t k = G->touched[i];
        G->g[k] = INFINITY;
        G->parent[k] = -1;
        G->via[k] = -1;
        G->done[k] = 0;
        G->seen[k] = 0;
    }
    G->ntouched = 0;
    for (Py_ssize_t i = 0; i < o->nstarts; i++) G->start[o->starts[i]] = 0;
    G->hlen = 0;
}

/* The cost from point k to the goal (inf: the goal is not next to k); for entries also the cell
 * and the variant of the nearest one (the lowest cell, then variant, of equal costs). */
static double goal_of(const Graph *G, const Opts *o, int32_t k, int32_t *cell, int32_t *variant) {
    if (o->mode == GOAL_POINTS) return G->goal[k];
    if (o->mode == GOAL_NONE) return INFINITY;
    int32_t e = G->edge[k];
    double best = INFINITY;
    int32_t best_c = -1, best_v = -1;
    int found = 0;
    for (int i = 0; i < 2; i++) {
        int32_t c = G->ecell[2 * e + i];
        if (c < 0 || !o->todo[c]) continue;
        double bd = INFINITY;
        int32_t bv = -1;
        for (int32_t m = o->span[2 * c]; m < o->span[2 * c + 1]; m++) {
            double d = dist(o->exy[2 * m] - G->x[k], o->exy[2 * m + 1] - G->y[k]);
            if (d < bd) {
                bd = d;
                bv = m - o->span[2 * c];
            }
        }
        /* the least (cost, cell, variant), as Python compares the tuples */
        if (!found || bd < best || (bd == best && (c < best_c || (c == best_c && bv < best_v)))) {
            best = bd;
            best_c = c;
            best_v = bv;
            found = 1;
        }
    }
    if (cell) *cell = best_c;
    if (variant) *variant = best_v;
    return best;
}

static inline double heuristic(const Opts *o, double x, double y) {
    if (o->astar) return dist(x - o->tx, y - o->ty);
    if (o->many) {
        double dx = x < o->x0 ? o->x0 - x : x > o->x1 ? x - o->x1 : 0.0;
        double dy = y < o->y0 ? o->y0 - y : y > o->y1 ? y - o->y1 : 0.0;
        return dist(dx, dy);
    }
    return 0.0;
}

/* Whether point j (in cell c) leads into the search's region: the cell across its edge is in it. */
static inline int leads_in(const Graph *G, const Opts *o, int32_t j, int32_t c) {
    if (!o->within) return 1;
    int32_t e = G->edge[j], a = G->ecell[2 * e], b = G->ecell[2 * e + 1];
    int32_t other = a == c ? b : a;
    return other >= 0 && o->within[other];
}

/* The search; returns -1 on memory failure (scratch left for reset()). */
static int run(Graph *G, const Opts *o, double *best_out, int32_t *best_k_out) {
    double best = o->bound;
    int32_t best_k = -1;
    for (Py_ssize_t i = 0; i < o->nstarts; i++) G->start[o->starts[i]] = 1;
    for (Py_ssize_t i = 0; i < o->nstarts; i++) {
        int32_t c = o->starts[i];
        for (int32_t m = G->cptr[c]; m < G->cptr[c + 1]; m++) {
            int32_t k = G->cidx[m];
            if (!leads_in(G, o, k, c)) continue;
            double dk = dist(G->x[k] - o->sx, G->y[k] - o->sy);
            if (dk < G->g[k]) {
                touch(G, k);
                G->g[k] = dk;
                G->parent[k] = -1;
                G->via[k] = c;
            }
        }
    }
    Py_ssize_t nstart = G->ntouched;
    for (Py_ssize_t i = 0; i < nstart; i++) {
        int32_t k = G->touched[i];
        double dk = G->g[k];
        if (dk < best) {
            double gc = goal_of(G, o, k, NULL, NULL);
            if (dk + gc < best) {
                best = dk + gc;
                best_k = k;
            }
        }
    }
    for (Py_ssize_t i = 0; i < nstart; i++) {
        int32_t k = G->touched[i];
        double dk = G->g[k];
        if (dk < best) {
            double fk = dk + heuristic(o, G->x[k], G->y[k]);
            if (fk < best && push(G, fk, dk, k) < 0) return -1;
        }
    }
    while (G->hlen) {
        Item it = pop(G);
        if (it.f >= best) break;
        int32_t k = it.k;
        if (G->done[k]) continue;
        G->done[k] = 1;
        double kx = G->x[k], ky = G->y[k], gk = it.g;
        int32_t ke = G->edge[k], came = G->via[k];
        int from_start = G->parent[k] == -1;
        for (int i = 0; i < 2; i++) {
            int32_t c = G->ecell[2 * ke + i];
            if (c < 0 || c == came || (from_start && G->start[c]) || (o->within && !o->within[c] && !G->start[c])) continue;
            for (int32_t m = G->cptr[c]; m < G->cptr[c + 1]; m++) {
                int32_t j = G->cidx[m];
                if (G->edge[j] == ke || G->done[j] || !leads_in(G, o, j, c)) continue;
                double xj = G->x[j], yj = G->y[j];
                double dj = gk + dist(xj - kx, yj - ky);
                if (dj >= best || dj >= G->g[j]) continue;
                double fj = dj + heuristic(o, xj, yj);
                if (fj < best) {
                    touch(G, j);
                    G->g[j] = dj;
                    G->parent[j] = k;
                    G->via[j] = c;
                    if (push(G, fj, dj, j) < 0) return -1;
                    double gc = goal_of(G, o, j, NULL, NULL);
                    if (dj + gc < best) {
                        best = dj + gc;
                        best_k = j;
                    }
                }
            }
        }
    }
    *best_out = best;
    *best_k_out = best_k;
    return 0;
}

/* ------------------------------------------------------------------ argument parsing */

/* Python code may run while an item is converted (its __index__, __float__): sequences are read
 * from an immutable copy (a tuple), which that code cannot change under us. */
static int32_t *int_array(PyObject *seq, Py_ssize_t *len, Py_ssize_t limit, const char *what) {
    PyObject *fast = PySequence_Tuple(seq);
    if (!fast) return NULL;
    Py_ssize_t n = PyTuple_GET_SIZE(fast);
    int32_t *out = (int32_t *)malloc((size_t)(n ? n : 1) * sizeof(int32_t));
    if (!out) {
        Py_DECREF(fast);
        PyErr_NoMemory();
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        long v = PyLong_AsLong(PyTuple_GET_ITEM(fast, i));
        if (v == -1 && PyErr_Occurred()) goto fail;
        if (v < 0 || v >= limit) {
            PyErr_Format(PyExc_ValueError, "%s: %ld is not in 0 .. %zd", what, v, limit - 1);
            goto fail;
        }
        out[i] = (int32_t)v;
    }
    Py_DECREF(fast);
    *len = n;
    return out;
fail:
    Py_DECREF(fast);
    free(out);
    return NULL;
}

/* The floats of a sequence (read from an immutable copy, as int_array) and their number. */
static double *float_array(PyObject *seq, Py_ssize_t *len) {
    PyObject *fast = PySequence_Tuple(seq);
    if (!fast) return NULL;
    Py_ssize_t n = PyTuple_GET_SIZE(fast);
    double *out = (double *)malloc((size_t)(n ? n : 1) * sizeof(double));
    if (!out) {
        Py_DECREF(fast);
        PyErr_NoMemory();
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(fast, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            free(out);
            return NULL;
        }
    }
    Py_DECREF(fast);
    *len = n;
    return out;
}

/* A C-contiguous buffer of items of `itemsize` bytes whose format ends in one of `kinds`, aligned. */
static int get_buffer(PyObject *obj, Py_buffer *b, Py_ssize_t itemsize, const char *kinds, const char *what) {
    b->obj = NULL;
    if (PyObject_GetBuffer(obj, b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    const char *f = b->format ? b->format : "B";
    const uint16_t one = 1;
    int little = *(const uint8_t *)&one == 1;
    const char *t = f[0] == '@' || f[0] == '=' || f[0] == (little ? '<' : '>') || (!little && f[0] == '!') ? f + 1 : f;
    /* one item of a native kind: not byte-swapped, not a struct */
    if (b->itemsize != itemsize || strlen(t) != 1 || !strchr(kinds, t[0]) || ((uintptr_t)b->buf % (uintptr_t)itemsize) != 0) {
        PyErr_Format(PyExc_ValueError, "%s: a buffer of %zd-byte items '%s' is wanted, not '%s'", what, itemsize, kinds, f);
        PyBuffer_Release(b);
        b->obj = NULL;
        return -1;
    }
    return 0;
}

static int parse_opts(Graph *G, Opts *o, double sx, double sy, PyObject *start_cells, PyObject *within, Py_buffer *wbuf) {
    memset(o, 0, sizeof(*o));
    wbuf->obj = NULL;
    o->sx = sx;
    o->sy = sy;
    o->bound = INFINITY;
    Py_ssize_t n = 0;
    o->starts = int_array(start_cells, &n, G->ncells, "start_cells");
    if (!o->starts) return -1;
    o->nstarts = n;
    if (within && within != Py_None) {
        if (get_buffer(within, wbuf, 1, "Bbc?", "within") < 0) return -1;
        if (wbuf->len < G->ncells) {
            PyErr_Format(PyExc_ValueError, "within: %zd bytes for %zd cells", wbuf->len, G->ncells);
            return -1;
        }
        o->within = (const uint8_t *)wbuf->buf;
    }
    return 0;
}

static void free_opts(Opts *o, Py_buffer *wbuf) {
    free((void *)o->starts);
    o->starts = NULL;
    if (wbuf->obj) PyBuffer_Release(wbuf);
}

static int ready(const Graph *G) {
    if (!G->ready) PyErr_SetString(PyExc_RuntimeError, "Graph is not built (its __init__ failed or was not called)");
    return G->ready;
}

/* The points from best_k back to the start, as a list. */
static PyObject *path_of(const Graph *G, int32_t k) {
    PyObject *out = PyList_New(0);
    if (!out) return NULL;
    while (k != -1) {
        PyObject *v = PyLong_FromLong(k);
        if (!v || PyList_Append(out, v) < 0) {
            Py_XDECREF(v);
            Py_DECREF(out);
            return NULL;
        }
        Py_DECREF(v);
        k = G->parent[k];
    }
    return out;
}

/* ------------------------------------------------------------------ methods */

PyDoc_STRVAR(route_doc,
"route(sx, sy, start_cells, tx, ty, goal_points, goal_costs) -> (cost, points)\n\n"
"A* from (sx, sy) in start_cells to the goal (tx, ty); goal_points[i] is goal_costs[i] from it.\n"
"points: the road-map points of the best route, from the last one back to the first ([]: none).");

static PyObject *Graph_route(Graph *G, PyObject *args) {
    if (!ready(G)) return NULL;
    double sx, sy, tx, ty;
    PyObject *starts, *gp, *gcost;
    if (!PyArg_ParseTuple(args, "ddOddOO", &sx, &sy, &starts, &tx, &ty, &gp, &gcost)) return NULL;
    Opts o;
    Py_buffer wbuf;
    if (parse_opts(G, &o, sx, sy, starts, NULL, &wbuf) < 0) {
        free_opts(&o, &wbuf);
        return NULL;
    }
    o.astar = 1;
    o.tx = tx;
    o.ty = ty;
    o.mode = GOAL_POINTS;
    Py_ssize_t ng = 0, nc = 0;
    int32_t *goal = int_array(gp, &ng, G->n, "goal_points");
    double *cost = goal ? float_array(gcost, &nc) : NULL;
    PyObject *result = NULL;
    if (!cost) goto done;
    if (nc != ng) {
        PyErr_SetString(PyExc_ValueError, "goal_points and goal_costs differ in length");
        goto done;
    }
    /* Everything is read: no Python code runs from here until the scratch is clean again. */
    for (Py_ssize_t i = 0; i < ng; i++) G->goal[goal[i]] = cost[i];
    double best;
    int32_t best_k;
    if (run(G, &o, &best, &best_k) < 0) {
        PyErr_NoMemory();
        goto done;
    }
    PyObject *path = path_of(G, best_k);
    if (path) {
        result = Py_BuildValue("(dN)", best, path);
    }
done:
    if (goal) {
        for (Py_ssize_t i = 0; i < ng; i++) G->goal[goal[i]] = INFINITY;
    }
    reset(G, &o);
    free(cost);
    free(goal);
    free_opts(&o, &wbuf);
    return result;
}

PyDoc_STRVAR(entry_doc,
"entry(sx, sy, start_cells, bound, within, box, todo, entry_span, entry_xy) -> (cost, point, cell, variant)\n\n"
"The nearest entry (by road map, cheaper than bound) of a cell c with todo[c] != 0, whose entries\n"
"are entry_xy[2 * i], entry_xy[2 * i + 1] for entry_span[2 * c] <= i < entry_span[2 * c + 1]\n"
"(buffers of int32 and float64). within: a byte per cell (None: all cells), box: (x0, y0, x1, y1)\n"
"of the entries or None. point: the last road-map point before the entry (-1: none cheaper than\n"
"bound).");

static PyObject *Graph_entry(Graph *G, PyObject *args) {
    if (!ready(G)) return NULL;
    double sx, sy, bound;
    PyObject *starts, *within, *box, *todo, *eidx, *exy;
    if (!PyArg_ParseTuple(args, "ddOdOOOOO", &sx, &sy, &starts, &bound, &within, &box, &todo, &eidx, &exy)) return NULL;
    Opts o;
    Py_buffer wbuf, tbuf = {0}, ibuf = {0}, xbuf = {0};
    PyObject *result = NULL;
    if (parse_opts(G, &o, sx, sy, starts, within, &wbuf) < 0) goto done;
    o.bound = bound;
    o.mode = GOAL_ENTRIES;
    if (box != Py_None) {
        PyObject *t = PySequence_Tuple(box);
        int ok = t && PyArg_ParseTuple(t, "dddd;box: (x0, y0, x1, y1)", &o.x0, &o.y0, &o.x1, &o.y1);
        Py_XDECREF(t);
        if (!ok) goto done;
        o.many = 1;
    }
    if (get_buffer(todo, &tbuf, 1, "Bbc?", "todo") < 0) goto done;
    if (get_buffer(eidx, &ibuf, sizeof(int32_t), "iIl", "entry_span") < 0) goto done;
    if (get_buffer(exy, &xbuf, sizeof(double), "d", "entry_xy") < 0) goto done;
    if (tbuf.len < G->ncells || ibuf.len < 2 * G->ncells * (Py_ssize_t)sizeof(int32_t)) {
        PyErr_SetString(PyExc_ValueError, "todo or entry_span is shorter than the cells");
        goto done;
    }
    o.todo = (const uint8_t *)tbuf.buf;
    o.span = (const int32_t *)ibuf.buf;
    o.exy = (const double *)xbuf.buf;
    {
        Py_ssize_t nent = xbuf.len / (Py_ssize_t)(2 * sizeof(double));
        for (Py_ssize_t c = 0; c < G->ncells; c++) {
            if (o.span[2 * c] < 0 || o.span[2 * c] > o.span[2 * c + 1] || o.span[2 * c + 1] > nent) {
                PyErr_SetString(PyExc_ValueError, "entry_span is not an index into entry_xy");
                goto done;
            }
        }
    }
    double best;
    int32_t best_k, cell = -1, variant = -1;
    if (run(G, &o, &best, &best_k) < 0) {
        PyErr_NoMemory();
        goto done;
    }
    if (best_k >= 0) goal_of(G, &o, best_k, &cell, &variant);
    result = Py_BuildValue("(diii)", best, (int)best_k, (int)cell, (int)variant);
done:
    reset(G, &o);
    if (tbuf.obj) PyBuffer_Release(&tbuf);
    if (ibuf.obj) PyBuffer_Release(&ibuf);
    if (xbuf.obj) PyBuffer_Release(&xbuf);
    free_opts(&o, &wbuf);
    return result;
}

PyDoc_STRVAR(tree_doc,
"tree(sx, sy, start_cells) -> (costs, parents)\n\n"
"Dijkstra from (sx, sy) in start_cells to every road-map point: per point its cost (inf: not\n"
"reached) and the point before it (-1: the start; -2: not reached).");

static PyObject *Graph_tree(Graph *G, PyObject *args) {
    if (!ready(G)) return NULL;
    double sx, sy;
    PyObject *starts;
    if (!PyArg_ParseTuple(args, "ddO", &sx, &sy, &starts)) return NULL;
    Opts o;
    Py_buffer wbuf;
    PyObject *result = NULL, *costs = NULL, *parents = NULL;
    if (parse_opts(G, &o, sx, sy, starts, NULL, &wbuf) < 0) goto done;
    o.mode = GOAL_NONE;
    double best;
    int32_t best_k;
    if (run(G, &o, &best, &best_k) < 0) {
        PyErr_NoMemory();
        goto done;
    }
    costs = PyList_New(G->n);
    parents = PyList_New(G->n);
    if (!costs || !parents) goto done;
    for (Py_ssize_t k = 0; k < G->n; k++) {
        int reached = G->seen[k];
        PyObject *c = PyFloat_FromDouble(reached ? G->g[k] : INFINITY);
        PyObject *p = PyLong_FromLong(reached ? G->parent[k] : -2);
        if (!c || !p) {
            Py_XDECREF(c);
            Py_XDECREF(p);
            goto done;
        }
        PyList_SET_ITEM(costs, k, c);
        PyList_SET_ITEM(parents, k, p);
    }
    result = PyTuple_Pack(2, costs, parents);
done:
    Py_XDECREF(costs);
    Py_XDECREF(parents);
    reset(G, &o);
    free_opts(&o, &wbuf);
    return result;
}

/* ------------------------------------------------------------------ the type */

/* Frees every array and zeroes the counts: a Graph that is not (or no longer) built. */
static void graph_clear(Graph *G) {
    free(G->x);
    free(G->y);
    free(G->edge);
    free(G->ecell);
    free(G->cptr);
    free(G->cidx);
    free(G->g);
    free(G->goal);
    free(G->parent);
    free(G->via);
    free(G->touched);
    free(G->done);
    free(G->seen);
    free(G->start);
    free(G->heap);
    G->x = G->y = G->g = G->goal = NULL;
    G->edge = G->ecell = G->cptr = G->cidx = G->parent = G->via = G->touched = NULL;
    G->done = G->seen = G->start = NULL;
    G->heap = NULL;
    G->hlen = G->hcap = G->ntouched = 0;
    G->n = G->ncells = G->nedges = 0;
    G->ready = 0;
}

static void Graph_dealloc(Graph *G) {
    graph_clear(G);
    Py_TYPE(G)->tp_free((PyObject *)G);
}

static int Graph_init(Graph *G, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"xs", "ys", "point_edge", "edge_cells", "cell_points", NULL};
    PyObject *xs, *ys, *pe, *ec, *cp;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOOO", kwlist, &xs, &ys, &pe, &ec, &cp)) return -1;
    if (G->ready) {
        PyErr_SetString(PyExc_RuntimeError, "Graph is built once");
        return -1;
    }
    graph_clear(G);
    PyObject *edges = NULL, *cells = NULL;
    int32_t **pts = NULL;
    Py_ssize_t *npts = NULL;
    Py_ssize_t ny = 0, npe = 0;
    /* immutable copies: converting an item may run Python code (see int_array) */
    edges = PySequence_Tuple(ec);
    if (!edges) goto fail;
    cells = PySequence_Tuple(cp);
    if (!cells) goto fail;
    G->nedges = PyTuple_GET_SIZE(edges);
    G->ncells = PyTuple_GET_SIZE(cells);
    G->x = float_array(xs, &G->n);
    if (!G->x) goto fail;
    G->y = float_array(ys, &ny);
    if (!G->y) goto fail;
    if (ny != G->n) {
        PyErr_Format(PyExc_ValueError, "ys: %zd values for %zd points", ny, G->n);
        goto fail;
    }
    if (G->n >= INT32_MAX || G->ncells >= INT32_MAX || G->nedges >= INT32_MAX) {
        PyErr_SetString(PyExc_ValueError, "too large a road map");
        goto fail;
    }
    G->edge = int_array(pe, &npe, G->nedges, "point_edge");
    if (!G->edge) goto fail;
    if (npe != G->n) {
        PyErr_SetString(PyExc_ValueError, "point_edge: not one edge per point");
        goto fail;
    }
    G->ecell = (int32_t *)malloc((size_t)(2 * G->nedges + 1) * sizeof(int32_t));
    if (!G->ecell) goto nomem;
    for (Py_ssize_t e = 0; e < G->nedges; e++) {
        Py_ssize_t m = 0;
        int32_t *own = int_array(PyTuple_GET_ITEM(edges, e), &m, G->ncells, "edge_cells");
        if (!own) goto fail;
        if (m < 1 || m > 2) {
            free(own);
            PyErr_Format(PyExc_ValueError, "edge_cells: edge %zd has %zd cells", e, m);
            goto fail;
        }
        G->ecell[2 * e] = own[0];
        G->ecell[2 * e + 1] = m == 2 ? own[1] : -1;
        free(own);
    }
    /* each cell's points read once, then packed */
    pts = (int32_t **)calloc((size_t)(G->ncells ? G->ncells : 1), sizeof(int32_t *));
    npts = (Py_ssize_t *)calloc((size_t)(G->ncells ? G->ncells : 1), sizeof(Py_ssize_t));
    if (!pts || !npts) goto nomem;
    Py_ssize_t total = 0;
    for (Py_ssize_t c = 0; c < G->ncells; c++) {
        pts[c] = int_array(PyTuple_GET_ITEM(cells, c), &npts[c], G->n, "cell_points");
        if (!pts[c]) goto fail;
        total += npts[c];
        if (total >= INT32_MAX) {
            PyErr_SetString(PyExc_ValueError, "too large a road map");
            goto fail;
        }
    }
    G->cptr = (int32_t *)malloc((size_t)(G->ncells + 1) * sizeof(int32_t));
    G->cidx = (int32_t *)malloc((size_t)(total + 1) * sizeof(int32_t));
    if (!G->cptr || !G->cidx) goto nomem;
    Py_ssize_t at = 0;
    for (Py_ssize_t c = 0; c < G->ncells; c++) {
        G->cptr[c] = (int32_t)at;
        memcpy(G->cidx + at, pts[c], (size_t)npts[c] * sizeof(int32_t));
        at += npts[c];
    }
    G->cptr[G->ncells] = (int32_t)at;
    size_t n1 = (size_t)(G->n ? G->n : 1), c1 = (size_t)(G->ncells ? G->ncells : 1);
    G->g = (double *)malloc(n1 * sizeof(double));
    G->goal = (double *)malloc(n1 * sizeof(double));
    G->parent = (int32_t *)malloc(n1 * sizeof(int32_t));
    G->via = (int32_t *)malloc(n1 * sizeof(int32_t));
    G->touched = (int32_t *)malloc(n1 * sizeof(int32_t));
    G->done = (uint8_t *)calloc(n1, 1);
    G->seen = (uint8_t *)calloc(n1, 1);
    G->start = (uint8_t *)calloc(c1, 1);
    if (!G->g || !G->goal || !G->parent || !G->via || !G->touched || !G->done || !G->seen || !G->start) goto nomem;
    for (Py_ssize_t k = 0; k < G->n; k++) {
        G->g[k] = INFINITY;
        G->goal[k] = INFINITY;
        G->parent[k] = -1;
        G->via[k] = -1;
    }
    for (Py_ssize_t c = 0; c < G->ncells; c++) free(pts[c]);
    free(pts);
    free(npts);
    Py_DECREF(edges);
    Py_DECREF(cells);
    G->ready = 1;
    return 0;
nomem:
    PyErr_NoMemory();
fail:
    if (pts) {
        for (Py_ssize_t c = 0; c < G->ncells; c++) free(pts[c]);
    }
    free(pts);
    free(npts);
    Py_XDECREF(edges);
    Py_XDECREF(cells);
    graph_clear(G);
    return -1;
}

static PyObject *Graph_get_size(Graph *G, void *closure) {
    (void)closure;
    return Py_BuildValue("(nnn)", G->n, G->nedges, G->ncells);
}

static PyMethodDef Graph_methods[] = {
    {"route", (PyCFunction)Graph_route, METH_VARARGS, route_doc},
    {"entry", (PyCFunction)Graph_entry, METH_VARARGS, entry_doc},
    {"tree", (PyCFunction)Graph_tree, METH_VARARGS, tree_doc},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Graph_getset[] = {
    {"size", (getter)Graph_get_size, NULL, "(points, edges, cells)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject GraphType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "planners._roadmap.Graph",
    .tp_basicsize = sizeof(Graph),
    .tp_dealloc = (destructor)Graph_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = PyDoc_STR("Graph(xs, ys, point_edge, edge_cells, cell_points): a road map's points, the soft edge of each, "
                        "the cells of each edge, the points of each cell"),
    .tp_methods = Graph_methods,
    .tp_getset = Graph_getset,
    .tp_init = (initproc)Graph_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "planners._roadmap",
    .m_doc = "The road map's search in C (see planners.roadmap); the Python search is its reference.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__roadmap(void) {
    if (PyType_Ready(&GraphType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&GraphType);
    if (PyModule_AddObject(m, "Graph", (PyObject *)&GraphType) < 0) {
        Py_DECREF(&GraphType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
