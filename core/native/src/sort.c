/* The per-view visibility sort (needs scc.c: included after it by kernels.c). */
#include "common.h"

/* the wavefront jumps across memory: fetch the rows of the nodes a few pops ahead in
 * queue Q (head, tail, ptr, he, out in scope) */
#if defined(__GNUC__) || defined(__clang__)
#define TC_PREFETCH_ROWS(Q) do { \
        if (head + 16 < tail) __builtin_prefetch(&ptr[(Q)[head + 16]]); \
        if (head + 8 < tail) { \
            int32_t w_ = ptr[(Q)[head + 8]]; \
            __builtin_prefetch(&he[2 * w_]); \
            __builtin_prefetch(&out[w_]); \
        } \
    } while (0)
#else
#define TC_PREFETCH_ROWS(Q) do { } while (0)
#endif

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
    uint8_t *out = (uint8_t *)malloc((size_t)ptr[n] + 1); /* per half-edge: 1 successor, 2 predecessor */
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
            int32_t f = -(code & 1); /* 0, or -1 to negate the sign: u is the interface's dst */
            int32_t s = ((int32_t)sgn[code >> 1] ^ f) - f;
            c += s < 0; /* the neighbour is behind u */
            out[k] = (uint8_t)((s > 0) | ((s < 0) << 1)); /* 1: successor, 2: predecessor */
        }
        indeg[u] = c;
        seq[tail] = u; /* branch-free: tail <= u here, so the slot exists */
        tail += c == 0;
    }
    /* Kahn with a FIFO queue: the queue is the order, and it is a concatenation of the
     * levels (a node enters when its last predecessor, of the current level, leaves).
     * Two loops giving the same queue: with branches, and branch-free (whether a half-edge
     * is out and whether its node becomes free are data). Measured (bench/sort_kahn.py),
     * branches win by 1.05 to 1.22 times on the tets' graphs of comb and fire_room and on
     * the voxel tunnels, whose imaginary rows hold at most 3% of the half-edges, and lose
     * by 1.04 to 1.36 times on the convexified samples and fea_bracket (7% to 33%): a
     * twentieth of the half-edges in imaginary rows picks the loop. */
    int32_t head = 0, levels = 0;
    const int64_t he_total = ptr[n], he_imag = (int64_t)ptr[n] - ptr[n_tets];
    if (20 * he_imag < he_total) {
        while (head < tail) {
            int32_t level_end = tail;
            levels++;
            for (; head < level_end; head++) {
                int32_t u = seq[head];
                TC_PREFETCH_ROWS(seq);
                for (int32_t k = ptr[u], e = ptr[u + 1]; k < e; k++)
                    if ((out[k] & 1) && --indeg[he[2 * k]] == 0) seq[tail++] = he[2 * k];
            }
        }
    } else {
        /* kq: the queue with a spare slot for the unconditional store */
        int32_t *kq = (int32_t *)malloc(sizeof(int32_t) * ((size_t)n + 1));
        if (!kq) { free(indeg); free(out); return TC_ENOMEM; }
        memcpy(kq, seq, sizeof(int32_t) * (size_t)tail);
        while (head < tail) {
            int32_t level_end = tail;
            levels++;
            for (; head < level_end; head++) {
                int32_t u = kq[head];
                TC_PREFETCH_ROWS(kq);
                for (int32_t k = ptr[u], e = ptr[u + 1]; k < e; k++) {
                    int32_t v = he[2 * k], o = out[k] & 1, d = indeg[v] - o;
                    indeg[v] = d;
                    kq[tail] = v;
                    tail += o & (d == 0);
                }
            }
        }
        memcpy(seq, kq, sizeof(int32_t) * (size_t)tail);
        free(kq);
    }
    int32_t left = n - tail;
    if (left == 0) {
        *n_levels = levels;
        free(indeg); free(out);
        tc_tets_of(seq, n, n_tets, order);
        return 0;
    }
    /* Stalled: the nodes left (in-degree > 0) are on or behind cycles, and most of them
     * only wait behind a few small ones. Rather than walk all of them with Tarjan, peel:
     * walk back from the first node not emitted to a node c on a cycle, then run Tarjan
     * on the reverse graph from c. It completes the components of c's ancestors sources
     * first, a topological order, so each is emitted as it completes and its successors'
     * in-degrees drop; the queue, cheaper per node, goes on from the nodes that became
     * free, and the next stall starts the next search. (Tarjan on all the nodes left,
     * the previous method, took about 1.2 to 1.4 times as long on the demo gears and an
     * unstructured channel cylinder: bench/sort.py.) The queue before the stall is the
     * plain one: its branches cost less than the extra loads of a branch-free loop on
     * large meshes. */
    int32_t *buf = (int32_t *)malloc(sizeof(int32_t) * ((size_t)n * 9 + 1));
    if (!buf) { free(indeg); free(out); return TC_ENOMEM; }
    int32_t *index = buf, *low = buf + n, *stack = buf + 2 * n, *cn = buf + 3 * n, *ce = buf + 4 * n;
    /* st[2v]: v's in-degree, EMITTED once a search emitted v; st[2v+1]: the longest path
     * (in components) to v from the first stall's nodes (the prefix counts -1). Side by
     * side, the queue's update of both is one memory access. A node is emitted (in q)
     * when its in-degree is EMITTED, or 0 and no search holds it (index -1). */
    int32_t *st = buf + 5 * n, *mark = buf + 7 * n, *q = buf + 8 * n;
    /* q (n + 1): the order from here on, with a spare slot for the branch-free queue's
     * unconditional store */
    memcpy(q, seq, sizeof(int32_t) * (size_t)tail);
    const int32_t EMITTED = INT32_MAX / 2, IS_EMITTED = INT32_MAX / 4; /* the queue still decrements it */
    for (int32_t u = 0; u < n; u++) { index[u] = -1; mark[u] = 0; st[2 * u] = indeg[u]; st[2 * u + 1] = indeg[u] ? 0 : -1; }
    int32_t ng = 0, maxlev = 0, next_index = 0, cursor = 0, n_walks = 0;
#define TC_EMITTED(v) (st[2 * (v)] >= IS_EMITTED || (st[2 * (v)] == 0 && index[v] < 0))
    while (tail < n) {
        int32_t root = -1;
        while (root < 0) { if (!TC_EMITTED(cursor) && index[cursor] < 0) root = cursor; cursor++; }
        /* walk back along predecessors not emitted (every such node has one: the queue is
         * empty) until a node repeats: it is on a cycle, with fewer ancestors than root */
        {
            int32_t stamp = ++n_walks, v = root;
            while (mark[v] != stamp) {
                mark[v] = stamp;
                int32_t w = -1;
                for (int32_t k = ptr[v], e = ptr[v + 1]; k < e && w < 0; k++)
                    if ((out[k] & 2) && !TC_EMITTED(he[2 * k])) w = he[2 * k];
                if (w < 0) break; /* cannot happen; stop at v */
                v = w;
            }
            root = v;
        }
        /* Tarjan on the reverse graph (edges to predecessors not emitted) from root */
        int32_t depth = 0, sp = 0;
        cn[0] = root; ce[0] = ptr[root];
        index[root] = low[root] = next_index++;
        stack[sp++] = root;
        while (depth >= 0) {
            int32_t u = cn[depth], kk = ce[depth], end = ptr[u + 1], descended = 0;
            for (; kk < end; kk++) {
                if (!(out[kk] & 2)) continue; /* not a predecessor */
                int32_t v = he[2 * kk];
                if (TC_EMITTED(v)) { if (st[2 * v + 1] + 1 > st[2 * u + 1]) st[2 * u + 1] = st[2 * v + 1] + 1; continue; }
                if (index[v] < 0) {
                    ce[depth] = kk + 1;
                    depth++;
                    cn[depth] = v; ce[depth] = ptr[v];
                    index[v] = low[v] = next_index++;
                    stack[sp++] = v;
                    descended = 1;
                    break;
                }
                if (index[v] < low[u]) low[u] = index[v]; /* on the stack: the same component */
            }
            if (descended) continue;
            if (low[u] == index[u]) { /* u roots a component: emit it, tell its successors */
                int32_t lo = sp, L = 0;
                do { lo--; if (st[2 * stack[lo] + 1] > L) L = st[2 * stack[lo] + 1]; } while (stack[lo] != u);
                if (sp - lo > 1) { group_ptr[2 * ng] = tail; group_ptr[2 * ng + 1] = tail + (sp - lo); ng++; }
                for (int32_t i = lo; i < sp; i++) {
                    int32_t w = stack[i];
                    st[2 * w] = EMITTED; st[2 * w + 1] = L; q[tail++] = w;
                }
                if (L > maxlev) maxlev = L;
                for (int32_t i = lo; i < sp; i++) {
                    int32_t w = stack[i];
                    for (int32_t k = ptr[w], e = ptr[w + 1]; k < e; k++) {
                        if (!(out[k] & 1)) continue;
                        int32_t v = he[2 * k];
                        if (st[2 * v] >= IS_EMITTED) continue;
                        if (st[2 * v + 1] < L + 1) st[2 * v + 1] = L + 1;
                        if (--st[2 * v] == 0 && index[v] < 0) q[tail++] = v;
                    }
                }
                sp = lo;
            }
            depth--;
            if (depth >= 0) {
                int32_t p = cn[depth];
                if (st[2 * u] >= IS_EMITTED) { if (st[2 * u + 1] + 1 > st[2 * p + 1]) st[2 * p + 1] = st[2 * u + 1] + 1; }
                else if (low[u] < low[p]) low[p] = low[u];
            }
        }
        /* the queue again, from the nodes the search freed. Branch-free: whether a
         * half-edge is out and whether its node becomes free are data here (about half
         * of each), and the rows are small and in cache. The nodes the search emitted sit
         * in q too, already told: skipped, and their in-degree, EMITTED, never reaches 0
         * again. */
        for (; head < tail; head++) {
            int32_t u = q[head];
            if (st[2 * u]) continue;
            int32_t lu = st[2 * u + 1] + 1;
            if (lu > maxlev + 1) maxlev = lu - 1;
            for (int32_t k = ptr[u], e = ptr[u + 1]; k < e; k++) {
                int32_t v = he[2 * k], o = out[k] & 1;
                int32_t *sv = st + 2 * (size_t)v;
                int32_t d = sv[0] - o, lv = sv[1];
                sv[0] = d;
                sv[1] = (o & (lv < lu)) ? lu : lv;
                q[tail] = v;
                tail += o & (d == 0);
            }
        }
    }
#undef TC_EMITTED
    *n_groups = ng;
    *n_levels = levels + maxlev + 1;
    memcpy(seq, q, sizeof(int32_t) * (size_t)n);
    free(buf);
    free(indeg);
    free(out);
    tc_tets_of(seq, n, n_tets, order);
    return left;
}
