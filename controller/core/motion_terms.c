/* The terms of eq. (1b) at a state (xi, zeta) and their rates along the motion, from the controller's
 * own model (Assumption 4): link poses, body Jacobians J_i and their rates Jd_i, M, C and D as sums
 * over the links, M_dot = C + C^T, g(eta), B(theta) of eq. (3), the CG and its velocity. */
#include <math.h>
#include <string.h>

#include "kernels.h"

/* E[i] = Rot(axis_i, theta_i)^T E_tree[i] (Rodrigues), E[0] = 1 */
static void joint_rotations(const uvms_controller_model *m, const double *theta, double *E) {
    memset(E, 0, 9 * sizeof(double));
    E[0] = E[4] = E[8] = 1.0;
    for (int i = 1; i < m->nb; i++) {
        const double *ax = m->axis + 3 * i, *Et = m->E_tree + 9 * i;
        double x = ax[0], y = ax[1], z = ax[2], c = cos(theta[i - 1]), s = sin(theta[i - 1]), t = 1.0 - c;
        double Rot[9] = {c + t * x * x, t * x * y - s * z, t * x * z + s * y,
                         t * x * y + s * z, c + t * y * y, t * y * z - s * x,
                         t * x * z - s * y, t * y * z + s * x, c + t * z * z};
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                E[9 * i + 3 * a + b] = Rot[a] * Et[b] + Rot[3 + a] * Et[3 + b] + Rot[6 + a] * Et[6 + b];
    }
}

/* R_i = R_p E_i^T, o_i = o_p + R_p r_i (world) */
static void forward_kinematics(const uvms_controller_model *m, const double *xi, const double *E, double *R, double *o) {
    ctrl_quat_to_rot(xi + 3, R);
    o[0] = xi[0], o[1] = xi[1], o[2] = xi[2];
    for (int i = 1; i < m->nb; i++) {
        const double *Rp = R + 9 * m->parent[i], *op = o + 3 * m->parent[i], *r = m->r_tree + 3 * i, *Ei = E + 9 * i;
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++)
                R[9 * i + 3 * a + b] = Rp[3 * a] * Ei[3 * b] + Rp[3 * a + 1] * Ei[3 * b + 1] + Rp[3 * a + 2] * Ei[3 * b + 2];
            o[3 * i + a] = op[a] + Rp[3 * a] * r[0] + Rp[3 * a + 1] * r[1] + Rp[3 * a + 2] * r[2];
        }
    }
}

/* J_i = i_X_p J_p + S_i e_i and Jd_i = i_X_p Jd_p - crm(S_i theta_dot_i) J_i (link coordinates) */
CTRL_HOT static void link_jacobians(const uvms_controller_model *m, const double *E, const double *theta_dot, double *J, double *Jd) {
    int N = m->N;
    memset(J, 0, (size_t)m->nb * 6 * N * sizeof(double));
    memset(Jd, 0, (size_t)m->nb * 6 * N * sizeof(double));
    for (int k = 0; k < 6; k++) J[k * N + k] = 1.0;
    for (int i = 1; i < m->nb; i++) {
        const double *Ei = E + 9 * i, *r = m->r_tree + 3 * i, *ax = m->axis + 3 * i;
        double *Ji = J + (size_t)i * 6 * N, *Jdi = Jd + (size_t)i * 6 * N;
        const double *Jp = J + (size_t)m->parent[i] * 6 * N, *Jdp = Jd + (size_t)m->parent[i] * 6 * N;
        /* i_X_p [v; w] = [E (v - r x w); E w] on the parent's columns (tree order: < 5 + i) */
        for (int pass = 0; pass < 2; pass++) {
            const double *X = pass ? Jdp : Jp;
            double *Y = pass ? Jdi : Ji;
            for (int c = 0; c < 5 + i; c++) {
                double w[3] = {X[3 * N + c], X[4 * N + c], X[5 * N + c]}, rw[3];
                ctrl_cross3(r, w, rw);
                double v[3] = {X[c] - rw[0], X[N + c] - rw[1], X[2 * N + c] - rw[2]};
                for (int a = 0; a < 3; a++) {
                    Y[a * N + c] = Ei[3 * a] * v[0] + Ei[3 * a + 1] * v[1] + Ei[3 * a + 2] * v[2];
                    Y[(3 + a) * N + c] = Ei[3 * a] * w[0] + Ei[3 * a + 1] * w[1] + Ei[3 * a + 2] * w[2];
                }
            }
        }
        for (int k = 0; k < 3; k++) Ji[(3 + k) * N + 5 + i] = ax[k];
        /* - crm([0; w]) J_i = - blkdiag(w^, w^) J_i, w = axis theta_dot_i */
        double w[3] = {ax[0] * theta_dot[i - 1], ax[1] * theta_dot[i - 1], ax[2] * theta_dot[i - 1]};
        for (int c = 0; c < 5 + i; c++)
            for (int b = 0; b < 6; b += 3) {
                double x = Ji[b * N + c], y = Ji[(b + 1) * N + c], z = Ji[(b + 2) * N + c];
                Jdi[b * N + c] -= w[1] * z - w[2] * y;
                Jdi[(b + 1) * N + c] -= w[2] * x - w[0] * z;
                Jdi[(b + 2) * N + c] -= w[0] * y - w[1] * x;
            }
    }
}

/* M, C and D of eq. (1b) as sums over the links: M = sum J_i^T I_i J_i, C = sum J_i^T (I_i Jd_i + fbar(I_i v_i) J_i),
 * D = sum T_i^T D_i(v_d) T_i with T_i the Jacobian of link i's damping point; link i spans columns < 6 + i */
CTRL_HOT static void joint_space_terms(const uvms_controller_model *m, uvms_controller_data *d, double *work) {
    int N = m->N;
    double *W = work, *WC = W + 6 * N, *WD = WC + 6 * N, *T = WD + 6 * N;
    /* every link's D_lin diagonal: so is every D_i, and D is symmetric (its upper triangle summed) */
    int sym = 1;
    for (int k = 0; k < 36 * m->nb; k++) sym &= k % 36 % 7 == 0 || m->D_lin[k] == 0.0;
    memset(d->M, 0, (size_t)N * N * sizeof(double));
    memset(d->C, 0, (size_t)N * N * sizeof(double));
    memset(d->D, 0, (size_t)N * N * sizeof(double));
    for (int i = 0; i < m->nb; i++) {
        const double *Ji = d->J + (size_t)i * 6 * N, *Jdi = d->Jd + (size_t)i * 6 * N, *Ii = m->I + 36 * i;
        const double *r = m->r_d + 3 * i;
        int cols = 6 + i < N ? 6 + i : N;
        double h[6], vd[6], Di[36];
        /* h = I_i v_i, fbar(h) = [[0, -f^], [-f^, -n^]] for h = [f; n] */
        ctrl_matvec(6, 6, Ii, 6, d->V + 6 * i, h);
        /* T_i = [[1, -r^], [0, 1]] J_i and D_i = D_lin + diag(D_quad |v_d|), v_d = T_i zeta */
        for (int c = 0; c < cols; c++) {
            double w0 = Ji[3 * N + c], w1 = Ji[4 * N + c], w2 = Ji[5 * N + c];
            T[c] = Ji[c] + w1 * r[2] - w2 * r[1];
            T[N + c] = Ji[N + c] + w2 * r[0] - w0 * r[2];
            T[2 * N + c] = Ji[2 * N + c] + w0 * r[1] - w1 * r[0];
            T[3 * N + c] = w0, T[4 * N + c] = w1, T[5 * N + c] = w2;
        }
        ctrl_matvec(6, cols, T, N, d->zeta, vd);
        memcpy(Di, m->D_lin + 36 * i, 36 * sizeof(double));
        int diag = 1; /* D_lin diagonal, so is D_i */
        for (int k = 0; k < 36; k++) {
            diag &= k % 7 == 0 || Di[k] == 0.0;
            if (k % 7 == 0) Di[k] += m->D_quad[6 * i + k / 7] * fabs(vd[k / 7]);
        }
        /* W = I_i J_i, WC = I_i Jd_i */
        for (int k = 0; k < 6; k++)
            for (int c = 0; c < cols; c++) {
                double a = 0.0, b = 0.0;
                for (int l = 0; l < 6; l++) {
                    a += Ii[6 * k + l] * Ji[l * N + c];
                    b += Ii[6 * k + l] * Jdi[l * N + c];
                }
                W[k * N + c] = a, WC[k * N + c] = b;
            }
        /* WC += fbar(h) J_i = [w x f; v x f + w x n] column by column (fbar's zeros skipped) */
        for (int c = 0; c < cols; c++) {
            double v0 = Ji[c], v1 = Ji[N + c], v2 = Ji[2 * N + c], w0 = Ji[3 * N + c], w1 = Ji[4 * N + c], w2 = Ji[5 * N + c];
            WC[c] += w1 * h[2] - w2 * h[1];
            WC[N + c] += w2 * h[0] - w0 * h[2];
            WC[2 * N + c] += w0 * h[1] - w1 * h[0];
            WC[3 * N + c] += v1 * h[2] - v2 * h[1] + w1 * h[5] - w2 * h[4];
            WC[4 * N + c] += v2 * h[0] - v0 * h[2] + w2 * h[3] - w0 * h[5];
            WC[5 * N + c] += v0 * h[1] - v1 * h[0] + w0 * h[4] - w1 * h[3];
        }
        /* WD = D_i T_i (a diagonal D_i: its diagonal alone) */
        if (diag)
            for (int k = 0; k < 6; k++)
                for (int c = 0; c < cols; c++) WD[k * N + c] = Di[7 * k] * T[k * N + c];
        else
            for (int k = 0; k < 6; k++)
                for (int c = 0; c < cols; c++) {
                    double e = 0.0;
                    for (int l = 0; l < 6; l++) e += Di[6 * k + l] * T[l * N + c];
                    WD[k * N + c] = e;
                }
        /* M += J_i^T W (its upper triangle), C += J_i^T WC, D += T_i^T WD on the block of link i's columns */
        for (int a = 0; a < cols; a++) {
            double *restrict Ma = d->M + (size_t)a * N, *restrict Ca = d->C + (size_t)a * N, *restrict Da = d->D + (size_t)a * N;
            for (int k = 0; k < 6; k++) {
                double ja = Ji[k * N + a], ta = T[k * N + a];
                const double *restrict Wk = W + k * N, *restrict WCk = WC + k * N, *restrict WDk = WD + k * N;
                int c = a;
                for (; c + 1 < cols; c += 2) Ma[c] += ja * Wk[c], Ma[c + 1] += ja * Wk[c + 1];
                if (c < cols) Ma[c] += ja * Wk[c];
                c = sym ? a : 0;
                for (; c + 1 < cols; c += 2) Da[c] += ta * WDk[c], Da[c + 1] += ta * WDk[c + 1];
                if (c < cols) Da[c] += ta * WDk[c];
                c = 0;
                for (; c + 1 < cols; c += 2) Ca[c] += ja * WCk[c], Ca[c + 1] += ja * WCk[c + 1]; /* pairs: SLP at -O2 */
                if (c < cols) Ca[c] += ja * WCk[c];
            }
        }
    }
    /* M (and a symmetric D) symmetric: the lower triangle */
    for (int a = 0; a < N; a++)
        for (int c = 0; c < a; c++) {
            d->M[(size_t)a * N + c] = d->M[(size_t)c * N + a];
            if (sym) d->D[(size_t)a * N + c] = d->D[(size_t)c * N + a];
        }
}

/* g(eta) = -sum_i J_i^T f_i (weight at the CG, buoyancy at the CB) and B(theta) of eq. (3):
 * thruster columns J_link^T [d; r x d], the joints' identity */
static void restoring_and_input(const uvms_controller_model *m, uvms_controller_data *d) {
    int N = m->N, n_u = m->n_u;
    double gz = m->env[0], rho = m->env[1];
    memset(d->g, 0, (size_t)N * sizeof(double));
    for (int i = 0; i < m->nb; i++) {
        const double *Ri = d->R + 9 * i, *Ji = d->J + (size_t)i * 6 * N;
        double gl[3] = {Ri[6] * gz, Ri[7] * gz, Ri[8] * gz}, cw[3], cb[3], f[6];
        double mw = m->mass[i], mb = -rho * m->volume[i];
        ctrl_cross3(m->cg + 3 * i, gl, cw);
        ctrl_cross3(m->cb + 3 * i, gl, cb);
        for (int a = 0; a < 3; a++) f[a] = (mw + mb) * gl[a], f[3 + a] = mw * cw[a] + mb * cb[a];
        int cols = 6 + i < N ? 6 + i : N; /* J_i's zero columns skipped */
        for (int k = 0; k < 6; k++)
            for (int c = 0; c < cols; c++) d->g[c] += Ji[k * N + c] * -f[k];
    }
    memset(d->B, 0, (size_t)N * n_u * sizeof(double));
    for (int k = 0; k < m->m; k++) {
        const double *dir = m->thr_dir + 3 * k, *Jl = d->J + (size_t)m->thr_link[k] * 6 * N;
        double f[6] = {dir[0], dir[1], dir[2]};
        ctrl_cross3(m->thr_pos + 3 * k, dir, f + 3);
        for (int c = 0; c < N; c++) {
            double s = 0.0;
            for (int l = 0; l < 6; l++) s += Jl[l * N + c] * f[l];
            d->B[(size_t)c * n_u + k] = s;
        }
    }
    for (int j = 0; j < m->n; j++) d->B[(size_t)(6 + j) * n_u + m->m + j] = 1.0;
}

/* p_cg = sum m_i (o_i + R_i c_i) / m_tot and p_cg_dot = sum m_i R_i (v_i + omega_i x c_i) / m_tot */
static void centre_of_gravity(const uvms_controller_model *m, uvms_controller_data *d) {
    double p[3] = {0, 0, 0}, pd[3] = {0, 0, 0};
    for (int i = 0; i < m->nb; i++) {
        const double *Ri = d->R + 9 * i, *c = m->cg + 3 * i, *V = d->V + 6 * i;
        double mi = m->mass[i], wc[3];
        ctrl_cross3(V + 3, c, wc);
        double u[3] = {V[0] + wc[0], V[1] + wc[1], V[2] + wc[2]};
        for (int r = 0; r < 3; r++) {
            p[r] += mi * (d->o[3 * i + r] + Ri[3 * r] * c[0] + Ri[3 * r + 1] * c[1] + Ri[3 * r + 2] * c[2]);
            pd[r] += mi * (Ri[3 * r] * u[0] + Ri[3 * r + 1] * u[1] + Ri[3 * r + 2] * u[2]);
        }
    }
    for (int r = 0; r < 3; r++) d->p_cg[r] = p[r] / m->m_tot, d->p_cg_dot[r] = pd[r] / m->m_tot;
}

uvms_status uvms_controller_motion_terms(const uvms_controller_model *m, uvms_controller_data *d) {
    int N = m->N;
    joint_rotations(m, d->xi + 7, d->E);
    forward_kinematics(m, d->xi, d->E, d->R, d->o);
    link_jacobians(m, d->E, d->zeta + 6, d->J, d->Jd);
    /* link velocities v_i = J_i zeta */
    for (int i = 0; i < m->nb; i++) ctrl_matvec(6, 6 + i < N ? 6 + i : N, d->J + (size_t)i * 6 * N, N, d->zeta, d->V + 6 * i);
    joint_space_terms(m, d, d->work);
    /* M_dot = C + C^T: M_dot - 2C is skew-symmetric (Section 2) */
    for (int a = 0; a < N; a++)
        for (int c = 0; c < N; c++) d->M_dot[a * N + c] = d->C[a * N + c] + d->C[c * N + a];
    restoring_and_input(m, d);
    centre_of_gravity(m, d);
    return UVMS_OK;
}
