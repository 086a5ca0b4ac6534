/* Hot kernels of Tetra Convexify: the per-view visibility sort and strongly connected
 * components. Plain C99, libc only, no Python C-API: called through ctypes on numpy
 * buffers, so one binary serves every Python and numpy version.
 *
 * Graph layout shared by the kernels (built once per sort graph, see core/native):
 *   ptr  (n+1) int32   half-edges of node u are he[ptr[u]] .. he[ptr[u+1]-1]
 *   he   (2*m) int32   pairs (other, code): code = iface*2 + (u is the iface's dst),
 *                      so one 8-byte fetch gives the neighbour and the interface.
 * The plane of interface i is plane[4i..4i+3]: unit normal src -> dst and offset.
 *
 * Every function returns >= 0 on success, a negative TC_E* code on failure.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#define TC_API __declspec(dllexport)
#else
#define TC_API __attribute__((visibility("default")))
#endif

#define TC_ABI 7
#define TC_ENOMEM (-1)
#define TC_EINPUT (-2)

TC_API int32_t tc_abi_version(void) { return TC_ABI; }

/* ---------------------------------------------------------------- Tarjan (iterative)
 * Successors of u: the half-edges of u, kept when sgn == NULL (a plain CSR) or when the
 * interface's orientation seen from u is +1 (u is behind the neighbour). Only nodes with
 * alive[u] != 0 are visited (alive == NULL: all). Components are numbered in the order
 * Tarjan completes them, which is a reverse topological order of the condensation. */
typedef struct {
    const int32_t *ptr, *he;
    const int8_t *sgn;
    int32_t stride; /* 2 for (other, code) pairs, 1 for a plain target array */
    const uint8_t *outb; /* optional: per half-edge, 1 when it is out (read instead of sgn) */
} tc_graph;

static inline int tc_is_out(const tc_graph *g, int32_t h) {
    if (g->outb) return g->outb[h];
    if (!g->sgn) return 1;
    int32_t code = g->he[2 * h + 1];
    int8_t s = g->sgn[code >> 1];
    return (code & 1) ? (s < 0) : (s > 0);
}

/* comp (n) receives component ids (-1 for nodes not visited); returns the count. With
 * hmax (n) and height (n) scratch/outputs (both or neither), height[c] is the number of
 * components on the longest path of the condensation that starts at component c: every
 * successor component is complete before c is, so the heights come with the search. */
static int32_t tc_tarjan(const tc_graph *g, int32_t n, const int32_t *roots, int32_t n_roots,
                         int32_t *comp, int32_t *index, int32_t *low,
                         int32_t *stack, int32_t *call_node, int32_t *call_edge,
                         int32_t *hmax, int32_t *height) {
    int32_t next_index = 0, sp = 0, n_comp = 0;
    for (int32_t u = 0; u < n; u++) { index[u] = -1; comp[u] = -1; }
    for (int32_t r = 0; r < n_roots; r++) {
        int32_t root = roots[r];
        if (index[root] >= 0) continue;
        int32_t depth = 0;
        call_node[0] = root; call_edge[0] = g->ptr[root];
        index[root] = low[root] = next_index++;
        if (hmax) hmax[root] = 0;
        stack[sp++] = root;
        while (depth >= 0) {
            int32_t u = call_node[depth];
            int32_t h = call_edge[depth], end = g->ptr[u + 1];
            int descended = 0;
            for (; h < end; h++) {
                if (!tc_is_out(g, h)) continue;
                int32_t v = g->he[g->stride * h];
                if (index[v] < 0) {
                    call_edge[depth] = h + 1;
                    depth++;
                    call_node[depth] = v; call_edge[depth] = g->ptr[v];
                    index[v] = low[v] = next_index++;
                    if (hmax) hmax[v] = 0;
                    stack[sp++] = v;
                    descended = 1;
                    break;
                }
                if (comp[v] < 0) { if (index[v] < low[u]) low[u] = index[v]; } /* v on the stack */
                else if (hmax && height[comp[v]] > hmax[u]) hmax[u] = height[comp[v]];
            }
            if (descended) continue;
            if (low[u] == index[u]) { /* u roots a component: pop it */
                int32_t w;
                do { w = stack[--sp]; comp[w] = n_comp; } while (w != u);
                if (hmax) height[n_comp] = hmax[u] + 1;
                n_comp++;
            }
            depth--;
            if (depth >= 0) {
                int32_t p = call_node[depth];
                if (low[u] < low[p]) low[p] = low[u];
                if (hmax) { /* a finished child: its component's height, or its members' so far */
                    int32_t hu = comp[u] >= 0 ? height[comp[u]] : hmax[u];
                    if (hu > hmax[p]) hmax[p] = hu;
                }
            }
        }
    }
    return n_comp;
}

/* Strongly connected components of a plain CSR graph (targets adj[ptr[u]..ptr[u+1]-1]).
 * labels (n): component of each node, numbered in topological order of the condensation
 * (every edge goes from a label to an equal or larger one). level (n, optional): for
 * each component its Kahn level in the condensation (longest path from a source).
 * Returns the number of components. */
TC_API int32_t tc_scc(int32_t n, const int32_t *ptr, const int32_t *adj, int32_t *labels, int32_t *level) {
    if (n < 0) return TC_EINPUT;
    if (n == 0) return 0;
    int32_t *buf = (int32_t *)malloc(sizeof(int32_t) * (size_t)n * 6);
    if (!buf) return TC_ENOMEM;
    int32_t *index = buf, *low = buf + n, *stack = buf + 2 * n, *cn = buf + 3 * n, *ce = buf + 4 * n;
    int32_t *roots = buf + 5 * n;
    for (int32_t u = 0; u < n; u++) roots[u] = u;
    tc_graph g = {ptr, adj, NULL, 1, NULL};
    int32_t k = tc_tarjan(&g, n, roots, n, labels, index, low, stack, cn, ce, NULL, NULL);
    for (int32_t u = 0; u < n; u++) labels[u] = k - 1 - labels[u]; /* reverse: topological */
    if (level) {
        /* nodes by component (counting sort), then longest paths in label order */
        int32_t *cnt = index, *by = low;
        memset(cnt, 0, sizeof(int32_t) * (size_t)n);
        for (int32_t u = 0; u < n; u++) cnt[labels[u]]++;
        for (int32_t c = 0, s = 0; c < k; c++) { int32_t t = cnt[c]; cnt[c] = s; s += t; }
        for (int32_t u = 0; u < n; u++) by[cnt[labels[u]]++] = u;
        for (int32_t c = 0; c < k; c++) level[c] = 0;
        for (int32_t i = 0; i < n; i++) {
            int32_t u = by[i], cu = labels[u];
            for (int32_t h = ptr[u]; h < ptr[u + 1]; h++) {
                int32_t cv = labels[adj[h]];
                if (cv != cu && level[cv] < level[cu] + 1) level[cv] = level[cu] + 1;
            }
        }
    }
    free(buf);
    return k;
}

/* order (n_tets, optional): the tets of seq (nodes below n_tets), in seq's order */
static void tc_tets_of(const int32_t *seq, int32_t n, int32_t n_tets, int64_t *order) {
    if (!order) return;
    int64_t k = 0;
    for (int32_t i = 0; i < n; i++)
        if (seq[i] < n_tets) order[k++] = seq[i];
}

/* ---------------------------------------------------------------- per-view sort
 * h (4): (eye, 1) for a perspective view, (-direction, 0) for an orthographic one, so
 * plane . h > 0 means the viewer is on the dst side: src is behind dst.
 * Outputs: seq (n) all nodes back to front; group_ptr (n+1): seq[group_ptr[2j]] ..
 * seq[group_ptr[2j+1]-1] is cyclic group j (a component of more than one node, emitted
 * contiguously); *n_groups; *n_levels (Kahn levels, cycles contracted). sgn (m) int8
 * scratch receives the orientation of each interface. Returns the number of nodes left
 * on cycles when the plain Kahn sort stalled (0: acyclic view). order (n_tets, optional)
 * receives the tets (nodes below n_tets) of seq in its order. */
TC_API int32_t tc_sort_view(int32_t n, int32_t m, const int32_t *ptr, const int32_t *he,
                            const int32_t *src, const int32_t *dst, const double *plane,
                            const double *h, int8_t *sgn, int32_t *seq, int32_t *group_ptr,
                            int32_t *n_groups, int32_t *n_levels, int32_t n_tets, int64_t *order) {
    if (n < 0 || m < 0 || n_tets < 0 || n_tets > n) return TC_EINPUT;
    *n_groups = 0; *n_levels = 0;
    if (n == 0) return 0;
    (void)src; (void)dst; /* the half-edges carry the same adjacency */
    int32_t *indeg = (int32_t *)malloc(sizeof(int32_t) * (size_t)n);
    uint8_t *out = (uint8_t *)malloc((size_t)ptr[n] + 1); /* per half-edge: u behind the other */
    if (!indeg || !out) { free(indeg); free(out); return TC_ENOMEM; }
    const double h0 = h[0], h1 = h[1], h2 = h[2], h3 = h[3];
    /* orientation: one streaming pass over the planes */
    for (int32_t i = 0; i < m; i++) {
        const double *p = plane + 4 * (size_t)i;
        double d = p[0] * h0 + p[1] * h1 + p[2] * h2 + p[3] * h3;
        sgn[i] = (int8_t)((d > 0) - (d < 0));
    }
    /* in-degrees node by node (sequential writes, no scattered increments), the sources
     * as the first level of the queue, and each half-edge's direction in CSR order, so
     * that the queue below reads it next to the half-edge instead of at its interface */
    int32_t tail = 0;
    for (int32_t u = 0; u < n; u++) {
        int32_t c = 0;
        for (int32_t k = ptr[u], e = ptr[u + 1]; k < e; k++) {
            int32_t code = he[2 * k + 1];
            int8_t s = (code & 1) ? (int8_t)-sgn[code >> 1] : sgn[code >> 1];
            c += s < 0; /* the neighbour is behind u */
            out[k] = s > 0;
        }
        indeg[u] = c;
        if (c == 0) seq[tail++] = u;
    }
    /* Kahn with a FIFO queue: the queue is the order, and it is a concatenation of the
     * levels (a node enters when its last predecessor, of the current level, leaves) */
    int32_t head = 0, levels = 0;
    while (head < tail) {
        int32_t level_end = tail;
        levels++;
        for (; head < level_end; head++) {
            int32_t u = seq[head];
#if defined(__GNUC__) || defined(__clang__)
            /* the wavefront jumps across memory: fetch the rows of nodes a few pops ahead */
            if (head + 16 < tail) __builtin_prefetch(&ptr[seq[head + 16]]);
            if (head + 8 < tail) {
                int32_t w = ptr[seq[head + 8]];
                __builtin_prefetch(&he[2 * w]);
                __builtin_prefetch(&out[w]);
            }
#endif
            for (int32_t k = ptr[u], e = ptr[u + 1]; k < e; k++)
                if (out[k] && --indeg[he[2 * k]] == 0) seq[tail++] = he[2 * k];
        }
    }
    int32_t left = n - tail;
    if (left == 0) {
        *n_levels = levels;
        free(indeg); free(out);
        tc_tets_of(seq, n, n_tets, order);
        return 0;
    }
    /* Stalled: the nodes left (in-degree > 0) are on or behind cycles, and every
     * successor of such a node is left too. Their strongly connected components, in
     * topological order, finish the order; each cyclic one is emitted contiguously. */
    int32_t *buf = (int32_t *)malloc(sizeof(int32_t) * (size_t)n * 8);
    if (!buf) { free(indeg); free(out); return TC_ENOMEM; }
    int32_t *comp = buf, *index = buf + n, *low = buf + 2 * n, *stack = buf + 3 * n;
    int32_t *cn = buf + 4 * n, *ce = buf + 5 * n, *hmax = buf + 6 * n, *height = buf + 7 * n;
    int32_t *roots = indeg; /* reuse: the nodes left, in index order */
    int32_t n_roots = 0;
    for (int32_t u = 0; u < n; u++)
        if (indeg[u] > 0) roots[n_roots++] = u;
    tc_graph g = {ptr, he, sgn, 2, out};
    int32_t k = tc_tarjan(&g, n, roots, n_roots, comp, index, low, stack, cn, ce, hmax, height);
    /* counting sort of the left nodes by reversed completion order (= topological) */
    int32_t *start = index; /* k + 1 <= n entries */
    memset(start, 0, sizeof(int32_t) * (size_t)(k + 1));
    for (int32_t r = 0; r < n_roots; r++) start[k - comp[roots[r]]]++;
    for (int32_t c = 0, s = 0; c <= k; c++) { int32_t t = start[c]; start[c] = s; s += t; }
    /* start[c+1] is now the offset of topological component c; fill seq after tail */
    int32_t ng = 0, maxlev = 0;
    for (int32_t r = 0; r < n_roots; r++) {
        int32_t u = roots[r], c = k - 1 - comp[u];
        seq[tail + start[c + 1]++] = u;
    }
    /* start[c+1] is the end of component c; the longest path of the condensation is the
     * greatest height */
    for (int32_t c = 0, lo = 0; c < k; c++) {
        int32_t hi = start[c + 1];
        if (hi - lo > 1) { group_ptr[2 * ng] = tail + lo; group_ptr[2 * ng + 1] = tail + hi; ng++; }
        if (height[k - 1 - c] > maxlev) maxlev = height[k - 1 - c];
        lo = hi;
    }
    *n_groups = ng;
    *n_levels = levels + maxlev;
    free(buf);
    free(indeg);
    free(out);
    tc_tets_of(seq, n, n_tets, order);
    return left;
}

/* ---------------------------------------------------------------- triangle primitives
 * The same arithmetic as the numpy references (core/geometry): products and sums in the
 * same order, no fused multiply-add (-ffp-contract=off), numpy's pairwise summation and
 * the order in which numpy 1.26's einsum adds a 3-term dot product (two SIMD lanes:
 * (x0 + x2) + x1), so results agree to the bit on this numpy and the convexification
 * takes the same decisions; elsewhere they differ by an ulp at most per term. */

static int tc_check_tris(int64_t nv, int64_t nt, const int64_t *tris) {
    for (int64_t i = 0; i < 3 * nt; i++)
        if (tris[i] < 0 || tris[i] >= nv) return 0;
    return 1;
}

/* numpy's pairwise_sum for doubles (loops_utils.h), stride 1 */
static double tc_pairwise_sum(const double *a, int64_t n) {
    if (n < 8) {
        double res = 0.;
        for (int64_t i = 0; i < n; i++) res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8], res;
        int64_t i;
        for (int j = 0; j < 8; j++) r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++) r[j] += a[i + j];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    return tc_pairwise_sum(a, n2) + tc_pairwise_sum(a + n2, n - n2);
}

/* Unit normal (nt, 3), offset d (nt) with n.x + d = 0 through the vertex mean, and area
 * (nt) of each triangle; zero-area triangles keep their zero normal. */
TC_API int32_t tc_triangle_planes(int64_t nv, const double *verts, int64_t nt, const int64_t *tris,
                                  double *normal, double *offset, double *area) {
    if (!tc_check_tris(nv, nt, tris)) return TC_EINPUT;
    for (int64_t t = 0; t < nt; t++) {
        const double *p0 = verts + 3 * tris[3 * t], *p1 = verts + 3 * tris[3 * t + 1], *p2 = verts + 3 * tris[3 * t + 2];
        double a0 = p1[0] - p0[0], a1 = p1[1] - p0[1], a2 = p1[2] - p0[2];
        double b0 = p2[0] - p0[0], b1 = p2[1] - p0[1], b2 = p2[2] - p0[2];
        double c0 = a1 * b2 - a2 * b1, c1 = a2 * b0 - a0 * b2, c2 = a0 * b1 - a1 * b0;
        double s = c0 * c0;
        s += c1 * c1;
        s += c2 * c2;
        double len = sqrt(s), div = len > 0 ? len : 1.0;
        c0 /= div; c1 /= div; c2 /= div;
        double m0 = ((p0[0] + p1[0]) + p2[0]) / 3.0, m1 = ((p0[1] + p1[1]) + p2[1]) / 3.0;
        double m2 = ((p0[2] + p1[2]) + p2[2]) / 3.0;
        double d = (c0 * m0 + c2 * m2) + c1 * m1; /* einsum's order: 2 SIMD lanes */
        normal[3 * t] = c0; normal[3 * t + 1] = c1; normal[3 * t + 2] = c2;
        offset[t] = -d;
        area[t] = 0.5 * len;
    }
    return 0;
}

/* Volume enclosed by a closed triangle surface, about its first vertex; scratch (nt). */
TC_API int32_t tc_surface_volume(int64_t nv, const double *verts, int64_t nt, const int64_t *tris,
                                 double *scratch, double *volume) {
    if (!tc_check_tris(nv, nt, tris)) return TC_EINPUT;
    if (nt == 0) { *volume = 0.0; return 0; }
    const double *o = verts + 3 * tris[0];
    for (int64_t t = 0; t < nt; t++) {
        const double *q0 = verts + 3 * tris[3 * t], *q1 = verts + 3 * tris[3 * t + 1], *q2 = verts + 3 * tris[3 * t + 2];
        double a0 = q0[0] - o[0], a1 = q0[1] - o[1], a2 = q0[2] - o[2];
        double b0 = q1[0] - o[0], b1 = q1[1] - o[1], b2 = q1[2] - o[2];
        double e0 = q2[0] - o[0], e1 = q2[1] - o[1], e2 = q2[2] - o[2];
        double c0 = a1 * b2 - a2 * b1, c1 = a2 * b0 - a0 * b2, c2 = a0 * b1 - a1 * b0;
        double s = (c0 * e0 + c2 * e2) + c1 * e1;
        scratch[t] = s;
    }
    *volume = tc_pairwise_sum(scratch, nt) / 6.0; /* what ndarray.sum does */
    return 0;
}

/* Manifold edges of a triangle mesh: pairs (h1, h2) of half-edges h = 3*tri + corner
 * whose undirected edge is used exactly twice, in opposite directions. The same pairs in
 * the same order as the numpy reference (a stable sort of the half-edges by
 * min(v) * nv + max(v)): here a counting sort by the smaller vertex, then a stable
 * insertion sort by the larger one inside each (small) bucket. scratch: 3 nt + 2 (nv + 1)
 * int64. Returns the number of pairs written to h1, h2 (each 3 nt / 2 long at most). */
static inline int64_t tc_he_end(const int64_t *tris, int64_t h) { return tris[h - h % 3 + (h % 3 + 1) % 3]; }

TC_API int64_t tc_manifold_edge_pairs(int64_t nv, int64_t nt, const int64_t *tris, int64_t *scratch,
                                      int64_t *h1, int64_t *h2) {
    if (!tc_check_tris(nv, nt, tris)) return TC_EINPUT;
    int64_t nh = 3 * nt;
    int64_t *sorted = scratch, *begin = scratch + nh, *fill = scratch + nh + nv + 1;
    for (int64_t v = 0; v <= nv; v++) begin[v] = 0;
    for (int64_t h = 0; h < nh; h++) {
        int64_t a = tris[h], b = tc_he_end(tris, h);
        begin[(a < b ? a : b) + 1]++;
    }
    for (int64_t v = 0; v < nv; v++) begin[v + 1] += begin[v];
    for (int64_t v = 0; v <= nv; v++) fill[v] = begin[v];
    for (int64_t h = 0; h < nh; h++) { /* in h order: stable */
        int64_t a = tris[h], b = tc_he_end(tris, h);
        int64_t lo = a < b ? a : b, hi = a < b ? b : a;
        int64_t pos = fill[lo]++;
        while (pos > begin[lo]) { /* insertion by hi inside bucket lo */
            int64_t q = sorted[pos - 1];
            int64_t qa = tris[q], qb = tc_he_end(tris, q);
            if ((qa < qb ? qb : qa) <= hi) break;
            sorted[pos] = q;
            pos--;
        }
        sorted[pos] = h;
    }
    int64_t n_pairs = 0;
    for (int64_t i = 0; i < nh;) {
        int64_t h = sorted[i];
        int64_t a = tris[h], b = tc_he_end(tris, h);
        int64_t j = i + 1;
        while (j < nh) {
            int64_t q = sorted[j];
            int64_t qa = tris[q], qb = tc_he_end(tris, q);
            if (!((qa == a && qb == b) || (qa == b && qb == a))) break;
            j++;
        }
        if (j - i == 2 && a == tc_he_end(tris, sorted[i + 1])) { /* opposite directions */
            h1[n_pairs] = h;
            h2[n_pairs] = sorted[i + 1];
            n_pairs++;
        }
        i = j;
    }
    return n_pairs;
}

/* ---------------------------------------------------------------- tet pairs
 * The exact visibility relation of two tets (core/visibility/tet_pairs.py is the numpy
 * reference, same tests, same tolerances): whether a view ray passes through both
 * (separating axes of the projections, or planes through the eye and an edge), and
 * which one is in front (the best of the 44 candidate separating planes: 4 faces of
 * each, and a plane through an edge of one parallel to an edge of the other). */
static const int tc_edge[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
static const int tc_face[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

static inline void tc_sub(const double *a, const double *b, double *o) {
    o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2];
}
static inline void tc_cross(const double *a, const double *b, double *o) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static inline double tc_dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline double tc_norm(const double *a) { return sqrt(tc_dot(a, a)); }
static inline double tc_absmax(const double *a) {
    double m = fabs(a[0]);
    if (fabs(a[1]) > m) m = fabs(a[1]);
    if (fabs(a[2]) > m) m = fabs(a[2]);
    return m;
}

/* min and max of n . P[q] (+ off) over the 4 points of a tet */
static inline void tc_range(const double *n, const double *P, double off, double *lo, double *hi) {
    double a = tc_dot(n, P) + off;
    *lo = *hi = a;
    for (int q = 1; q < 4; q++) {
        a = tc_dot(n, P + 3 * q) + off;
        if (a < *lo) *lo = a;
        if (a > *hi) *hi = a;
    }
}

static int tc_share_rays(const double *A, const double *B, int persp, const double *v, double tol) {
    double RA[12], RB[12];
    const double *PA = A, *PB = B;
    if (persp) {
        double ca[3] = {0, 0, 0}, cb[3] = {0, 0, 0}, w[3];
        for (int q = 0; q < 4; q++)
            for (int c = 0; c < 3; c++) {
                RA[3 * q + c] = A[3 * q + c] - v[c];
                RB[3 * q + c] = B[3 * q + c] - v[c];
                ca[c] += RA[3 * q + c] / 4; cb[c] += RB[3 * q + c] / 4;
            }
        double la = tc_norm(ca), lb = tc_norm(cb);
        if (la < 1e-300) la = 1e-300;
        if (lb < 1e-300) lb = 1e-300;
        for (int c = 0; c < 3; c++) w[c] = ca[c] / la + cb[c] / lb;
        double fa, fb;
        tc_range(w, RA, 0.0, &fa, &la);
        tc_range(w, RB, 0.0, &fb, &lb);
        if (!(fa > 0 && fb > 0)) return 1; /* too close to project: a superset */
        PA = RA; PB = RB;
    }
    for (int t = 0; t < 2; t++) {
        const double *P = t ? PB : PA;
        for (int k = 0; k < 6; k++) {
            double e[3], n[3];
            tc_sub(P + 3 * tc_edge[k][1], P + 3 * tc_edge[k][0], e);
            if (persp) tc_cross(P + 3 * tc_edge[k][0], e, n);
            else tc_cross(e, v, n);
            double ln = tc_norm(n), sc = tc_absmax(e);
            if (sc < 1e-300) sc = 1e-300;
            double lim = 1e-12 * sc * (persp ? tc_norm(P + 3 * tc_edge[k][0]) + sc : 1.0);
            if (!(ln > lim)) continue;
            double alo, ahi, blo, bhi, tt = tol * ln;
            tc_range(n, PA, 0.0, &alo, &ahi);
            tc_range(n, PB, 0.0, &blo, &bhi);
            int apart = persp ? ((ahi <= tt && blo >= -tt) || (bhi <= tt && alo >= -tt))
                              : (ahi <= blo + tt || bhi <= alo + tt);
            if (apart) return 0;
        }
    }
    return 1;
}

static int tc_front_of(const double *A, const double *B, int persp, const double *v, double tol) {
    double ea[6][3], eb[6][3], ref = 0;
    for (int k = 0; k < 6; k++) {
        tc_sub(A + 3 * tc_edge[k][1], A + 3 * tc_edge[k][0], ea[k]);
        tc_sub(B + 3 * tc_edge[k][1], B + 3 * tc_edge[k][0], eb[k]);
        if (tc_absmax(ea[k]) > ref) ref = tc_absmax(ea[k]);
        if (tc_absmax(eb[k]) > ref) ref = tc_absmax(eb[k]);
    }
    double best = -INFINITY, best_s = 0, best_flip = 1;
    for (int c = 0; c < 44; c++) {
        double n[3], u[3], w[3];
        const double *p;
        if (c < 8) {
            const double *P = c < 4 ? A : B;
            const int *f = tc_face[c & 3];
            tc_sub(P + 3 * f[1], P + 3 * f[0], u);
            tc_sub(P + 3 * f[2], P + 3 * f[0], w);
            tc_cross(u, w, n);
            p = P + 3 * f[0];
        } else {
            int i = (c - 8) / 6, j = (c - 8) % 6;
            tc_cross(ea[i], eb[j], n);
            p = A + 3 * tc_edge[i][0];
        }
        double ln = tc_norm(n);
        if (!(ln > 1e-12 * ref * ref)) continue;
        n[0] /= ln; n[1] /= ln; n[2] /= ln;
        double d = -tc_dot(n, p), alo, ahi, blo, bhi;
        tc_range(n, A, d, &alo, &ahi);
        tc_range(n, B, d, &blo, &bhi);
        double m1 = blo - ahi, m2 = alo - bhi, m = m1 > m2 ? m1 : m2;
        if (m > best) {
            best = m;
            best_flip = m1 >= m2 ? 1.0 : -1.0;
            /* the separating plane lies between the extremes, not always through p */
            double mid = (m1 >= m2 ? ahi + blo : alo + bhi) / 2;
            best_s = persp ? tc_dot(n, v) + d - mid : -tc_dot(n, v);
            if (m >= 0) break; /* separates: any such plane gives the same answer */
        }
    }
    if (!(best >= -tol)) return 0;
    double s = best_s * best_flip;
    return s > 0 ? 1 : (s < 0 ? -1 : 0);
}

/* out[k] for the pair (pi[k], pj[k]) of tets X (g, 4, 3): 0 no view ray through both,
 * +1 pj is in front (a ray meets it first), -1 pi is, 2 they share rays but no plane
 * separates them (both orders: a superset). view: the eye (persp) or the unit direction. */
TC_API int32_t tc_tet_pairs(int64_t g, const double *X, int64_t k, const int64_t *pi, const int64_t *pj,
                            int32_t persp, const double *view, double tol, int8_t *out) {
    for (int64_t q = 0; q < k; q++)
        if (pi[q] < 0 || pi[q] >= g || pj[q] < 0 || pj[q] >= g) return TC_EINPUT;
    for (int64_t q = 0; q < k; q++) {
        const double *A = X + 12 * pi[q], *B = X + 12 * pj[q];
        if (!tc_share_rays(A, B, persp, view, tol)) { out[q] = 0; continue; }
        int f = tc_front_of(A, B, persp, view, tol);
        out[q] = (int8_t)(f == 0 ? 2 : f);
    }
    return 0;
}

/* Candidate tet pairs of a sweep (tet_pairs.candidate_pairs is the numpy reference): tets
 * sorted by the low end of their sweep interval; tet j > i is tested while j < hi[i]. A
 * pair is kept when the centres q (g, 3) are within the radii's sum: a distance
 * (orthographic) or the angle between unit directions (perspective). Returns the number
 * of pairs written to oi, oj (at most cap). */
TC_API int64_t tc_near_pairs(int64_t g, const double *q, const double *r, const int64_t *hi, int32_t persp,
                             int64_t cap, int64_t *oi, int64_t *oj) {
    int64_t k = 0;
    for (int64_t i = 0; i < g; i++) {
        if (hi[i] > g) return TC_EINPUT;
        const double *a = q + 3 * i;
        for (int64_t j = i + 1; j < hi[i]; j++) {
            const double *b = q + 3 * j;
            int near;
            if (persp) {
                double d = tc_dot(a, b);
                d = d < -1 ? -1 : (d > 1 ? 1 : d);
                near = acos(d) <= r[i] + r[j] + 1e-12;
            } else {
                double e[3];
                tc_sub(a, b, e);
                near = tc_norm(e) <= r[i] + r[j];
            }
            if (near) {
                if (k >= cap) return TC_EINPUT;
                oi[k] = i; oj[k] = j; k++;
            }
        }
    }
    return k;
}

/* ---------------------------------------------------------------- group pairs
 * The relation among the boundary tets of the cyclic groups of one view in one pass
 * (tet_pairs.pair_relation is the numpy reference): candidates come from a uniform grid
 * over the tets' projected bounding boxes (screen space), each pair once, and only pairs
 * that can follow each other along a ray with imaginary cells between them: the ray leaves
 * the front tet through one of its boundary faces that faces away from the viewer and
 * enters the back tet through one that faces the viewer. Tets that do not project (a
 * vertex at or behind the plane through the eye) or whose box covers much of the grid are
 * "wide": paired with every other tet. */
static void tc_facing(const double *A, uint8_t bmask, int persp, const double *v, int *away, int *toward) {
    *away = *toward = 0; /* bit l: local face l faces away / towards the viewer */
    for (int l = 0; l < 4; l++) {
        if (!(bmask >> l & 1)) continue;
        const int *f = tc_face[l];
        double u[3], w[3], n[3], o[3];
        tc_sub(A + 3 * f[1], A + 3 * f[0], u);
        tc_sub(A + 3 * f[2], A + 3 * f[0], w);
        tc_cross(u, w, n);
        tc_sub(A + 3 * l, A + 3 * f[0], o);
        double inward = tc_dot(n, o), s;
        if (persp) {
            double e[3];
            tc_sub(v, A + 3 * f[0], e);
            s = tc_dot(n, e);
        } else {
            s = -tc_dot(n, v);
        }
        if (inward > 0) s = -s; /* an inverted tet: its faces' vertex order points in */
        if (s > 0) *toward |= 1 << l;
        if (s < 0) *away |= 1 << l;
    }
}

static int tc_cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static inline int32_t tc_cell(double x, double x0, double inv, int32_t G) {
    double c = floor((x - x0) * inv);
    if (!(c >= 0)) return 0;
    if (c >= G) return G - 1;
    return (int32_t)c;
}

/* tc_share_rays with each tet's half done once: its points (relative to the eye in
 * perspective), the six axes of its edges, their validity and the tet's own range on each.
 * The same operations in the same order as tc_share_rays, so the same answers. */
typedef struct { double P[12], n[6][3], ln[6], lo[6], hi[6], cd[3]; uint8_t ok[6]; } tc_sat;

static void tc_sat_init(tc_sat *S, const double *A, int persp, const double *v) {
    if (persp) {
        double ca[3] = {0, 0, 0};
        for (int q = 0; q < 4; q++)
            for (int c = 0; c < 3; c++) {
                S->P[3 * q + c] = A[3 * q + c] - v[c];
                ca[c] += S->P[3 * q + c] / 4;
            }
        double la = tc_norm(ca);
        if (la < 1e-300) la = 1e-300;
        for (int c = 0; c < 3; c++) S->cd[c] = ca[c] / la;
    } else {
        memcpy(S->P, A, sizeof(double) * 12);
    }
    for (int k = 0; k < 6; k++) {
        double e[3];
        tc_sub(S->P + 3 * tc_edge[k][1], S->P + 3 * tc_edge[k][0], e);
        if (persp) tc_cross(S->P + 3 * tc_edge[k][0], e, S->n[k]);
        else tc_cross(e, v, S->n[k]);
        double ln = tc_norm(S->n[k]), sc = tc_absmax(e);
        if (sc < 1e-300) sc = 1e-300;
        double lim = 1e-12 * sc * (persp ? tc_norm(S->P + 3 * tc_edge[k][0]) + sc : 1.0);
        S->ok[k] = ln > lim;
        S->ln[k] = ln;
        tc_range(S->n[k], S->P, 0.0, &S->lo[k], &S->hi[k]);
    }
}

static int tc_share_rays_sat(const tc_sat *SA, const tc_sat *SB, int persp, double tol) {
    if (persp) {
        double w[3], fa, fb, x;
        for (int c = 0; c < 3; c++) w[c] = SA->cd[c] + SB->cd[c];
        tc_range(w, SA->P, 0.0, &fa, &x);
        tc_range(w, SB->P, 0.0, &fb, &x);
        if (!(fa > 0 && fb > 0)) return 1; /* too close to project: a superset */
    }
    for (int t = 0; t < 2; t++) {
        const tc_sat *S = t ? SB : SA, *O = t ? SA : SB;
        for (int k = 0; k < 6; k++) {
            if (!S->ok[k]) continue;
            double olo, ohi, tt = tol * S->ln[k];
            tc_range(S->n[k], O->P, 0.0, &olo, &ohi);
            double alo = t ? olo : S->lo[k], ahi = t ? ohi : S->hi[k];
            double blo = t ? S->lo[k] : olo, bhi = t ? S->hi[k] : ohi;
            int apart = persp ? ((ahi <= tt && blo >= -tt) || (bhi <= tt && alo >= -tt))
                              : (ahi <= blo + tt || bhi <= alo + tt);
            if (apart) return 0;
        }
    }
    return 1;
}

/* a growing list of (i, j, code) rows */
typedef struct { int64_t *i, *j; int8_t *c; int64_t n, cap; int fail; } tc_rows;

static void tc_rows_push(tc_rows *o, int64_t i, int64_t j, int8_t c) {
    if (o->n == o->cap) {
        int64_t cap = o->cap ? 2 * o->cap : 1024;
        int64_t *ni = (int64_t *)realloc(o->i, sizeof(int64_t) * (size_t)cap);
        if (ni) o->i = ni;
        int64_t *nj = (int64_t *)realloc(o->j, sizeof(int64_t) * (size_t)cap);
        if (nj) o->j = nj;
        int8_t *nc = (int8_t *)realloc(o->c, (size_t)cap);
        if (nc) o->c = nc;
        if (!ni || !nj || !nc) { o->fail = 1; return; }
        o->cap = cap;
    }
    o->i[o->n] = i; o->j[o->n] = j; o->c[o->n] = c; o->n++;
}

static void tc_rows_free(tc_rows *o) { free(o->i); free(o->j); free(o->c); }

/* pair (i < j): append (i, j, code) when it counts */
static inline void tc_pair_edge(const double *X, const tc_sat *sat, const uint8_t *fl, int64_t i, int64_t j,
                                int persp, const double *v, double tol, tc_rows *o) {
    const double *A = X + 12 * i, *B = X + 12 * j;
    if (!tc_share_rays_sat(sat + i, sat + j, persp, tol)) return;
    int f = tc_front_of(A, B, persp, v, tol), code;
    if (f == 0) code = 2;
    else if (f > 0) { if (!((fl[j] & 1) && (fl[i] & 2))) return; code = 1; } /* j in front */
    else { if (!((fl[i] & 1) && (fl[j] & 2))) return; code = -1; }
    tc_rows_push(o, i, j, (int8_t)code);
}

static inline int tc_useful(const uint8_t *fl, int64_t i, int64_t j) {
    return ((fl[i] & 1) && (fl[j] & 2)) || ((fl[j] & 1) && (fl[i] & 2));
}

/* box b (4: x lo, hi, y lo, hi) of the projected vertices P (8) of the faces in mask */
static void tc_face_box(const double *P, int mask, double *b) {
    b[0] = b[2] = INFINITY; b[1] = b[3] = -INFINITY;
    for (int l = 0; l < 4; l++) {
        if (!(mask >> l & 1)) continue;
        for (int q = 0; q < 3; q++) {
            const double *p = P + 2 * tc_face[l][q];
            if (p[0] < b[0]) b[0] = p[0];
            if (p[0] > b[1]) b[1] = p[0];
            if (p[1] < b[2]) b[2] = p[1];
            if (p[1] > b[3]) b[3] = p[1];
        }
    }
}

static inline int tc_boxes_meet(const double *a, const double *b) {
    return fmax(a[0], b[0]) <= fmin(a[1], b[1]) && fmax(a[2], b[2]) <= fmin(a[3], b[3]);
}

/* The rows of tc_group_pairs, appended to o; returns their number or TC_ENOMEM. A pair
 * is a candidate when the box of one tet's away faces meets the box of the other's toward
 * faces (projected; a ray through both faces is in both boxes). */
static int64_t tc_group_rows(int64_t g, const double *X, const int32_t *label, const uint8_t *bmask,
                             int32_t persp, const double *view, double tol, tc_rows *o) {
    if (g < 2) return 0;
    uint8_t *fl = (uint8_t *)calloc((size_t)g, 1);
    double *box = (double *)malloc(sizeof(double) * 12 * (size_t)g); /* tet, away, toward boxes */
    double *ext = (double *)malloc(sizeof(double) * (size_t)g);
    int64_t *wide = (int64_t *)malloc(sizeof(int64_t) * (size_t)g);
    tc_sat *sat = (tc_sat *)malloc(sizeof(tc_sat) * (size_t)g);
    int32_t *cnt = NULL, *ent = NULL, *cov = NULL;
    double *cone = NULL;
    if (!fl || !box || !ext || !wide || !sat) goto oom;
    /* the image plane: axes u, w and, for a perspective view, the forward axis f */
    double u[3], w[3], f[3] = {0, 0, 0};
    if (persp) {
        for (int64_t i = 0; i < g; i++) {
            double c[3] = {0, 0, 0};
            for (int q = 0; q < 4; q++)
                for (int a = 0; a < 3; a++) c[a] += (X[12 * i + 3 * q + a] - view[a]) / 4;
            double l = tc_norm(c);
            if (l > 0) for (int a = 0; a < 3; a++) f[a] += c[a] / l;
        }
    } else {
        for (int a = 0; a < 3; a++) f[a] = view[a];
    }
    double lf = tc_norm(f);
    if (!(lf > 0)) { f[0] = 0; f[1] = 0; f[2] = 1; lf = 1; }
    for (int a = 0; a < 3; a++) f[a] /= lf;
    double t0[3] = {1, 0, 0};
    if (fabs(f[0]) > 0.6) { t0[0] = 0; t0[1] = 1; }
    tc_cross(f, t0, u);
    double lu = tc_norm(u);
    for (int a = 0; a < 3; a++) u[a] /= lu;
    tc_cross(f, u, w);
    int64_t n_wide = 0, n_box = 0;
    for (int64_t i = 0; i < g; i++) {
        int away, toward;
        tc_facing(X + 12 * i, bmask[i], persp, view, &away, &toward);
        fl[i] = (uint8_t)((away != 0) | (toward != 0) << 1);
        if (!fl[i]) continue; /* no boundary face a ray crosses: never a neighbour across imaginary cells */
        tc_sat_init(sat + i, X + 12 * i, persp, view);
        double P[8];
        int proj = 1;
        for (int q = 0; q < 4; q++) {
            const double *p = X + 12 * i + 3 * q;
            double r[3] = {p[0], p[1], p[2]};
            if (persp) {
                tc_sub(p, view, r);
                double d = tc_dot(r, f);
                if (!(d > 1e-9 * tc_norm(r))) { proj = 0; break; }
                P[2 * q] = tc_dot(r, u) / d; P[2 * q + 1] = tc_dot(r, w) / d;
            } else {
                P[2 * q] = tc_dot(r, u); P[2 * q + 1] = tc_dot(r, w);
            }
        }
        double *b = box + 12 * i;
        if (proj) {
            tc_face_box(P, 15, b);
            tc_face_box(P, away, b + 4);
            tc_face_box(P, toward, b + 8);
        }
        if (!proj || !isfinite(b[0] + b[1] + b[2] + b[3])) { fl[i] |= 4; wide[n_wide++] = i; continue; }
        fl[i] |= 8; /* its boxes are the projection's */
        ext[n_box++] = fmax(b[1] - b[0], b[3] - b[2]);
    }
    /* the grid: cells about the median box size, at most about 4 cells per tet */
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int64_t i = 0; i < g; i++) {
        if (!fl[i] || (fl[i] & 4)) continue;
        const double *b = box + 12 * i;
        if (b[0] < lo[0]) lo[0] = b[0];
        if (b[1] > hi[0]) hi[0] = b[1];
        if (b[2] < lo[1]) lo[1] = b[2];
        if (b[3] > hi[1]) hi[1] = b[3];
    }
    int64_t G = 1, Gx = 1, Gy = 1;
    double x0 = 0, y0 = 0, inv = 1;
    if (n_box > 0) {
        qsort(ext, (size_t)n_box, sizeof(double), tc_cmp_double);
        double span = fmax(hi[0] - lo[0], hi[1] - lo[1]);
        double eps = 1e-9 * (span > 0 ? span : 1.0) + 1e-300;
        double cs = fmax(ext[n_box / 2], span / 4096);
        if (!(cs > 0)) cs = 1.0;
        for (;;) {
            Gx = (int64_t)((hi[0] - lo[0]) / cs) + 1;
            Gy = (int64_t)((hi[1] - lo[1]) / cs) + 1;
            if (Gx * Gy <= 4 * n_box + 64) break;
            cs *= 1.5;
        }
        G = Gx * Gy;
        x0 = lo[0] - eps; y0 = lo[1] - eps; inv = 1.0 / cs;
        /* two lists per cell: tets by their away box (cells 0..G-1), by their toward box (G..2G-1) */
        cnt = (int32_t *)calloc(2 * (size_t)G + 1, sizeof(int32_t));
        cov = (int32_t *)malloc(sizeof(int32_t) * 8 * (size_t)g);
        if (!cnt || !cov) goto oom;
        int64_t limit = G / 8 > 64 ? G / 8 : 64, total = 0;
        for (int64_t i = 0; i < g; i++) {
            if (!fl[i] || (fl[i] & 4)) continue;
            for (int k = 0; k < 12; k += 2) { box[12 * i + k] -= eps; box[12 * i + k + 1] += eps; } /* inflated */
            const double *b = box + 12 * i;
            int32_t c0 = tc_cell(b[0], x0, inv, (int32_t)Gx), c1 = tc_cell(b[1], x0, inv, (int32_t)Gx);
            int32_t c2 = tc_cell(b[2], y0, inv, (int32_t)Gy), c3 = tc_cell(b[3], y0, inv, (int32_t)Gy);
            if ((int64_t)(c1 - c0 + 1) * (c3 - c2 + 1) > limit) { fl[i] |= 4; wide[n_wide++] = i; continue; }
            for (int side = 0; side < 2; side++) {
                int32_t *c = cov + 8 * i + 4 * side;
                const double *bb = b + 4 + 4 * side;
                if (!(fl[i] >> side & 1)) { c[0] = 1; c[1] = 0; continue; } /* no such faces: no cells */
                c[0] = tc_cell(bb[0], x0, inv, (int32_t)Gx); c[1] = tc_cell(bb[1], x0, inv, (int32_t)Gx);
                c[2] = tc_cell(bb[2], y0, inv, (int32_t)Gy); c[3] = tc_cell(bb[3], y0, inv, (int32_t)Gy);
                total += (int64_t)(c[1] - c[0] + 1) * (c[3] - c[2] + 1);
                for (int32_t cy = c[2]; cy <= c[3]; cy++)
                    for (int32_t cx = c[0]; cx <= c[1]; cx++) cnt[side * G + (int64_t)cy * Gx + cx + 1]++;
            }
        }
        for (int64_t c = 0; c < 2 * G; c++) cnt[c + 1] += cnt[c];
        ent = (int32_t *)malloc(sizeof(int32_t) * (size_t)(total > 0 ? total : 1));
        if (!ent) goto oom;
        for (int64_t i = 0; i < g; i++) {
            if (!fl[i] || (fl[i] & 4)) continue;
            for (int side = 0; side < 2; side++) {
                const int32_t *c = cov + 8 * i + 4 * side;
                if (c[0] > c[1]) continue;
                for (int32_t cy = c[2]; cy <= c[3]; cy++)
                    for (int32_t cx = c[0]; cx <= c[1]; cx++) ent[cnt[side * G + (int64_t)cy * Gx + cx]++] = (int32_t)i;
            }
        }
        for (int64_t c = 2 * G; c > 0; c--) cnt[c] = cnt[c - 1]; /* back to starts */
        cnt[0] = 0;
        for (int64_t c = 0; c < G; c++) {
            int32_t cx = (int32_t)(c % Gx), cy = (int32_t)(c / Gx);
            for (int32_t a = cnt[c]; a < cnt[c + 1]; a++) {
                int64_t p = ent[a];
                const double *ap = box + 12 * p + 4;
                for (int32_t b = cnt[G + c]; b < cnt[G + c + 1]; b++) {
                    int64_t q = ent[b];
                    if (q == p || label[p] != label[q]) continue;
                    const double *tq = box + 12 * q + 8;
                    double mx = fmax(ap[0], tq[0]), my = fmax(ap[2], tq[2]);
                    if (mx > fmin(ap[1], tq[1]) || my > fmin(ap[3], tq[3])) continue;
                    /* each (away, toward) pair once: in the cell of the overlap's low corner */
                    if (tc_cell(mx, x0, inv, (int32_t)Gx) != cx || tc_cell(my, y0, inv, (int32_t)Gy) != cy) continue;
                    /* a pair that meets both ways is tested once, from its smaller away tet */
                    if (q < p && (fl[q] & 1) && (fl[p] & 2) && tc_boxes_meet(box + 12 * q + 4, box + 12 * p + 8))
                        continue;
                    tc_pair_edge(X, sat, fl, p < q ? p : q, p < q ? q : p, persp, view, tol, o);
                }
            }
        }
    }
    /* wide tets meet every other one whose face boxes (both projected) or, in perspective,
     * whose cone from the eye overlaps theirs (tet_pairs._bounds: pi for one next to the eye) */
    if (n_wide && persp) {
        cone = (double *)malloc(sizeof(double) * 4 * (size_t)g);
        if (!cone) goto oom;
        for (int64_t i = 0; i < g; i++) {
            double c[3] = {0, 0, 0}, rad = 0, *q = cone + 4 * i;
            for (int p = 0; p < 4; p++)
                for (int a = 0; a < 3; a++) c[a] += X[12 * i + 3 * p + a] / 4;
            for (int p = 0; p < 4; p++) {
                double e[3];
                tc_sub(X + 12 * i + 3 * p, c, e);
                if (tc_norm(e) > rad) rad = tc_norm(e);
            }
            tc_sub(c, view, q);
            double dist = tc_norm(q);
            for (int a = 0; a < 3; a++) q[a] /= dist > 1e-300 ? dist : 1e-300;
            q[3] = dist > rad * 1.0001 ? asin(fmin(rad / dist, 1.0)) : 3.141592653589793;
        }
    }
    for (int64_t a = 0; a < n_wide; a++) {
        int64_t wd = wide[a];
        for (int64_t t = 0; t < g; t++) {
            if (t == wd || !fl[t] || label[t] != label[wd]) continue;
            if ((fl[t] & 4) && t < wd) continue; /* two wide tets: once */
            if (!tc_useful(fl, wd, t)) continue;
            if ((fl[t] & 8) && (fl[wd] & 8)) {
                const double *bw = box + 12 * wd, *bt = box + 12 * t;
                if (!((fl[wd] & 1) && (fl[t] & 2) && tc_boxes_meet(bw + 4, bt + 8)) &&
                    !((fl[t] & 1) && (fl[wd] & 2) && tc_boxes_meet(bt + 4, bw + 8)))
                    continue;
            } else if (cone) {
                const double *qi = cone + 4 * wd, *qj = cone + 4 * t;
                double d = tc_dot(qi, qj);
                d = d < -1 ? -1 : (d > 1 ? 1 : d);
                if (acos(d) > qi[3] + qj[3] + 1e-12) continue;
            }
            int64_t i = wd < t ? wd : t, j = wd < t ? t : wd;
            tc_pair_edge(X, sat, fl, i, j, persp, view, tol, o);
        }
    }
    free(fl); free(box); free(ext); free(wide); free(cnt); free(ent); free(cov); free(cone); free(sat);
    return o->fail ? TC_ENOMEM : o->n;
oom:
    free(fl); free(box); free(ext); free(wide); free(cnt); free(ent); free(cov); free(cone); free(sat);
    return TC_ENOMEM;
}

/* X (g, 4, 3) tets, label (g): only pairs of equal labels, bmask (g): bit l set when local
 * face l (opposite vertex l) is a boundary face. Writes up to cap (i, j, code) rows, code
 * as tc_tet_pairs; returns how many there are (call again with a larger cap when more). */
TC_API int64_t tc_group_pairs(int64_t g, const double *X, const int32_t *label, const uint8_t *bmask,
                              int32_t persp, const double *view, double tol, int64_t cap,
                              int64_t *oi, int64_t *oj, int8_t *oc) {
    if (g < 0) return TC_EINPUT;
    tc_rows o = {0};
    int64_t k = tc_group_rows(g, X, label, bmask, persp, view, tol, &o);
    if (k > 0) {
        int64_t w = k < cap ? k : cap;
        memcpy(oi, o.i, sizeof(int64_t) * (size_t)w);
        memcpy(oj, o.j, sizeof(int64_t) * (size_t)w);
        memcpy(oc, o.c, (size_t)w);
    }
    tc_rows_free(&o);
    return k;
}

/* ---------------------------------------------------------------- order groups
 * tet_pairs.order_groups in one call: the tets of every cyclic group of a view's sort are
 * ordered by the group's tet-tet interfaces (oriented by sgn) plus the relation of its
 * boundary tets (tc_group_rows), the components of that graph in topological order (each
 * group's tets take the group's tet positions in seq); inside a component that still
 * cycles, far to near (depth: distance from the eye, or along the direction).
 *   n nodes (tets are 0..m-1), ptr/he the sort's half-edges, sgn (e) the view's signs,
 *   seq (n) the order (updated in place), spans (ng, 2) the groups' [start, end) in seq,
 *   tets (m, 4) int32 into pts (p, 3), bmask (m) boundary local faces.
 * Outputs: cyc (<= m) the tets of the groups that still cycle, one after the other, and
 * cyc_ptr (<= m + 1) their starts, cyc_ptr[0] = 0; returns their number. */
static int tc_cmp_depth_desc(const void *a, const void *b) {
    double x = ((const double *)a)[0], y = ((const double *)b)[0];
    return (x < y) - (x > y);
}

TC_API int32_t tc_order_groups(int32_t n, int32_t m, const int32_t *ptr, const int32_t *he, const int8_t *sgn,
                               int32_t *seq, int32_t ng, const int64_t *spans, const int32_t *tets,
                               const double *pts, const uint8_t *bmask, int32_t persp, const double *view,
                               double tol, int32_t *cyc, int32_t *cyc_ptr) {
    if (n < 0 || m < 0 || m > n || ng < 0) return TC_EINPUT;
    cyc_ptr[0] = 0;
    int64_t nt = 0;
    for (int32_t j = 0; j < ng; j++) {
        if (spans[2 * j] < 0 || spans[2 * j + 1] > n || spans[2 * j] > spans[2 * j + 1]) return TC_EINPUT;
        for (int64_t p = spans[2 * j]; p < spans[2 * j + 1]; p++) nt += seq[p] < m;
    }
    if (nt < 2) return 0;
    int32_t *loc = (int32_t *)malloc(sizeof(int32_t) * (size_t)n);
    int32_t *T = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt), *gid = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt);
    int32_t *pos = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt);
    int32_t *bl = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt), *blab = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt);
    uint8_t *bm = (uint8_t *)malloc((size_t)nt);
    double *X = (double *)malloc(sizeof(double) * 12 * (size_t)nt);
    int32_t *eb = NULL, *ef = NULL, *cptr = NULL, *adj = NULL, *buf = NULL, *roots = NULL, *by = NULL;
    double *dk = NULL;
    tc_rows rows = {0};
    int32_t result = 0, n_cyc = 0;
    if (!loc || !T || !gid || !pos || !bl || !blab || !bm || !X) { result = TC_ENOMEM; goto done; }
    for (int32_t u = 0; u < n; u++) loc[u] = -1;
    /* the groups' tets (groups of one tet stay as they are) and their positions in seq */
    int64_t t = 0;
    for (int32_t j = 0; j < ng; j++) {
        int64_t first = t;
        for (int64_t p = spans[2 * j]; p < spans[2 * j + 1]; p++)
            if (seq[p] < m) { T[t] = seq[p]; gid[t] = j; pos[t] = (int32_t)p; t++; }
        if (t - first < 2) t = first;
    }
    nt = t;
    if (nt < 2) goto done;
    for (int64_t a = 0; a < nt; a++) loc[T[a]] = (int32_t)a;
    /* edges: the interfaces joining two tets of one group, then the boundary tets' pairs */
    int64_t ne = 0, cap_e = 0;
    for (int64_t a = 0; a < nt; a++)
        for (int32_t h = ptr[T[a]]; h < ptr[T[a] + 1]; h++) cap_e += (he[2 * h] < m && loc[he[2 * h]] >= 0);
    int64_t nb = 0;
    for (int64_t a = 0; a < nt; a++) {
        uint8_t b = bmask[T[a]];
        if (!b) continue;
        bl[nb] = (int32_t)a; blab[nb] = gid[a]; bm[nb] = b;
        const int32_t *tv = tets + 4 * (size_t)T[a];
        for (int q = 0; q < 4; q++)
            for (int c = 0; c < 3; c++) X[12 * nb + 3 * q + c] = pts[3 * (size_t)tv[q] + c];
        nb++;
    }
    if (tc_group_rows(nb, X, blab, bm, persp, view, tol, &rows) < 0) { result = TC_ENOMEM; goto done; }
    for (int64_t r = 0; r < rows.n; r++) cap_e += rows.c[r] == 2 ? 2 : 1;
    eb = (int32_t *)malloc(sizeof(int32_t) * (size_t)(cap_e + 1));
    ef = (int32_t *)malloc(sizeof(int32_t) * (size_t)(cap_e + 1));
    if (!eb || !ef) { result = TC_ENOMEM; goto done; }
    for (int64_t a = 0; a < nt; a++) {
        int32_t u = T[a];
        for (int32_t h = ptr[u]; h < ptr[u + 1]; h++) {
            int32_t v = he[2 * h], code = he[2 * h + 1];
            if (v >= m || loc[v] < 0 || gid[loc[v]] != gid[a] || (code & 1)) continue; /* once: from the src */
            int8_t s = sgn[code >> 1];
            if (s > 0) { eb[ne] = (int32_t)a; ef[ne] = loc[v]; ne++; }
            else if (s < 0) { eb[ne] = loc[v]; ef[ne] = (int32_t)a; ne++; }
        }
    }
    for (int64_t r = 0; r < rows.n; r++) {
        int32_t i = bl[rows.i[r]], j = bl[rows.j[r]];
        if (rows.c[r] == 1 || rows.c[r] == 2) { eb[ne] = i; ef[ne] = j; ne++; }
        if (rows.c[r] == -1 || rows.c[r] == 2) { eb[ne] = j; ef[ne] = i; ne++; }
    }
    /* most groups' relation is acyclic: a Kahn queue orders it; Tarjan only when it stalls */
    cptr = (int32_t *)calloc((size_t)nt + 1, sizeof(int32_t));
    adj = (int32_t *)malloc(sizeof(int32_t) * (size_t)(ne + 1));
    buf = (int32_t *)malloc(sizeof(int32_t) * 6 * (size_t)nt);
    if (!cptr || !adj || !buf) { result = TC_ENOMEM; goto done; }
    for (int64_t e = 0; e < ne; e++) cptr[eb[e] + 1]++;
    for (int64_t a = 0; a < nt; a++) cptr[a + 1] += cptr[a];
    for (int64_t e = 0; e < ne; e++) adj[cptr[eb[e]]++] = ef[e];
    for (int64_t a = nt; a > 0; a--) cptr[a] = cptr[a - 1];
    cptr[0] = 0;
    int32_t *comp = buf, *index = buf + nt, *low = buf + 2 * nt, *stack = buf + 3 * nt, *cn = buf + 4 * nt;
    int32_t *ce = buf + 5 * nt;
    roots = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt);
    by = (int32_t *)malloc(sizeof(int32_t) * (size_t)nt);
    if (!roots || !by) { result = TC_ENOMEM; goto done; }
    {
        int32_t *indeg = comp;
        memset(indeg, 0, sizeof(int32_t) * (size_t)nt);
        for (int64_t e = 0; e < ne; e++) indeg[adj[e]]++;
        int64_t head = 0, tail = 0;
        for (int64_t a = 0; a < nt; a++)
            if (!indeg[a]) by[tail++] = (int32_t)a;
        while (head < tail) {
            int32_t u = by[head++];
            for (int32_t h = cptr[u]; h < cptr[u + 1]; h++)
                if (--indeg[adj[h]] == 0) by[tail++] = adj[h];
        }
        if (tail == nt) goto write_back; /* acyclic: the queue is the order */
    }
    for (int64_t a = 0; a < nt; a++) roots[a] = (int32_t)a;
    tc_graph gr = {cptr, adj, NULL, 1, NULL};
    int32_t k = tc_tarjan(&gr, (int32_t)nt, roots, (int32_t)nt, comp, index, low, stack, cn, ce, NULL, NULL);
    /* tets by topological rank (counting sort), each group's in its own positions */
    int32_t *start = index, *size = low;
    memset(start, 0, sizeof(int32_t) * (size_t)(k + 1));
    for (int64_t a = 0; a < nt; a++) start[k - comp[a]]++;
    for (int32_t c = 0, s = 0; c <= k; c++) { int32_t x = start[c]; start[c] = s; s += x; }
    dk = (double *)malloc(sizeof(double) * 2 * (size_t)nt);
    if (!dk) { result = TC_ENOMEM; goto done; }
    for (int64_t a = 0; a < nt; a++) by[start[k - 1 - comp[a] + 1]++] = (int32_t)a;
    /* start[c + 1] is the end of topological component c */
    for (int32_t c = 0, lo = 0; c < k; c++) {
        int32_t hi = start[c + 1];
        size[c] = hi - lo;
        if (hi - lo > 1) { /* still cycles: far to near */
            for (int32_t q = lo; q < hi; q++) {
                const int32_t *tv = tets + 4 * (size_t)T[by[q]];
                double ctr[3] = {0, 0, 0}, d;
                for (int v = 0; v < 4; v++)
                    for (int a = 0; a < 3; a++) ctr[a] += pts[3 * (size_t)tv[v] + a] / 4;
                if (persp) { double e[3]; tc_sub(ctr, view, e); d = tc_norm(e); }
                else d = tc_dot(ctr, view);
                dk[2 * (q - lo)] = d;
                dk[2 * (q - lo) + 1] = (double)by[q];
            }
            qsort(dk, (size_t)(hi - lo), 2 * sizeof(double), tc_cmp_depth_desc);
            for (int32_t q = lo; q < hi; q++) by[q] = (int32_t)dk[2 * (q - lo) + 1];
            for (int32_t q = lo; q < hi; q++) cyc[cyc_ptr[n_cyc] + q - lo] = T[by[q]];
            cyc_ptr[n_cyc + 1] = cyc_ptr[n_cyc] + hi - lo;
            n_cyc++;
        }
        lo = hi;
    }
    /* each group's tet positions (ascending in pos, group after group) in the new order */
write_back:
    free(roots);
    int32_t *gstart = roots = (int32_t *)calloc((size_t)ng + 1, sizeof(int32_t)); /* per group: its next position */
    if (!gstart) { result = TC_ENOMEM; goto done; }
    for (int64_t a = 0; a < nt; a++) gstart[gid[a] + 1]++;
    for (int32_t j = 0; j < ng; j++) gstart[j + 1] += gstart[j];
    for (int64_t q = 0; q < nt; q++) {
        int32_t a = by[q];
        seq[pos[gstart[gid[a]]++]] = T[a];
    }
    result = n_cyc;
done:
    free(loc); free(T); free(gid); free(pos); free(bl); free(blab); free(bm); free(X);
    free(eb); free(ef); free(cptr); free(adj); free(buf); free(roots); free(by); free(dk);
    tc_rows_free(&rows);
    return result;
}

/* ---------------------------------------------------------------- connected components
 * graph.connected_components: labels (n) the smallest member index of each node's
 * component, for edges a[i] - b[i]. Union-find whose root is always the smaller index. */
static inline int64_t tc_find(int64_t *p, int64_t x) {
    while (p[x] != x) { p[x] = p[p[x]]; x = p[x]; } /* path halving */
    return x;
}

TC_API int32_t tc_components(int64_t n, int64_t m, const int64_t *a, const int64_t *b, int64_t *labels) {
    if (n < 0 || m < 0) return TC_EINPUT;
    for (int64_t e = 0; e < m; e++)
        if (a[e] < 0 || a[e] >= n || b[e] < 0 || b[e] >= n) return TC_EINPUT;
    for (int64_t u = 0; u < n; u++) labels[u] = u;
    for (int64_t e = 0; e < m; e++) {
        int64_t x = tc_find(labels, a[e]), y = tc_find(labels, b[e]);
        if (x < y) labels[y] = x;
        else if (y < x) labels[x] = y;
    }
    for (int64_t u = 0; u < n; u++) labels[u] = labels[labels[u]]; /* parents are smaller: one pass */
    return 0;
}
