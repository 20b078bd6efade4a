/* Unit quaternions (scalar first, body to world) for the orientation tasks, and the retraction of
 * the configuration along the motion (eq. 1a). */
#include <math.h>

#include "kernels.h"

void ctrl_quat_to_rot(const double *q, double *R) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

void ctrl_rot_to_quat(const double *R, double *q) {
    double tr = R[0] + R[4] + R[8];
    if (tr > 0) {
        /* the trace branch */
        double s = 2.0 * sqrt(1.0 + tr);
        q[0] = 0.25 * s, q[1] = (R[7] - R[5]) / s, q[2] = (R[2] - R[6]) / s, q[3] = (R[3] - R[1]) / s;
    } else {
        /* the branch of the largest diagonal entry i (the first of equals) */
        int i = 0;
        if (R[4] > R[0]) i = 1;
        if (R[8] > R[4 * i]) i = 2;
        int j = (i + 1) % 3, k = (i + 2) % 3;
        double s = 2.0 * sqrt(1.0 + R[4 * i] - R[4 * j] - R[4 * k]);
        q[0] = (R[3 * k + j] - R[3 * j + k]) / s;
        q[1 + i] = 0.25 * s;
        q[1 + j] = (R[3 * j + i] + R[3 * i + j]) / s;
        q[1 + k] = (R[3 * k + i] + R[3 * i + k]) / s;
    }
    /* unit, w >= 0 */
    double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    double sign = q[0] / norm >= 0 ? 1.0 : -1.0;
    for (int a = 0; a < 4; a++) q[a] = sign * (q[a] / norm);
}

void ctrl_quat_mul(const double *a, const double *b, double *out) {
    double aw = a[0], ax = a[1], ay = a[2], az = a[3], bw = b[0], bx = b[1], by = b[2], bz = b[3];
    out[0] = aw * bw - ax * bx - ay * by - az * bz;
    out[1] = aw * bx + ax * bw + ay * bz - az * by;
    out[2] = aw * by - ax * bz + ay * bw + az * bx;
    out[3] = aw * bz + ax * by - ay * bx + az * bw;
}

void ctrl_orientation_error(const double *q, const double *q_d, double *out) {
    double conj[4] = {q_d[0], -q_d[1], -q_d[2], -q_d[3]}, e[4];
    ctrl_quat_mul(q, conj, e);
    double k = e[0] >= 0 ? 2.0 : -2.0;
    out[0] = k * e[1], out[1] = k * e[2], out[2] = k * e[3];
}

void uvms_retract(int n, const double *xi, const double *zeta, double s, double *out) {
    const double *q = xi + 3;
    double R[9], qn[4];
    ctrl_quat_to_rot(q, R);
    /* p + s R nu_v */
    for (int a = 0; a < 3; a++) out[a] = xi[a] + s * (R[3 * a] * zeta[0] + R[3 * a + 1] * zeta[1] + R[3 * a + 2] * zeta[2]);
    /* q + s T_q omega, T_q = 1/2 [q (x) [0; omega]] as a matrix, normalised */
    double w = q[0], x = q[1], y = q[2], z = q[3], o0 = zeta[3], o1 = zeta[4], o2 = zeta[5];
    qn[0] = w + s * (0.5 * (-x) * o0 + 0.5 * (-y) * o1 + 0.5 * (-z) * o2);
    qn[1] = x + s * (0.5 * w * o0 + 0.5 * (-z) * o1 + 0.5 * y * o2);
    qn[2] = y + s * (0.5 * z * o0 + 0.5 * w * o1 + 0.5 * (-x) * o2);
    qn[3] = z + s * (0.5 * (-y) * o0 + 0.5 * x * o1 + 0.5 * w * o2);
    double norm = sqrt(qn[0] * qn[0] + qn[1] * qn[1] + qn[2] * qn[2] + qn[3] * qn[3]);
    for (int a = 0; a < 4; a++) out[3 + a] = qn[a] / norm;
    /* theta + s theta_dot */
    for (int j = 0; j < n; j++) out[7 + j] = xi[7 + j] + s * zeta[6 + j];
}
