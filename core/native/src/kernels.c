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

#define TC_ABI 3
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
} tc_graph;

static inline int tc_is_out(const tc_graph *g, int32_t h) {
    if (!g->sgn) return 1;
    int32_t code = g->he[2 * h + 1];
    int8_t s = g->sgn[code >> 1];
    return (code & 1) ? (s < 0) : (s > 0);
}

/* comp (n) receives component ids (-1 for nodes not visited); returns the count. */
static int32_t tc_tarjan(const tc_graph *g, int32_t n, const int32_t *roots, int32_t n_roots,
                         int32_t *comp, int32_t *index, int32_t *low,
                         int32_t *stack, int32_t *call_node, int32_t *call_edge) {
    int32_t next_index = 0, sp = 0, n_comp = 0;
    for (int32_t u = 0; u < n; u++) { index[u] = -1; comp[u] = -1; }
    for (int32_t r = 0; r < n_roots; r++) {
        int32_t root = roots[r];
        if (index[root] >= 0) continue;
        int32_t depth = 0;
        call_node[0] = root; call_edge[0] = g->ptr[root];
        index[root] = low[root] = next_index++;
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
                    stack[sp++] = v;
                    descended = 1;
                    break;
                }
                if (comp[v] < 0 && index[v] < low[u]) low[u] = index[v]; /* v on the stack */
            }
            if (descended) continue;
            if (low[u] == index[u]) { /* u roots a component: pop it */
                int32_t w;
                do { w = stack[--sp]; comp[w] = n_comp; } while (w != u);
                n_comp++;
            }
            depth--;
            if (depth >= 0) {
                int32_t p = call_node[depth];
                if (low[u] < low[p]) low[p] = low[u];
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
    tc_graph g = {ptr, adj, NULL, 1};
    int32_t k = tc_tarjan(&g, n, roots, n, labels, index, low, stack, cn, ce);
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

/* ---------------------------------------------------------------- per-view sort
 * h (4): (eye, 1) for a perspective view, (-direction, 0) for an orthographic one, so
 * plane . h > 0 means the viewer is on the dst side: src is behind dst.
 * Outputs: seq (n) all nodes back to front; group_ptr (n+1): seq[group_ptr[2j]] ..
 * seq[group_ptr[2j+1]-1] is cyclic group j (a component of more than one node, emitted
 * contiguously); *n_groups; *n_levels (Kahn levels, cycles contracted). sgn (m) int8
 * scratch receives the orientation of each interface. Returns the number of nodes left
 * on cycles when the plain Kahn sort stalled (0: acyclic view). */
TC_API int32_t tc_sort_view(int32_t n, int32_t m, const int32_t *ptr, const int32_t *he,
                            const int32_t *src, const int32_t *dst, const double *plane,
                            const double *h, int8_t *sgn, int32_t *seq, int32_t *group_ptr,
                            int32_t *n_groups, int32_t *n_levels) {
    if (n < 0 || m < 0) return TC_EINPUT;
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
    free(out);
    int32_t left = n - tail;
    if (left == 0) { *n_levels = levels; free(indeg); return 0; }
    /* Stalled: the nodes left (in-degree > 0) are on or behind cycles, and every
     * successor of such a node is left too. Their strongly connected components, in
     * topological order, finish the order; each cyclic one is emitted contiguously. */
    int32_t *buf = (int32_t *)malloc(sizeof(int32_t) * (size_t)n * 6);
    if (!buf) { free(indeg); return TC_ENOMEM; }
    int32_t *comp = buf, *index = buf + n, *low = buf + 2 * n, *stack = buf + 3 * n;
    int32_t *cn = buf + 4 * n, *ce = buf + 5 * n;
    int32_t *roots = indeg; /* reuse: the nodes left, in index order */
    int32_t n_roots = 0;
    for (int32_t u = 0; u < n; u++)
        if (indeg[u] > 0) roots[n_roots++] = u;
    tc_graph g = {ptr, he, sgn, 2};
    int32_t k = tc_tarjan(&g, n, roots, n_roots, comp, index, low, stack, cn, ce);
    /* counting sort of the left nodes by reversed completion order (= topological) */
    int32_t *start = index, *clev = low; /* k <= n_roots entries each */
    memset(start, 0, sizeof(int32_t) * (size_t)(k + 1));
    for (int32_t r = 0; r < n_roots; r++) start[k - comp[roots[r]]]++;
    for (int32_t c = 0, s = 0; c <= k; c++) { int32_t t = start[c]; start[c] = s; s += t; }
    /* start[c+1] is now the offset of topological component c; fill seq after tail */
    int32_t ng = 0;
    for (int32_t r = 0; r < n_roots; r++) {
        int32_t u = roots[r], c = k - 1 - comp[u];
        seq[tail + start[c + 1]++] = u;
    }
    /* start[c+1] is the end of component c; its size is end - previous end */
    int32_t maxlev = 0;
    for (int32_t c = 0; c < k; c++) clev[c] = 0;
    for (int32_t c = 0, lo = 0; c < k; c++) {
        int32_t hi = start[c + 1];
        if (hi - lo > 1) { group_ptr[2 * ng] = tail + lo; group_ptr[2 * ng + 1] = tail + hi; ng++; }
        for (int32_t i = lo; i < hi; i++) { /* longest paths over the condensation */
            int32_t u = seq[tail + i];
            for (int32_t q = ptr[u]; q < ptr[u + 1]; q++) {
                if (!tc_is_out(&g, q)) continue;
                int32_t cv = k - 1 - comp[he[2 * q]];
                if (cv != c && clev[cv] < clev[c] + 1) clev[cv] = clev[c] + 1;
            }
        }
        if (clev[c] + 1 > maxlev) maxlev = clev[c] + 1;
        lo = hi;
    }
    *n_groups = ng;
    *n_levels = levels + maxlev;
    free(buf);
    free(indeg);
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
