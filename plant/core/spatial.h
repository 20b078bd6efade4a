/* Spatial (6D) algebra of the plant's recursions (private to the core): motion vectors [v; w], forces
 * [f; n]; a transform i_X_p is applied by its blocks (E, r), Featherstone, RBDA, Table 2.5. */
#ifndef UVMS_SPATIAL_H
#define UVMS_SPATIAL_H

#include <math.h>

/* fully unroll the fixed 3- and 6-loops of the recursions (GCC and clang; -O2 alone keeps them rolled) */
#if defined(__GNUC__) || defined(__clang__)
#define UVMS_UNROLL _Pragma("GCC unroll 36")
#else
#define UVMS_UNROLL
#endif

/* The hot recursions built twice, for AVX2 and for the baseline, the one the CPU runs chosen once at load
 * time (GCC's ifunc, Linux x86-64 only; elsewhere the portable build alone). Contraction into FMA stays
 * off (-std=c11) and nothing is reassociated, so both builds give the same bits. */
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__clang__)
#define UVMS_HOT __attribute__((target_clones("avx2", "default")))
#else
#define UVMS_HOT
#endif
#if defined(__GNUC__) || defined(__clang__)
#define UVMS_INLINE static inline __attribute__((always_inline))
#else
#define UVMS_INLINE static inline
#endif

/* out = m x u, the motion cross product [w x u_v + v x u_w; w x u_w]. */
static inline void crm6(const double *m, const double *u, double *out) {
    const double vx = m[0], vy = m[1], vz = m[2], wx = m[3], wy = m[4], wz = m[5];
    const double ax = u[0], ay = u[1], az = u[2], bx = u[3], by = u[4], bz = u[5];
    out[0] = wy * az - wz * ay + vy * bz - vz * by;
    out[1] = wz * ax - wx * az + vz * bx - vx * bz;
    out[2] = wx * ay - wy * ax + vx * by - vy * bx;
    out[3] = wy * bz - wz * by;
    out[4] = wz * bx - wx * bz;
    out[5] = wx * by - wy * bx;
}

/* out = m x vJ for a joint velocity vJ = [0; b] (revolute): [v x b; w x b]. */
static inline void crm6_joint(const double *m, const double *vJ, double *out) {
    const double vx = m[0], vy = m[1], vz = m[2], wx = m[3], wy = m[4], wz = m[5];
    const double bx = vJ[3], by = vJ[4], bz = vJ[5];
    out[0] = vy * bz - vz * by;
    out[1] = vz * bx - vx * bz;
    out[2] = vx * by - vy * bx;
    out[3] = wy * bz - wz * by;
    out[4] = wz * bx - wx * bz;
    out[5] = wx * by - wy * bx;
}

/* out = m x* f, the force cross product [w x f; v x f + w x n]. */
static inline void crf6(const double *m, const double *f, double *out) {
    const double vx = m[0], vy = m[1], vz = m[2], wx = m[3], wy = m[4], wz = m[5];
    const double fx = f[0], fy = f[1], fz = f[2], nx = f[3], ny = f[4], nz = f[5];
    out[0] = wy * fz - wz * fy;
    out[1] = wz * fx - wx * fz;
    out[2] = wx * fy - wy * fx;
    out[3] = vy * fz - vz * fy + wy * nz - wz * ny;
    out[4] = vz * fx - vx * fz + wz * nx - wx * nz;
    out[5] = vx * fy - vy * fx + wx * ny - wy * nx;
}

/* out = A m for a 6x6 row-major A. */
static inline void mat6v(const double *A, const double *m, double *out) {
    UVMS_UNROLL
    for (int r = 0; r < 6; r++) {
        const double *a = A + 6 * r;
        out[r] = a[0] * m[0] + a[1] * m[1] + a[2] * m[2] + a[3] * m[3] + a[4] * m[4] + a[5] * m[5];
    }
}

/* out = X m = [E (v - r x w); E w] for X = [[E, -E r^], [0, E]]. */
static inline void xmotion(const double *E, const double *r, const double *m, double *out) {
    const double w0 = m[3], w1 = m[4], w2 = m[5];
    const double u0 = m[0] - (r[1] * w2 - r[2] * w1);
    const double u1 = m[1] - (r[2] * w0 - r[0] * w2);
    const double u2 = m[2] - (r[0] * w1 - r[1] * w0);
    out[0] = E[0] * u0 + E[1] * u1 + E[2] * u2;
    out[1] = E[3] * u0 + E[4] * u1 + E[5] * u2;
    out[2] = E[6] * u0 + E[7] * u1 + E[8] * u2;
    out[3] = E[0] * w0 + E[1] * w1 + E[2] * w2;
    out[4] = E[3] * w0 + E[4] * w1 + E[5] * w2;
    out[5] = E[6] * w0 + E[7] * w1 + E[8] * w2;
}

/* out = X^T f = [E^T f; r x (E^T f) + E^T n]: a child-coordinates force in parent coordinates. */
static inline void xforce_t(const double *E, const double *r, const double *f, double *out) {
    const double f0 = f[0], f1 = f[1], f2 = f[2], n0 = f[3], n1 = f[4], n2 = f[5];
    const double a0 = E[0] * f0 + E[3] * f1 + E[6] * f2;
    const double a1 = E[1] * f0 + E[4] * f1 + E[7] * f2;
    const double a2 = E[2] * f0 + E[5] * f1 + E[8] * f2;
    out[0] = a0;
    out[1] = a1;
    out[2] = a2;
    out[3] = r[1] * a2 - r[2] * a1 + E[0] * n0 + E[3] * n1 + E[6] * n2;
    out[4] = r[2] * a0 - r[0] * a2 + E[1] * n0 + E[4] * n1 + E[7] * n2;
    out[5] = r[0] * a1 - r[1] * a0 + E[2] * n0 + E[5] * n1 + E[8] * n2;
}

/* out = a x b. */
static inline void cross3(const double *a, const double *b, double *out) {
    const double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* R (3x3) of the unit quaternion q = [w, x, y, z] (body to world). */
static inline void quat_to_rot(const double *q, double *R) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z);
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = 1 - 2 * (x * x + z * z);
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = 1 - 2 * (x * x + y * y);
}

/* The rotation R_0 of the state's quaternion and the current in base coordinates c = R_0^T V_c. */
static inline void current_in_base(const double *R0, const double *V_c, double *c) {
    UVMS_UNROLL
    for (int k = 0; k < 3; k++) c[k] = R0[k] * V_c[0] + R0[3 + k] * V_c[1] + R0[6 + k] * V_c[2];
}

#endif
