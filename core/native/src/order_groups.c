/* (needs scc.c and group_pairs.c) */
#include "common.h"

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
 * cyc_ptr (<= m + 1) their starts, cyc_ptr[0] = 0; returns their number. n_multi (may be
 * NULL): the groups of two or more tets (those reordered); order (m, may be NULL): the
 * tets of the new seq in its order (what a caller draws). */
static int tc_cmp_depth_desc(const void *a, const void *b) {
    double x = ((const double *)a)[0], y = ((const double *)b)[0];
    return (x < y) - (x > y);
}

TC_API int32_t tc_order_groups(int32_t n, int32_t m, const int32_t *ptr, const int32_t *he, const int8_t *sgn,
                               int32_t *seq, int32_t ng, const int64_t *spans, const int32_t *tets,
                               const double *pts, const uint8_t *bmask, int32_t persp, const double *view,
                               double tol, int32_t *cyc, int32_t *cyc_ptr, int32_t *n_multi, int64_t *order) {
    if (n < 0 || m < 0 || m > n || ng < 0) return TC_EINPUT;
    cyc_ptr[0] = 0;
    if (n_multi) *n_multi = 0;
    int64_t nt = 0;
    for (int32_t j = 0; j < ng; j++) {
        if (spans[2 * j] < 0 || spans[2 * j + 1] > n || spans[2 * j] > spans[2 * j + 1]) return TC_EINPUT;
        int64_t in = 0;
        for (int64_t p = spans[2 * j]; p < spans[2 * j + 1]; p++) in += seq[p] < m;
        nt += in;
        if (n_multi && in >= 2) ++*n_multi;
    }
    if (nt < 2) { if (order) tc_tets_of(seq, n, m, order); return 0; }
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
    for (int64_t a = 0; a < nt; a++) cap_e += ptr[T[a] + 1] - ptr[T[a]]; /* a bound: their half-edges */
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
    if (order && result >= 0) tc_tets_of(seq, n, m, order); /* seq as it is now, reordered or not */
    free(loc); free(T); free(gid); free(pos); free(bl); free(blab); free(bm); free(X);
    free(eb); free(ef); free(cptr); free(adj); free(buf); free(roots); free(by); free(dk);
    tc_rows_free(&rows);
    return result;
}
