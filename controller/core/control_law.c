/* Tracking control law in dynamically consistent task coordinates (Section 4.1): eqs. (25)-(35) over the
 * whole stack, the blocks of the task-space matrices found by the task offsets. */
#include <string.h>

#include "kernels.h"

uvms_status uvms_controller_law(const uvms_controller_model *m, uvms_controller_data *d) {
    int N = m->N, q = m->q;
    size_t NN = (size_t)N * N;
    const double *x_d = d->refs, *xd = d->refs + m->values, *xdd = xd + N, *v = d->v, *x_dot = d->x_dot;
    double *md_full = d->work, *md = md_full + NN, *t1 = md + NN, *t2 = t1 + N, *t3 = t2 + N, *t4 = t3 + N,
           *gamma = t4 + N, *xr_dot = gamma + N, *xr_ddot = xr_dot + N;
    if (m->rows != N) return UVMS_BAD_INPUT;
    ctrl_stack_errors(m, d->x, x_d, d->x_tilde); /* eq. (31) */
    /* mu + delta; for a momentum-like first task its rows of mu v vanish (Section 4.1): delta's rows only */
    for (size_t k = 0; k < NN; k++) md_full[k] = d->mu[k] + d->delta[k];
    if (m->momentum_first)
        memcpy(md_full + (size_t)m->offset[0] * N, d->delta + (size_t)m->offset[0] * N,
               (size_t)(m->offset[1] - m->offset[0]) * N * sizeof(double));
    /* md: its block diagonal mu_ii + delta_ii */
    memset(md, 0, NN * sizeof(double));
    for (int i = 0; i < q; i++)
        for (int r = m->offset[i]; r < m->offset[i + 1]; r++)
            for (int c = m->offset[i]; c < m->offset[i + 1]; c++) md[(size_t)r * N + c] = md_full[(size_t)r * N + c];
    /* F_mu* + F_delta: the off-diagonal blocks times v (26)-(27) */
    ctrl_matvec(N, N, md_full, N, v, t1);
    ctrl_matvec(N, N, md, N, v, t2);
    for (int k = 0; k < N; k++) d->F[k] = t1[k] - t2[k];
    /* gamma = md (G - I) xd + M_bar G_dot xd + M_bar (G - I) xdd: Gamma xd + Psi xdd of (30b), (31) */
    ctrl_matvec(N, N, d->G, N, xd, t1);
    for (int k = 0; k < N; k++) t1[k] -= xd[k];
    ctrl_matvec(N, N, md, N, t1, gamma);
    ctrl_matvec(N, N, d->G_dot, N, xd, t2);
    ctrl_matvec(N, N, d->M_bar, N, t2, t3);
    for (int k = 0; k < N; k++) gamma[k] += t3[k];
    ctrl_matvec(N, N, d->G, N, xdd, t1);
    for (int k = 0; k < N; k++) t1[k] -= xdd[k];
    ctrl_matvec(N, N, d->M_bar, N, t1, t3);
    for (int k = 0; k < N; k++) gamma[k] += t3[k];
    /* eqs. (32), (35): x_r_dot = xd - Lambda x_tilde, x_r_ddot = xdd - Lambda (x_dot - xd); s = x_dot - x_r_dot (33) */
    ctrl_matvec(N, N, m->Lambda, N, d->x_tilde, t1);
    for (int k = 0; k < N; k++) xr_dot[k] = xd[k] - t1[k], t4[k] = x_dot[k] - xd[k];
    ctrl_matvec(N, N, m->Lambda, N, t4, t1);
    for (int k = 0; k < N; k++) xr_ddot[k] = xdd[k] - t1[k], d->s[k] = x_dot[k] - xr_dot[k];
    /* F_ctrl = M_bar x_r_ddot + md x_r_dot - D s - K x_tilde + gamma (31), (34) */
    ctrl_matvec(N, N, d->M_bar, N, xr_ddot, t1);
    ctrl_matvec(N, N, md, N, xr_dot, t2);
    ctrl_matvec(N, N, m->D, N, d->s, t3);
    ctrl_matvec(N, N, m->K, N, d->x_tilde, t4);
    for (int k = 0; k < N; k++) d->F[k] += t1[k] + t2[k] - t3[k] - t4[k] + gamma[k];
    return UVMS_OK;
}
