/* Strongly connected components (iterative Tarjan) and connected components
 * (union-find). */
#include "common.h"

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
