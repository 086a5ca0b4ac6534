/* (needs tet_pairs.c) */
#include "common.h"

/* ---------------------------------------------------------------- group pairs
 * The relation among the boundary tets of the cyclic groups of one view in one pass
 * (tet_pairs.pair_relation is the numpy reference). Only pairs that can follow each other
 * along a ray with imaginary cells between them count: the ray leaves the front tet
 * through one of its boundary faces that faces away from the viewer and enters the back
 * tet through one that faces the viewer, so the projected box of the front tet's away
 * faces meets the box of the back tet's toward faces; a pair's order is kept only in a
 * direction where that holds. A uniform grid over those boxes (screen space) gives each
 * such (away, toward) pair once, and a depth bound drops the pairs whose away tet lies
 * wholly behind the toward one (it cannot be the front one). Tets that do not project
 * (a vertex at or behind the plane through the eye) or whose box covers much of the grid
 * are "wide": paired with every tet whose boxes, or cone from the eye, meet theirs. */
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

/* the k-th smallest of x (n), reordering it (Hoare's selection: linear time on average) */
static double tc_select(double *x, int64_t n, int64_t k) {
    int64_t lo = 0, hi = n - 1;
    while (lo < hi) {
        double piv = x[lo + (hi - lo) / 2];
        int64_t i = lo, j = hi;
        while (i <= j) {
            while (x[i] < piv) i++;
            while (x[j] > piv) j--;
            if (i <= j) { double t = x[i]; x[i] = x[j]; x[j] = t; i++; j--; }
        }
        if (k <= j) hi = j;
        else if (k >= i) lo = i;
        else break;
    }
    return x[k];
}

static inline int32_t tc_cell(double x, double x0, double inv, int32_t G) {
    double c = floor((x - x0) * inv);
    if (!(c >= 0)) return 0;
    if (c >= G) return G - 1;
    return (int32_t)c;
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

/* pair (i < j): append (i, j, code) when it counts; ok_i (ok_j): i (j) in front is an
 * order across imaginary cells (its away faces' box meets the other's toward faces') */
static inline void tc_pair_edge(const double *X, const tc_sat *sat, const uint8_t *bmask, int64_t i, int64_t j,
                                int ok_i, int ok_j, int persp, const double *v, double tol, tc_rows *o) {
    if (!tc_share_rays_sat(sat + i, sat + j, persp, tol)) return;
    int f = tc_front_of(X + 12 * i, X + 12 * j, persp, v, tol, bmask[i] | bmask[j] << 4, sat + i, sat + j), code;
    if (f == 0) code = 2;
    else if (f > 0) { if (!ok_j) return; code = 1; } /* j in front */
    else { if (!ok_i) return; code = -1; }
    tc_rows_push(o, i, j, (int8_t)code);
}

/* a in front of b can be an order across imaginary cells: a has away faces, b toward
 * ones, and their boxes meet (or one does not project: unknown) */
static inline int tc_may_lead(const uint8_t *fl, const double *box, int64_t a, int64_t b) {
    if (!((fl[a] & 1) && (fl[b] & 2))) return 0;
    if (!((fl[a] & 8) && (fl[b] & 8))) return 1;
    const double *x = box + 12 * a + 4, *y = box + 12 * b + 8;
    return fmax(x[0], y[0]) <= fmin(x[1], y[1]) && fmax(x[2], y[2]) <= fmin(x[3], y[3]);
}

/* a grid entry: a tet's away (or toward) box, its nearest (or farthest) depth, its lowest
 * grid cell, inline so that a cell's pairs read its two lists in order */
typedef struct { double x0, x1, y0, y1, d; int32_t id, lab, cx, cy; } tc_ent;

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

/* The rows of tc_group_pairs, appended to o; returns their number or TC_ENOMEM. A pair
 * is a candidate when the box of one tet's away faces meets the box of the other's toward
 * faces (projected; a ray through both faces is in both boxes) and the away tet's nearest
 * depth is not beyond the toward tet's farthest (depth: along the view, or the forward
 * axis in perspective, which orders the points of any one ray as their distance does). */
static int64_t tc_group_rows(int64_t g, const double *X, const int32_t *label, const uint8_t *bmask,
                             int32_t persp, const double *view, double tol, tc_rows *o) {
    if (g < 2) return 0;
    uint8_t *fl = (uint8_t *)calloc((size_t)g, 1);
    double *box = (double *)malloc(sizeof(double) * 12 * (size_t)g); /* tet, away, toward boxes */
    double *dep = (double *)malloc(sizeof(double) * 2 * (size_t)g);  /* depth range */
    double *ext = (double *)malloc(sizeof(double) * (size_t)g);
    int64_t *wide = (int64_t *)malloc(sizeof(int64_t) * (size_t)g);
    tc_sat *sat = (tc_sat *)malloc(sizeof(tc_sat) * (size_t)g);
    int32_t *cnt = NULL, *cov = NULL;
    tc_ent *ent = NULL;
    double *cone = NULL;
    if (!fl || !box || !dep || !ext || !wide || !sat) goto oom;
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
    double dspan = 0;
    for (int64_t i = 0; i < g; i++) {
        int away, toward;
        tc_facing(X + 12 * i, bmask[i], persp, view, &away, &toward);
        fl[i] = (uint8_t)((away != 0) | (toward != 0) << 1);
        if (!fl[i]) continue; /* no boundary face a ray crosses: never a neighbour across imaginary cells */
        tc_sat_init(sat + i, X + 12 * i, persp, view);
        double P[8], dlo = INFINITY, dhi = -INFINITY;
        int proj = 1;
        for (int q = 0; q < 4; q++) {
            const double *p = X + 12 * i + 3 * q;
            double r[3] = {p[0], p[1], p[2]}, d;
            if (persp) {
                tc_sub(p, view, r);
                d = tc_dot(r, f);
                if (!(d > 1e-9 * tc_norm(r))) { proj = 0; break; }
                P[2 * q] = tc_dot(r, u) / d; P[2 * q + 1] = tc_dot(r, w) / d;
            } else {
                d = tc_dot(r, f);
                P[2 * q] = tc_dot(r, u); P[2 * q + 1] = tc_dot(r, w);
            }
            if (d < dlo) dlo = d;
            if (d > dhi) dhi = d;
        }
        double *b = box + 12 * i;
        if (proj) {
            tc_face_box(P, 15, b);
            tc_face_box(P, away, b + 4);
            tc_face_box(P, toward, b + 8);
        }
        if (!proj || !isfinite(b[0] + b[1] + b[2] + b[3] + dlo + dhi)) { fl[i] |= 4; wide[n_wide++] = i; continue; }
        fl[i] |= 8; /* its boxes are the projection's */
        dep[2 * i] = dlo; dep[2 * i + 1] = dhi;
        if (fabs(dlo) > dspan) dspan = fabs(dlo);
        if (fabs(dhi) > dspan) dspan = fabs(dhi);
        ext[n_box++] = fmax(b[1] - b[0], b[3] - b[2]);
    }
    double dtol = 2 * tol + 1e-9 * dspan; /* depth bounds: rounding and the pair tests' tolerance */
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
        double span = fmax(hi[0] - lo[0], hi[1] - lo[1]);
        double eps = 1e-9 * (span > 0 ? span : 1.0) + 1e-300;
        double cs = fmax(tc_select(ext, n_box, n_box / 2), span / 4096);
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
        ent = (tc_ent *)malloc(sizeof(tc_ent) * (size_t)(total > 0 ? total : 1));
        if (!ent) goto oom;
        for (int64_t i = 0; i < g; i++) {
            if (!fl[i] || (fl[i] & 4)) continue;
            for (int side = 0; side < 2; side++) {
                const int32_t *c = cov + 8 * i + 4 * side;
                if (c[0] > c[1]) continue;
                const double *bb = box + 12 * i + 4 + 4 * side;
                tc_ent e = {bb[0], bb[1], bb[2], bb[3], dep[2 * i + side], (int32_t)i, label[i], c[0], c[2]};
                for (int32_t cy = c[2]; cy <= c[3]; cy++)
                    for (int32_t cx = c[0]; cx <= c[1]; cx++) ent[cnt[side * G + (int64_t)cy * Gx + cx]++] = e;
            }
        }
        for (int64_t c = 2 * G; c > 0; c--) cnt[c] = cnt[c - 1]; /* back to starts */
        cnt[0] = 0;
        for (int64_t c = 0; c < G; c++) {
            int32_t cx = (int32_t)(c % Gx), cy = (int32_t)(c / Gx);
            const tc_ent *b0 = ent + cnt[G + c], *b1 = ent + cnt[G + c + 1];
            for (const tc_ent *a = ent + cnt[c]; a < ent + cnt[c + 1]; a++) {
                for (const tc_ent *b = b0; b < b1; b++) {
                    if (b->lab != a->lab || b->id == a->id || a->d > b->d + dtol) continue;
                    double mx = fmax(a->x0, b->x0), my = fmax(a->y0, b->y0);
                    if (mx > fmin(a->x1, b->x1) || my > fmin(a->y1, b->y1)) continue;
                    /* each (away, toward) pair once: in the cell of the overlap's low corner */
                    if ((a->cx > b->cx ? a->cx : b->cx) != cx || (a->cy > b->cy ? a->cy : b->cy) != cy) continue;
                    int64_t p = a->id, q = b->id;
                    /* a pair that is a candidate both ways is tested once, from its smaller away tet */
                    int back = tc_may_lead(fl, box, q, p);
                    if (back && q < p && dep[2 * q] <= dep[2 * p + 1] + dtol) continue;
                    if (p < q) tc_pair_edge(X, sat, bmask, p, q, 1, back, persp, view, tol, o);
                    else tc_pair_edge(X, sat, bmask, q, p, back, 1, persp, view, tol, o);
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
            int lead_w = tc_may_lead(fl, box, wd, t), lead_t = tc_may_lead(fl, box, t, wd);
            if (!lead_w && !lead_t) continue;
            if (cone && !((fl[t] & 8) && (fl[wd] & 8))) {
                const double *qi = cone + 4 * wd, *qj = cone + 4 * t;
                double d = tc_dot(qi, qj);
                d = d < -1 ? -1 : (d > 1 ? 1 : d);
                if (acos(d) > qi[3] + qj[3] + 1e-12) continue;
            }
            if (wd < t) tc_pair_edge(X, sat, bmask, wd, t, lead_w, lead_t, persp, view, tol, o);
            else tc_pair_edge(X, sat, bmask, t, wd, lead_t, lead_w, persp, view, tol, o);
        }
    }
    free(fl); free(box); free(dep); free(ext); free(wide); free(cnt); free(ent); free(cov); free(cone); free(sat);
    return o->fail ? TC_ENOMEM : o->n;
oom:
    free(fl); free(box); free(dep); free(ext); free(wide); free(cnt); free(ent); free(cov); free(cone); free(sat);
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
