/* The per-view visibility sort (needs scc.c: included after it by kernels.c). */
#include "common.h"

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
