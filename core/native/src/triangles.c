#include "common.h"

/* ---------------------------------------------------------------- triangle primitives
 * The same arithmetic as the numpy references (core/geometry): products and sums in the
 * same order, no fused multiply-add (-ffp-contract=off), numpy's pairwise summation and
 * the order in which numpy 1.26's einsum adds a 3-term dot product (two SIMD lanes:
 * (x0 + x2) + x1), so results agree to the bit on this numpy and the convexification
 * takes the same decisions; elsewhere they differ by an ulp at most per term. */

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

/* surfaces.far_vertex_distances after its edge pairs: for half-edge pairs (h1, h2) of
 * triangles t1 = h1 / 3 and t2 = h2 / 3, s1 = the far vertex of t2 against t1's plane
 * (n, d) and s2 the other way round; the dot products in einsum's order. */
TC_API int32_t tc_far_vertex_distances(int64_t nv, const double *verts, int64_t nt, const int64_t *tris,
                                       const double *n, const double *d, int64_t k, const int64_t *h1,
                                       const int64_t *h2, int64_t *t1, int64_t *t2, double *s1, double *s2) {
    if (!tc_check_tris(nv, nt, tris)) return TC_EINPUT;
    for (int64_t q = 0; q < k; q++)
        if (h1[q] < 0 || h1[q] >= 3 * nt || h2[q] < 0 || h2[q] >= 3 * nt) return TC_EINPUT;
    for (int64_t q = 0; q < k; q++) {
        int64_t a = h1[q] / 3, b = h2[q] / 3;
        const double *f1 = verts + 3 * tris[3 * a + (h1[q] % 3 + 2) % 3];
        const double *f2 = verts + 3 * tris[3 * b + (h2[q] % 3 + 2) % 3];
        const double *na = n + 3 * a, *nb = n + 3 * b;
        t1[q] = a; t2[q] = b;
        s1[q] = tc_dot_einsum(na, f2) + d[a];
        s2[q] = tc_dot_einsum(nb, f1) + d[b];
    }
    return 0;
}
