#include "common.h"

/* ---------------------------------------------------------------- tet pairs
 * The exact visibility relation of two tets (core/visibility/tet_pairs.py is the numpy
 * reference, same tests, same tolerances): whether a view ray passes through both
 * (separating axes of the projections, or planes through the eye and an edge), and
 * which one is in front (the best of the 44 candidate separating planes: 4 faces of
 * each, and a plane through an edge of one parallel to an edge of the other). */

/* the largest absolute coordinate difference along an edge of tet A (4, 3) */
static inline double tc_edge_ref(const double *A) {
    double ref = 0, e[3];
    for (int k = 0; k < 6; k++) {
        tc_sub(A + 3 * tc_edge[k][1], A + 3 * tc_edge[k][0], e);
        if (tc_absmax(e) > ref) ref = tc_absmax(e);
    }
    return ref;
}

/* face l of tet A (4, 3): unit normal n (not normalised when ln is 0), offset d, |cross| ln */
static inline void tc_face_plane(const double *A, int l, double *n, double *d, double *ln) {
    const int *f = tc_face[l];
    double u[3], w[3];
    tc_sub(A + 3 * f[1], A + 3 * f[0], u);
    tc_sub(A + 3 * f[2], A + 3 * f[0], w);
    tc_cross(u, w, n);
    *ln = tc_norm(n);
    if (*ln > 0) { n[0] /= *ln; n[1] /= *ln; n[2] /= *ln; }
    *d = -tc_dot(n, A + 3 * f[0]);
}

/* Whether a view ray passes through both tets, each tet's half of the test done once (the
 * group pairs test every tet against many): its points (relative to the eye in
 * perspective), the six axes of its edges, their validity and the tet's own range on each.
 * Orthographic: no separating axis among the normals of the projected edges. Perspective:
 * no separating plane through the eye and an edge, once both tets lie beyond a plane
 * through the eye (else 1: a superset). */
typedef struct {
    double P[12], n[6][3], ln[6], lo[6], hi[6], cd[3], ref;
    double fn[4][3], fd[4], fln[4]; /* face planes for tc_front_of: unit normal, offset, |cross| */
    uint8_t ok[6];
} tc_sat;

static void tc_sat_init(tc_sat *S, const double *A, int persp, const double *v) {
    S->ref = tc_edge_ref(A);
    for (int l = 0; l < 4; l++) tc_face_plane(A, l, S->fn[l], S->fd + l, S->fln + l); /* for tc_front_of */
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

static int tc_share_rays(const double *A, const double *B, int persp, const double *v, double tol) {
    tc_sat SA, SB;
    tc_sat_init(&SA, A, persp, v);
    tc_sat_init(&SB, B, persp, v);
    return tc_share_rays_sat(&SA, &SB, persp, tol);
}

/* first: bits 0-3 (A's faces) and 4-7 (B's) of face planes to try before the others (the
 * group pairs' boundary faces, which most often separate two tets across imaginary cells);
 * the answer does not depend on the order: any separating plane gives the same one.
 * SA, SB: the tets' tc_sat (their edge scale and face planes, made once per tet), or NULL
 * to compute them here; the arithmetic is the same either way. */
static int tc_front_of(const double *A, const double *B, int persp, const double *v, double tol, int first,
                       const tc_sat *SA, const tc_sat *SB) {
    double ea[6][3], eb[6][3];
    int edges = 0; /* computed once an edge-edge plane is needed */
    double ref = SA && SB ? fmax(SA->ref, SB->ref) : fmax(tc_edge_ref(A), tc_edge_ref(B));
    double best = -INFINITY, best_s = 0, best_flip = 1;
    for (int k = 0; k < 52; k++) { /* the first faces, the other faces, the 36 edge pairs */
        int c = k < 16 ? k & 7 : k - 8;
        if (k < 16 && (first >> c & 1) != (k < 8)) continue;
        if (c >= 8 && !edges) {
            for (int q = 0; q < 6; q++) {
                tc_sub(A + 3 * tc_edge[q][1], A + 3 * tc_edge[q][0], ea[q]);
                tc_sub(B + 3 * tc_edge[q][1], B + 3 * tc_edge[q][0], eb[q]);
            }
            edges = 1;
        }
        double n[3], d, ln;
        const tc_sat *S = c < 4 ? SA : SB;
        if (c < 8 && S) { /* a face plane made once per tet */
            ln = S->fln[c & 3];
            memcpy(n, S->fn[c & 3], sizeof n);
            d = S->fd[c & 3];
        } else if (c < 8) {
            tc_face_plane(c < 4 ? A : B, c & 3, n, &d, &ln);
        } else {
            int i = (c - 8) / 6, j = (c - 8) % 6;
            tc_cross(ea[i], eb[j], n);
            ln = tc_norm(n);
            if (ln > 0) { n[0] /= ln; n[1] /= ln; n[2] /= ln; }
            d = -tc_dot(n, A + 3 * tc_edge[i][0]);
        }
        if (!(ln > 1e-12 * ref * ref)) continue;
        double alo, ahi, blo, bhi;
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
        int f = tc_front_of(A, B, persp, view, tol, 0, NULL, NULL);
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
