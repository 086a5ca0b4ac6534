/* Shared by the kernel parts: libc headers, the export macro, error codes, the ABI
 * version, and small 3-vector helpers with the tets' edge and face tables. */
#ifndef TC_COMMON_H
#define TC_COMMON_H
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#define TC_API __declspec(dllexport)
#else
#define TC_API __attribute__((visibility("default")))
#endif

#define TC_ABI 11
#define TC_ENOMEM (-1)
#define TC_EINPUT (-2)

static const int tc_edge[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
static const int tc_face[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

static inline void tc_sub(const double *a, const double *b, double *o) {
    o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2];
}
static inline void tc_cross(const double *a, const double *b, double *o) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static inline double tc_dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline double tc_norm(const double *a) { return sqrt(tc_dot(a, a)); }
static inline double tc_absmax(const double *a) {
    double m = fabs(a[0]);
    if (fabs(a[1]) > m) m = fabs(a[1]);
    if (fabs(a[2]) > m) m = fabs(a[2]);
    return m;
}

/* min and max of n . P[q] (+ off) over the 4 points of a tet */
static inline void tc_range(const double *n, const double *P, double off, double *lo, double *hi) {
    double a = tc_dot(n, P) + off;
    *lo = *hi = a;
    for (int q = 1; q < 4; q++) {
        a = tc_dot(n, P + 3 * q) + off;
        if (a < *lo) *lo = a;
        if (a > *hi) *hi = a;
    }
}

/* a . b in the order numpy 1.26's einsum adds a 3-term dot product (two SIMD lanes), so
 * kernels that decide like a numpy reference get the same bits */
static inline double tc_dot_einsum(const double *a, const double *b) {
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1];
}

/* 1 when every vertex index of the triangles is in 0..nv-1 */
static inline int tc_check_tris(int64_t nv, int64_t nt, const int64_t *tris) {
    for (int64_t i = 0; i < 3 * nt; i++)
        if (tris[i] < 0 || tris[i] >= nv) return 0;
    return 1;
}

/* 1 when the cells' vertex and triangle ranges (vo, to: nc + 1 offsets) and the triangles'
 * vertices are in range */
static inline int tc_check_cells(int64_t nv, int64_t nt, const int64_t *tris, int64_t nc, const int64_t *vo,
                                 const int64_t *to) {
    for (int64_t c = 0; c < nc; c++)
        if (vo[c] < 0 || vo[c + 1] > nv || vo[c] > vo[c + 1] || to[c] < 0 || to[c + 1] > nt || to[c] > to[c + 1])
            return 0;
    return tc_check_tris(nv, nt, tris);
}

#endif
