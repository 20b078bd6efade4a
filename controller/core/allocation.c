/* Structure-preserving thrust allocation (Section 4.2): eqs. (36)-(38). u = B^{double dagger} J_bar^T F with
 * the block (1,2,3)-inverse of the lower block-triangular B = [[B_thr, 0], [B_theta, I_n]] (eq. 3): the
 * thrusters realise the generalised force on the base, the joints the rest (Remark 6). */
#include <string.h>

#include "kernels.h"

uvms_status uvms_allocate(int N, int m, const double *B, const double *tau, double *u, double *work) {
    int n_u = m + N - 6;
    double *BBt = work, *BBt_inv = BBt + 36, *spd = BBt_inv + 36, y[6];
    /* B_thr has full row rank (Assumption 1): B_thr^+ = B_thr^T (B_thr B_thr^T)^-1 */
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++) {
            double s = 0.0;
            for (int k = 0; k < m; k++) s += B[a * n_u + k] * B[b * n_u + k];
            BBt[6 * a + b] = s;
        }
    uvms_status st = uvms_spd_inverse(6, BBt, BBt_inv, spd);
    if (st != UVMS_OK) return st;
    ctrl_matvec(6, 6, BBt_inv, 6, tau, y);
    /* tau_thr = B_thr^+ tau_b */
    for (int k = 0; k < m; k++) {
        double s = 0.0;
        for (int a = 0; a < 6; a++) s += B[a * n_u + k] * y[a];
        u[k] = s;
    }
    /* tau_joint = tau_theta - B_theta tau_thr (A22 = I_n) */
    for (int j = 0; j < N - 6; j++) {
        double s = 0.0;
        for (int k = 0; k < m; k++) s += B[(6 + j) * n_u + k] * u[k];
        u[m + j] = tau[6 + j] - s;
    }
    return UVMS_OK;
}

uvms_status uvms_controller_allocation(const uvms_controller_model *m, uvms_controller_data *d) {
    int N = m->N;
    double *tau = d->work, *work = tau + N;
    /* tau = g + J_bar^T F (eqs. 37-38: J_bar^-T g need not be transformed) */
    for (int c = 0; c < N; c++) {
        double s = 0.0;
        for (int k = 0; k < N; k++) s += d->J_bar[(size_t)k * N + c] * d->F[k];
        tau[c] = d->g[c] + s;
    }
    uvms_status st = uvms_allocate(N, m->m, d->B, tau, d->u, work);
    if (st != UVMS_OK) return st;
    /* the saturation flags before any clipping, then u clipped to [lower, upper] if asked */
    for (int k = 0; k < m->n_u; k++) {
        d->saturated[k] = (d->u[k] < m->lower[k] || d->u[k] > m->upper[k]) ? 1.0 : 0.0;
        if (*m->clip) {
            double c = d->u[k] < m->lower[k] ? m->lower[k] : d->u[k];
            d->u[k] = c > m->upper[k] ? m->upper[k] : c;
        }
    }
    return UVMS_OK;
}
