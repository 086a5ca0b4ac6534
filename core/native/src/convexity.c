/* The exact convexity test of a cell complex (geometry/convexity.py's cells_beyond is the
 * numpy reference): a cell fails when one of its vertices lies in front of one of its
 * triangles' planes by more than the allowance R of vertex moves up to delta. front and R
 * are evaluated with exactly numpy's operations in numpy's order (tc_cross is np.cross,
 * tc_norm adds ((x0 + x1) + x2) as np.linalg.norm does, tc_dot_einsum), so the float
 * decisions are the same bits; the pairs the error bound cannot decide are handed back
 * for the exact rational test. A cell stops at its first pair decided in front. */
#include "common.h"

/* k2 = 2 delta, k4 = 4 delta^2, k8 = 8 delta^3, scale = 1 + 1e-12 (Python's values), use_r:
 * delta > 0. bad (nc) receives 1 for a failing cell; unsure pairs (triangle, vertex) go to
 * ut, uv (up to cap); returns how many there are. */
TC_API int64_t tc_cells_beyond(int64_t nv, const double *verts, int64_t nt, const int64_t *tris, int64_t nc,
                               const int64_t *vo, const int64_t *to, double k2, double k4, double k8, double scale,
                               int32_t use_r, double errbound, uint8_t *bad, int64_t cap, int64_t *ut, int64_t *uv) {
    if (!tc_check_cells(nv, nt, tris, nc, vo, to)) return TC_EINPUT;
    int64_t nu = 0;
    for (int64_t c = 0; c < nc; c++) {
        bad[c] = 0;
        for (int64_t t = to[c]; t < to[c + 1] && !bad[c]; t++) {
            const double *a = verts + 3 * tris[3 * t], *b = verts + 3 * tris[3 * t + 1], *cc = verts + 3 * tris[3 * t + 2];
            for (int64_t q = vo[c]; q < vo[c + 1]; q++) {
                const double *p = verts + 3 * q;
                double u[3], v[3], w[3], vxw[3];
                tc_sub(a, p, u); tc_sub(b, p, v); tc_sub(cc, p, w);
                tc_cross(v, w, vxw);
                double front = -tc_dot_einsum(u, vxw);
                double perm = fabs(u[0]) * (fabs(v[1] * w[2]) + fabs(v[2] * w[1]))
                              + fabs(u[1]) * (fabs(v[2] * w[0]) + fabs(v[0] * w[2]))
                              + fabs(u[2]) * (fabs(v[0] * w[1]) + fabs(v[1] * w[0]));
                double err = errbound * perm, r = 0.0;
                if (use_r) {
                    double wxu[3], uxv[3];
                    tc_cross(w, u, wxu);
                    tc_cross(u, v, uxv);
                    double cr = (tc_norm(vxw) + tc_norm(wxu)) + tc_norm(uxv);
                    double ln = (tc_norm(u) + tc_norm(v)) + tc_norm(w);
                    r = ((k2 * cr + k4 * ln) + k8) * scale;
                }
                if (front - err > r) { bad[c] = 1; break; }
                if (front + err > r) {
                    if (nu < cap) { ut[nu] = t; uv[nu] = q; }
                    nu++;
                }
            }
        }
    }
    return nu;
}
