/* Task values x_i = f_i(xi), Jacobians J_i (eqs. 5-6) and their rates J_i_dot along the motion, stacked
 * into J_q^aug (eq. 7). Velocities of orientation tasks are world angular velocities. */
#include <math.h>
#include <string.h>

#include "kernels.h"

/* out (3 x N) += w^ A for the 3 x N A (row stride N) */
static void cross_columns_add(int N, const double *w, const double *A, double *out) {
    for (int c = 0; c < N; c++) {
        double a0 = A[c], a1 = A[N + c], a2 = A[2 * N + c];
        out[c] += w[1] * a2 - w[2] * a1;
        out[N + c] += w[2] * a0 - w[0] * a2;
        out[2 * N + c] += w[0] * a1 - w[1] * a0;
    }
}

/* X Ad_cb^{-T} = [[R0 / m_tot, 0], [-R0 r^, R0]] (eqs. 16, 23) of the rotation R0 and the CG r in base axes */
static void cg_momentum_transform(const double *R0, const double *r, double m_tot, double *T) {
    memset(T, 0, 36 * sizeof(double));
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) T[6 * a + b] = R0[3 * a + b] / m_tot, T[6 * (3 + a) + 3 + b] = R0[3 * a + b];
        T[6 * (3 + a)] = R0[3 * a + 2] * r[1] - R0[3 * a + 1] * r[2];
        T[6 * (3 + a) + 1] = R0[3 * a] * r[2] - R0[3 * a + 2] * r[0];
        T[6 * (3 + a) + 2] = R0[3 * a + 1] * r[0] - R0[3 * a] * r[1];
    }
}

/* J_1 = X Ad_cb^{-T} [M_b M_bm] (eq. 18) and its rate, with R0_dot = R0 w^ and r_dot = R0^T p_cg_dot - v - w x r */
static void cg_momentum_jacobians(const uvms_controller_model *m, const uvms_controller_data *d, double *J, double *J_dot) {
    int N = m->N;
    const double *R0 = d->R, *v = d->zeta, *w = d->zeta + 3;
    double dp[3], r[3], r_dot[3], wr[3], T[36], T_dot[36], T_r[36], R0w[9];
    for (int a = 0; a < 3; a++) dp[a] = d->p_cg[a] - d->o[a];
    for (int a = 0; a < 3; a++) r[a] = R0[a] * dp[0] + R0[3 + a] * dp[1] + R0[6 + a] * dp[2];
    ctrl_cross3(w, r, wr);
    for (int a = 0; a < 3; a++)
        r_dot[a] = R0[a] * d->p_cg_dot[0] + R0[3 + a] * d->p_cg_dot[1] + R0[6 + a] * d->p_cg_dot[2] - v[a] - wr[a];
    /* R0 w^ */
    for (int a = 0; a < 3; a++) {
        const double *Ra = R0 + 3 * a;
        R0w[3 * a] = Ra[1] * w[2] - Ra[2] * w[1];
        R0w[3 * a + 1] = Ra[2] * w[0] - Ra[0] * w[2];
        R0w[3 * a + 2] = Ra[0] * w[1] - Ra[1] * w[0];
    }
    cg_momentum_transform(R0, r, m->m_tot, T);
    cg_momentum_transform(R0w, r, m->m_tot, T_dot);
    cg_momentum_transform(R0, r_dot, m->m_tot, T_r);
    for (int a = 3; a < 6; a++)
        for (int b = 0; b < 3; b++) T_dot[6 * a + b] += T_r[6 * a + b];
    /* J = T M[0:6], J_dot = T_dot M[0:6] + T M_dot[0:6] */
    double *tmp = J_dot + 0;
    ctrl_matmul(6, 6, N, T, 6, d->M, N, J, N);
    ctrl_matmul(6, 6, N, T_dot, 6, d->M, N, tmp, N);
    for (int a = 0; a < 6; a++)
        for (int c = 0; c < N; c++) {
            double s = 0.0;
            for (int l = 0; l < 6; l++) s += T[6 * a + l] * d->M_dot[l * N + c];
            tmp[a * N + c] += s;
        }
}

/* [p_dot; omega] (world) of the point r of a link: [[R, -R r^], [0, R]] J_link */
static void frame_jacobian(int N, const double *R, const double *J_link, const double *r, double *out) {
    for (int c = 0; c < N; c++) {
        double w0 = J_link[3 * N + c], w1 = J_link[4 * N + c], w2 = J_link[5 * N + c];
        double u0 = J_link[c] + w1 * r[2] - w2 * r[1], u1 = J_link[N + c] + w2 * r[0] - w0 * r[2],
               u2 = J_link[2 * N + c] + w0 * r[1] - w1 * r[0];
        for (int k = 0; k < 3; k++) {
            out[k * N + c] = R[3 * k] * u0 + R[3 * k + 1] * u1 + R[3 * k + 2] * u2;
            out[(3 + k) * N + c] = R[3 * k] * w0 + R[3 * k + 1] * w1 + R[3 * k + 2] * w2;
        }
    }
}

/* J = W J_link and its rate blkdiag(omega^, omega^) J + W Jd_link (6 x N each) */
static void frame_jacobians(int N, const double *R, const double *J_link, const double *Jd_link, const double *r,
                            const double *zeta, double *J, double *J_dot) {
    double omega[3];
    frame_jacobian(N, R, J_link, r, J);
    ctrl_matvec(3, N, J + 3 * N, N, zeta, omega);
    frame_jacobian(N, R, Jd_link, r, J_dot);
    cross_columns_add(N, omega, J, J_dot);
    cross_columns_add(N, omega, J + 3 * N, J_dot + 3 * N);
}

/* A = grad(pitch, yaw)(d) (-d^) and its rate for the unit vector d moving at d_dot (rho = |(d_x, d_y)|:
 * UVMS_SINGULAR below 1e-12, the x axis vertical and its yaw undefined) */
static uvms_status pointing_rows(const double *d, const double *d_dot, double *A, double *A_dot) {
    double rho = sqrt(d[0] * d[0] + d[1] * d[1]);
    if (!(rho > 1e-12)) return UVMS_SINGULAR;
    double rho_dot = (d[0] * d_dot[0] + d[1] * d_dot[1]) / rho, g[6], g_dot[6];
    g[0] = d[2] * d[0] / rho, g[1] = d[2] * d[1] / rho, g[2] = -rho;
    g[3] = -d[1] / (rho * rho), g[4] = d[0] / (rho * rho), g[5] = 0.0;
    g_dot[0] = (d_dot[2] * d[0] + d[2] * d_dot[0]) / rho - g[0] * rho_dot / rho;
    g_dot[1] = (d_dot[2] * d[1] + d[2] * d_dot[1]) / rho - g[1] * rho_dot / rho;
    g_dot[2] = -rho_dot;
    g_dot[3] = -d_dot[1] / (rho * rho) - 2 * g[3] * rho_dot / rho;
    g_dot[4] = d_dot[0] / (rho * rho) - 2 * g[4] * rho_dot / rho;
    g_dot[5] = 0.0;
    /* rows (d x g)^T and their rates d_dot x g + d x g_dot */
    for (int k = 0; k < 2; k++)
        for (int a = 0; a < 3; a++) {
            int b = (a + 1) % 3, c = (a + 2) % 3;
            const double *gk = g + 3 * k, *gdk = g_dot + 3 * k;
            A[3 * k + a] = d[b] * gk[c] - d[c] * gk[b];
            A_dot[3 * k + a] = d_dot[b] * gk[c] - d_dot[c] * gk[b] + d[b] * gdk[c] - d[c] * gdk[b];
        }
    return UVMS_OK;
}

/* J = A J_omega and its rate A_dot J_omega + A J_omega_dot, J_omega = R J_link[3:6], J_omega_dot = omega^ J_omega + R Jd_link[3:6] */
static uvms_status pointing_jacobians(int N, const double *R, const double *J_link, const double *Jd_link,
                                      const double *zeta, double *J, double *J_dot, double *work) {
    double *Jw = work, *Jwd = work + 3 * N, d[3] = {R[0], R[3], R[6]}, omega[3], d_dot[3], A[6], A_dot[6];
    ctrl_matmul(3, 3, N, R, 3, J_link + 3 * N, N, Jw, N);
    ctrl_matvec(3, N, Jw, N, zeta, omega);
    ctrl_matmul(3, 3, N, R, 3, Jd_link + 3 * N, N, Jwd, N);
    cross_columns_add(N, omega, Jw, Jwd);
    ctrl_cross3(omega, d, d_dot);
    uvms_status st = pointing_rows(d, d_dot, A, A_dot);
    if (st != UVMS_OK) return st;
    ctrl_matmul(2, 3, N, A, 3, Jw, N, J, N);
    ctrl_matmul(2, 3, N, A_dot, 3, Jw, N, J_dot, N);
    for (int k = 0; k < 2; k++)
        for (int c = 0; c < N; c++)
            J_dot[k * N + c] += A[3 * k] * Jwd[c] + A[3 * k + 1] * Jwd[N + c] + A[3 * k + 2] * Jwd[2 * N + c];
    return UVMS_OK;
}

/* x_i of every task: p_cg; [p; q] of a frame; its position; pitch and yaw of a link's x axis; joint angles */
static void stack_values(const uvms_controller_model *m, uvms_controller_data *d) {
    for (int i = 0; i < m->q; i++) {
        double *x = d->x + m->value_offset[i];
        int k = m->task_link[i];
        const double *R = d->R + 9 * k, *o = d->o + 3 * k, *r = m->task_point + 3 * i;
        switch (m->task_code[i]) {
        case UVMS_TASK_CG_MOMENTUM:
            memcpy(x, d->p_cg, 3 * sizeof(double));
            break;
        case UVMS_TASK_FRAME_POSE:
        case UVMS_TASK_FRAME_POSITION:
            for (int a = 0; a < 3; a++) x[a] = o[a] + (R[3 * a] * r[0] + R[3 * a + 1] * r[1] + R[3 * a + 2] * r[2]);
            if (m->task_code[i] == UVMS_TASK_FRAME_POSE) {
                double RRf[9];
                ctrl_matmul(3, 3, 3, R, 3, m->task_rotation + 9 * i, 3, RRf, 3);
                ctrl_rot_to_quat(RRf, x + 3);
            }
            break;
        case UVMS_TASK_LINK_POINTING:
            x[0] = atan2(-R[6], hypot(R[0], R[3]));
            x[1] = atan2(R[3], R[0]);
            break;
        default:
            for (int j = 0; j < m->value_offset[i + 1] - m->value_offset[i]; j++)
                x[j] = d->xi[7 + m->task_joints[i * m->joints_width + j]];
        }
    }
}

uvms_status uvms_controller_task_stack(const uvms_controller_model *m, uvms_controller_data *d) {
    int N = m->N;
    double *F = d->work, *F_dot = F + 6 * N, *work = F_dot + 6 * N;
    stack_values(m, d);
    /* J_q^aug = [J_1; ...; J_q] and its rate, task by task */
    for (int i = 0; i < m->q; i++) {
        int a = m->offset[i], m_i = m->offset[i + 1] - a, k = m->task_link[i];
        double *J = d->J_aug + (size_t)a * N, *J_dot = d->J_aug_dot + (size_t)a * N;
        const double *R = d->R + 9 * k, *Jl = d->J + (size_t)k * 6 * N, *Jdl = d->Jd + (size_t)k * 6 * N;
        switch (m->task_code[i]) {
        case UVMS_TASK_CG_MOMENTUM:
            cg_momentum_jacobians(m, d, J, J_dot);
            break;
        case UVMS_TASK_FRAME_POSE:
            frame_jacobians(N, R, Jl, Jdl, m->task_point + 3 * i, d->zeta, J, J_dot);
            break;
        case UVMS_TASK_FRAME_POSITION:
            frame_jacobians(N, R, Jl, Jdl, m->task_point + 3 * i, d->zeta, F, F_dot);
            memcpy(J, F, 3 * (size_t)N * sizeof(double));
            memcpy(J_dot, F_dot, 3 * (size_t)N * sizeof(double));
            break;
        case UVMS_TASK_LINK_POINTING: {
            uvms_status st = pointing_jacobians(N, R, Jl, Jdl, d->zeta, J, J_dot, work);
            if (st != UVMS_OK) return st;
            break;
        }
        default: /* joint angles: a constant selection */
            memset(J, 0, (size_t)m_i * N * sizeof(double));
            memset(J_dot, 0, (size_t)m_i * N * sizeof(double));
            for (int j = 0; j < m_i; j++) J[j * N + 6 + m->task_joints[i * m->joints_width + j]] = 1.0;
        }
    }
    return UVMS_OK;
}

void ctrl_stack_errors(const uvms_controller_model *m, const double *x, const double *x_d, double *x_tilde) {
    const double two_pi = 2.0 * 3.14159265358979323846;
    memset(x_tilde, 0, (size_t)m->rows * sizeof(double));
    for (int i = 0; i < m->q; i++) {
        int a = m->value_offset[i], size = m->value_offset[i + 1] - a;
        double *e = x_tilde + m->offset[i];
        switch (m->task_code[i]) {
        case UVMS_TASK_FRAME_POSE: /* [p - p_d; orientation error] */
            for (int k = 0; k < 3; k++) e[k] = x[a + k] - x_d[a + k];
            ctrl_orientation_error(x + a + 3, x_d + a + 3, e + 3);
            break;
        case UVMS_TASK_LINK_POINTING: { /* the yaw difference wrapped to [-pi, pi) (a floored modulo) */
            e[0] = x[a] - x_d[a];
            double w = fmod(x[a + 1] - x_d[a + 1] + 3.14159265358979323846, two_pi);
            if (w != 0.0) {
                if (w < 0) w += two_pi;
            } else {
                w = 0.0;
            }
            e[1] = w - 3.14159265358979323846;
            break;
        }
        default: /* CG (p_cg_tilde; the momentum rows stay 0), position, joint angles */
            for (int k = 0; k < size; k++) e[k] = x[a + k] - x_d[a + k];
        }
    }
}
