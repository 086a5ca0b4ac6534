/* The convexity test of merging (convexify/merging.py's _union_convex is the numpy
 * reference): two convex cells a, b on either side of one cut plane have a convex union
 * exactly when every vertex of b lies within tol behind every usable plane of a's
 * triangles that are not in the cut plane, and the other way round. The loops stop at the
 * first vertex in front (numpy tests every pair); dot products add up in einsum's order. */
#include "common.h"

/* rows (r, 3): (a, b, cut id); cells are vertex ranges vo and triangle ranges to; n (t, 3),
 * d (t,) the triangle planes, usable (t,), cut_planes (c, 4). ok (r) receives 1 / 0. */
TC_API int32_t tc_union_convex(int64_t r, const int64_t *rows, int64_t nv, const double *verts, int64_t nt,
                               const int64_t *tris, int64_t nc, const int64_t *vo, const int64_t *to,
                               const double *n, const double *d, const uint8_t *usable, int64_t ncut,
                               const double *cut_planes, double tol, double coplanar_cos, uint8_t *ok) {
    for (int64_t q = 0; q < r; q++) {
        const int64_t *row = rows + 3 * q;
        if (row[0] < 0 || row[0] >= nc || row[1] < 0 || row[1] >= nc || row[2] < 0 || row[2] >= ncut) return TC_EINPUT;
    }
    if (!tc_check_cells(nv, nt, tris, nc, vo, to)) return TC_EINPUT;
    for (int64_t q = 0; q < r; q++) {
        const int64_t *row = rows + 3 * q;
        const double *p = cut_planes + 4 * row[2];
        int good = 1;
        for (int side = 0; side < 2 && good; side++) {
            int64_t a = row[side], b = row[1 - side];
            for (int64_t t = to[a]; t < to[a + 1] && good; t++) {
                if (!usable[t]) continue;
                const double *nn = n + 3 * t;
                if (fabs(tc_dot_einsum(nn, p)) > coplanar_cos) { /* a triangle in the cut plane? */
                    double far = 0;
                    for (int k = 0; k < 3; k++) {
                        double e = fabs(tc_dot_einsum(verts + 3 * tris[3 * t + k], p) + p[3]);
                        if (e > far) far = e;
                    }
                    if (far <= tol) continue;
                }
                for (int64_t v = vo[b]; v < vo[b + 1]; v++)
                    if (tc_dot_einsum(nn, verts + 3 * v) + d[t] > tol) { good = 0; break; }
            }
        }
        ok[q] = (uint8_t)good;
    }
    return 0;
}
