/* Kinematics of the tree: joint rotations, link poses, velocities, the apparent gravity, the body
 * Jacobians and their rates, the centre of gravity. */
#include <math.h>

#include "plant.h"
#include "spatial.h"

UVMS_HOT void uvms_joint_rotations(const uvms_plant_model *m, uvms_plant_data *d, const double *theta) {
    /* cos, sin theta_i, then the rotations */
    for (int i = 1; i < m->nb; i++) d->cs[2 * i] = cos(theta[i - 1]), d->cs[2 * i + 1] = sin(theta[i - 1]);
    uvms_joint_rotations_cs(m, d);
}

UVMS_HOT void uvms_joint_rotations_cs(const uvms_plant_model *m, uvms_plant_data *d) {
    /* E_0 = 1 */
    double *E = d->E;
    UVMS_UNROLL
    for (int a = 0; a < 9; a++) E[a] = (a % 4 == 0) ? 1.0 : 0.0;
    /* E_i = Rot(axis_i, theta_i)^T E_tree_i (Rodrigues) */
    for (int i = 1; i < m->nb; i++) {
        const double *ax = m->axis + 3 * i, *Et = m->E_tree + 9 * i;
        const double x = ax[0], y = ax[1], z = ax[2];
        const double c = d->cs[2 * i], s = d->cs[2 * i + 1], t = 1.0 - c;
        const double R[3][3] = {{c + t * x * x, t * x * y - s * z, t * x * z + s * y},
                                {t * x * y + s * z, c + t * y * y, t * y * z - s * x},
                                {t * x * z - s * y, t * y * z + s * x, c + t * z * z}};
        double *Ei = E + 9 * i;
        if (d->flags[m->nb + i] != 0.0) { /* E_tree = 1 */
            UVMS_UNROLL
            for (int a = 0; a < 3; a++)
                UVMS_UNROLL
                for (int b = 0; b < 3; b++) Ei[3 * a + b] = R[b][a];
            continue;
        }
        UVMS_UNROLL
        for (int a = 0; a < 3; a++)
            UVMS_UNROLL
            for (int b = 0; b < 3; b++) Ei[3 * a + b] = R[0][a] * Et[b] + R[1][a] * Et[3 + b] + R[2][a] * Et[6 + b];
    }
}

void uvms_forward_kinematics(const uvms_plant_model *m, const uvms_plant_data *d, const double *p,
                             const double *quat, double *R, double *o) {
    /* the base from its pose */
    quat_to_rot(quat, R);
    o[0] = p[0], o[1] = p[1], o[2] = p[2];
    /* R_i = R_p E_i^T, o_i = o_p + R_p r_i */
    for (int i = 1; i < m->nb; i++) {
        const int j = m->parent[i];
        const double *Rj = R + 9 * j, *Ei = d->E + 9 * i, *r = m->r_tree + 3 * i;
        double *Ri = R + 9 * i;
        UVMS_UNROLL
        for (int a = 0; a < 3; a++) {
            UVMS_UNROLL
            for (int b = 0; b < 3; b++)
                Ri[3 * a + b] = Rj[3 * a] * Ei[3 * b] + Rj[3 * a + 1] * Ei[3 * b + 1] + Rj[3 * a + 2] * Ei[3 * b + 2];
            o[3 * i + a] = o[3 * j + a] + Rj[3 * a] * r[0] + Rj[3 * a + 1] * r[1] + Rj[3 * a + 2] * r[2];
        }
    }
}

UVMS_HOT void uvms_link_velocities(const uvms_plant_model *m, uvms_plant_data *d, const double *zeta) {
    /* v_0 = nu */
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) d->v[k] = zeta[k], d->vJ[k] = 0.0;
    /* v_i = i_X_p v_p + S_i theta_dot_i, vJ_i = [0; axis_i theta_dot_i] */
    for (int i = 1; i < m->nb; i++) {
        double *vJ = d->vJ + 6 * i, *v = d->v + 6 * i;
        UVMS_UNROLL
        for (int k = 0; k < 3; k++) vJ[k] = 0.0, vJ[3 + k] = m->axis[3 * i + k] * zeta[5 + i];
        xmotion(d->E + 9 * i, m->r_tree + 3 * i, d->v + 6 * m->parent[i], v);
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) v[k] += vJ[k];
    }
}

UVMS_HOT void uvms_apparent_gravity(const uvms_plant_model *m, uvms_plant_data *d, const double *quat, const double *a_c) {
    /* g_w = g e_z - a_c; g_0 = R_0^T g_w */
    const double w = quat[0], x = quat[1], y = quat[2], z = quat[3];
    const double gw0 = a_c ? -a_c[0] : -0.0, gw1 = a_c ? -a_c[1] : -0.0, gw2 = m->gravity - (a_c ? a_c[2] : 0.0);
    double *gl = d->gl;
    gl[0] = (1 - 2 * (y * y + z * z)) * gw0 + 2 * (x * y + w * z) * gw1 + 2 * (x * z - w * y) * gw2;
    gl[1] = 2 * (x * y - w * z) * gw0 + (1 - 2 * (x * x + z * z)) * gw1 + 2 * (y * z + w * x) * gw2;
    gl[2] = 2 * (x * z + w * y) * gw0 + 2 * (y * z - w * x) * gw1 + (1 - 2 * (x * x + y * y)) * gw2;
    /* g_i = E_i g_p */
    for (int i = 1; i < m->nb; i++) {
        const double *E = d->E + 9 * i, *gp = gl + 3 * m->parent[i];
        UVMS_UNROLL
        for (int a = 0; a < 3; a++) gl[3 * i + a] = E[3 * a] * gp[0] + E[3 * a + 1] * gp[1] + E[3 * a + 2] * gp[2];
    }
}

void uvms_link_jacobians(const uvms_plant_model *m, const uvms_plant_data *d, const double *theta_dot, double *J,
                         double *Jd) {
    const int nb = m->nb, N = 6 + m->n, S = 6 * N;
    /* J_0 = [1 0], J_i = i_X_p J_p + S_i e_i (columns past 5 + i are zero: tree order) */
    for (int k = 0; k < nb * S; k++) J[k] = 0.0;
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) J[k * N + k] = 1.0;
    for (int i = 1; i < nb; i++) {
        const int p = m->parent[i];
        const double *E = d->E + 9 * i, *r = m->r_tree + 3 * i;
        for (int c = 0; c < 5 + i; c++) {
            double col[6], out[6];
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) col[k] = J[p * S + k * N + c];
            xmotion(E, r, col, out);
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) J[i * S + k * N + c] = out[k];
        }
        UVMS_UNROLL
        for (int k = 0; k < 3; k++) J[i * S + (3 + k) * N + 5 + i] += m->axis[3 * i + k];
    }
    if (!Jd) return;
    /* Jd_i = i_X_p Jd_p - crm(S_i theta_dot_i) i_X_p J_p */
    for (int k = 0; k < nb * S; k++) Jd[k] = 0.0;
    for (int i = 1; i < nb; i++) {
        const int p = m->parent[i];
        const double *E = d->E + 9 * i, *r = m->r_tree + 3 * i;
        const double td = theta_dot[i - 1];
        const double w0 = m->axis[3 * i] * td, w1 = m->axis[3 * i + 1] * td, w2 = m->axis[3 * i + 2] * td;
        for (int c = 0; c < 5 + i; c++) {
            double col[6], out[6];
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) col[k] = Jd[p * S + k * N + c];
            xmotion(E, r, col, out);
            UVMS_UNROLL
            for (int b = 0; b < 6; b += 3) {
                const double x0 = J[i * S + b * N + c], x1 = J[i * S + (b + 1) * N + c],
                             x2 = J[i * S + (b + 2) * N + c];
                Jd[i * S + b * N + c] = out[b] - (w1 * x2 - w2 * x1);
                Jd[i * S + (b + 1) * N + c] = out[b + 1] - (w2 * x0 - w0 * x2);
                Jd[i * S + (b + 2) * N + c] = out[b + 2] - (w0 * x1 - w1 * x0);
            }
        }
    }
}

void uvms_centre_of_gravity(const uvms_plant_model *m, const double *R, const double *o, double *cg) {
    /* sum_i m_i (o_i + R_i c_i) / sum_i m_i (model_init refuses a zero total mass) */
    double total = 0.0, s[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < m->nb; i++) {
        const double mi = m->mass[i], *c = m->cg + 3 * i, *Ri = R + 9 * i;
        UVMS_UNROLL
        for (int r = 0; r < 3; r++)
            s[r] += mi * (o[3 * i + r] + Ri[3 * r] * c[0] + Ri[3 * r + 1] * c[1] + Ri[3 * r + 2] * c[2]);
        total += mi;
    }
    UVMS_UNROLL
    for (int r = 0; r < 3; r++) cg[r] = s[r] / total;
}

void uvms_rot_to_quat(const double *R, double *q) {
    /* Shepperd's method: the largest of w, x, y, z first */
    const double tr = R[0] + R[4] + R[8];
    if (tr > 0) {
        const double s = 2.0 * sqrt(1.0 + tr);
        q[0] = 0.25 * s, q[1] = (R[7] - R[5]) / s, q[2] = (R[2] - R[6]) / s, q[3] = (R[3] - R[1]) / s;
    } else {
        int i = 0;
        if (R[4] > R[0]) i = 1;
        if (R[8] > R[4 * i]) i = 2;
        const int j = (i + 1) % 3, k = (i + 2) % 3;
        const double s = 2.0 * sqrt(1.0 + R[4 * i] - R[4 * j] - R[4 * k]);
        q[0] = (R[3 * k + j] - R[3 * j + k]) / s;
        q[1 + i] = 0.25 * s;
        q[1 + j] = (R[3 * j + i] + R[3 * i + j]) / s;
        q[1 + k] = (R[3 * k + i] + R[3 * i + k]) / s;
    }
    /* unit, w >= 0 */
    const double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double sign = (q[0] / norm >= 0) ? 1.0 : -1.0;
    for (int a = 0; a < 4; a++) q[a] = sign * (q[a] / norm);
}
