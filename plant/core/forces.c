/* The external link forces of eq. (1b): restoring (weight at the CG, buoyancy at the CB under the
 * apparent gravity), damping (linear + quadratic at the damping point, on the velocity relative to the
 * water) and thrust (each thruster along its direction, at its position), per link at its origin. */
#include <math.h>

#include "plant.h"
#include "spatial.h"

UVMS_HOT void uvms_link_forces(const uvms_plant_model *m, uvms_plant_data *d, const double *tau_thr) {
    for (int i = 0; i < m->nb; i++) {
        const double *g = d->gl + 3 * i, *v = d->v + 6 * i;
        double *f = d->f + 6 * i;
        /* restoring: m g at the CG, -rho V g at the CB (constants of uvms_plant_data_init) */
        const double *rc = d->rc + 4 * i;
        double cw[3];
        cross3(rc + 1, g, cw);
        const double f_r[6] = {rc[0] * g[0], rc[0] * g[1], rc[0] * g[2], cw[0], cw[1], cw[2]};
        /* damping: -(D_lin + D_quad |v_d|) v_d at r_d, v_d = v + w x r_d */
        const double *r = m->r_d + 3 * i, *Dq = m->D_quad + 6 * i;
        double wr[3], Dv[6], fd[6], rf[3];
        cross3(v + 3, r, wr);
        const double vd[6] = {v[0] + wr[0], v[1] + wr[1], v[2] + wr[2], v[3], v[4], v[5]};
        if (d->flags[i] != 0.0) { /* a diagonal D_lin (the common case, flagged by uvms_plant_data_init) */
            const double *Dl = m->D_lin + 36 * i;
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) Dv[k] = Dl[7 * k] * vd[k];
        } else
            mat6v(m->D_lin + 36 * i, vd, Dv);
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) fd[k] = Dv[k] * -1.0 - Dq[k] * fabs(vd[k]) * vd[k];
        /* moved to the link origin */
        cross3(r, fd, rf);
        UVMS_UNROLL
        for (int k = 0; k < 3; k++) f[k] = f_r[k] + fd[k], f[3 + k] = f_r[3 + k] + (fd[3 + k] + rf[k]);
    }
    if (!tau_thr) return;
    /* thrust tau_k d_k at r_k: tau_k times the unit wrench */
    for (int k = 0; k < m->m; k++) {
        const double t = tau_thr[k], *w = d->thr_w + 6 * k;
        double *f = d->f + 6 * m->thr_link[k];
        UVMS_UNROLL
        for (int a = 0; a < 6; a++) f[a] += t * w[a];
    }
}
