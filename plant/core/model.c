/* The plant's model (pointers into the caller's ints/reals, checked) and its data block. */
#include <math.h>
#include <string.h>

#include "plant.h"

uvms_status uvms_plant_model_init(uvms_plant_model *m, const int *ints, int n_ints, const double *reals,
                                  int n_reals) {
    /* the counts, then the sizes they imply */
    if (!m || !ints || !reals || n_ints < 2) return UVMS_BAD_INPUT;
    const int nb = ints[0], nt = ints[1];
    if (nb < 1 || nt < 0 || nb > 100000 || nt > 100000) return UVMS_BAD_INPUT;
    if (n_ints != UVMS_PLANT_INTS(nb, nt) || n_reals != UVMS_PLANT_REALS(nb, nt)) return UVMS_BAD_INPUT;
    /* the tree in topological order, the thrusters on links */
    const int *parent = ints + 2, *thr_link = ints + 2 + nb;
    if (parent[0] != -1) return UVMS_BAD_INPUT;
    for (int i = 1; i < nb; i++)
        if (parent[i] < 0 || parent[i] >= i) return UVMS_BAD_INPUT;
    for (int k = 0; k < nt; k++)
        if (thr_link[k] < 0 || thr_link[k] >= nb) return UVMS_BAD_INPUT;
    /* every real finite, and a mass to divide the CG by */
    double total = 0.0;
    for (int k = 0; k < n_reals; k++)
        if (!isfinite(reals[k])) return UVMS_BAD_INPUT;
    /* the blocks, in the order of docs/core.md */
    const double *p = reals + 2;
    m->nb = nb;
    m->n = nb - 1;
    m->m = nt;
    m->parent = parent;
    m->thr_link = thr_link;
    m->gravity = reals[0];
    m->rho = reals[1];
    m->E_tree = p, p += 9 * nb;
    m->r_tree = p, p += 3 * nb;
    m->axis = p, p += 3 * nb;
    m->I = p, p += 36 * nb;
    m->I_rb = p, p += 36 * nb;
    m->mass = p, p += nb;
    m->cg = p, p += 3 * nb;
    m->volume = p, p += nb;
    m->cb = p, p += 3 * nb;
    m->D_lin = p, p += 36 * nb;
    m->D_quad = p, p += 6 * nb;
    m->r_d = p, p += 3 * nb;
    m->thr_pos = p, p += 3 * nt;
    m->thr_dir = p;
    for (int i = 0; i < nb; i++) total += m->mass[i];
    if (!(total > 0.0)) return UVMS_BAD_INPUT;
    return UVMS_OK;
}

/* the data block's arrays: (field, size) in layout order */
#define UVMS_PLANT_DATA_FIELDS(F, nb, N, X)                                                                   \
    F(E, 9 * (nb)) F(gl, 3 * (nb)) F(v, 6 * (nb)) F(vJ, 6 * (nb)) F(f, 6 * (nb)) F(a, 6 * (nb)) F(fr, 6 * (nb)) \
    F(c, 6 * (nb)) F(IA, 36 * (nb)) F(pA, 6 * (nb)) F(U, 6 * (nb)) F(Dd, (nb)) F(uu, (nb)) F(Ia, 36)             \
    F(R, 9 * (nb)) F(o, 3 * (nb)) F(J, 6 * (nb) * (N)) F(Jd, 6 * (nb) * (N)) F(W, 6 * (N))          \
    F(W2, 6 * (N)) F(flags, 2 * (nb)) F(rc, 4 * (nb)) F(cs, 2 * (nb)) F(cs0, 2 * (nb)) F(thr_w, 6 * (m->m)) F(zeta_r, (N)) F(acc, (N)) F(xr, (X)) F(xs, (X)) F(k, 4 * (X))

size_t uvms_plant_data_size(const uvms_plant_model *m) {
    const size_t nb = (size_t)m->nb, N = 6 + (size_t)m->n, X = 13 + 2 * (size_t)m->n;
    size_t total = 0;
#define UVMS_SIZE(name, count) total += (count);
    UVMS_PLANT_DATA_FIELDS(UVMS_SIZE, nb, N, X)
#undef UVMS_SIZE
    return total;
}

void uvms_plant_data_init(const uvms_plant_model *m, uvms_plant_data *d, double *buffer) {
    const size_t nb = (size_t)m->nb, N = 6 + (size_t)m->n, X = 13 + 2 * (size_t)m->n;
    memset(buffer, 0, uvms_plant_data_size(m) * sizeof(double));
    double *p = buffer;
#define UVMS_POINT(name, count) d->name = p, p += (count);
    UVMS_PLANT_DATA_FIELDS(UVMS_POINT, nb, N, X)
#undef UVMS_POINT
    /* the model's structure and constants the step uses: D_lin diagonal (6 products instead of 36),
     * E_tree the identity (E_i = Rot^T directly) and the joint axis a coordinate axis (congruences by planes), the restoring force's (m - rho V) and m c_g - rho V c_b */
    const int nbl = m->nb;
    for (int i = 0; i < nbl; i++) {
        const double *Dl = m->D_lin + 36 * i, *Et = m->E_tree + 9 * i;
        int diagonal = 1, identity = 1;
        for (int k = 0; k < 36; k++)
            if (k % 7 != 0 && Dl[k] != 0.0) diagonal = 0;
        for (int k = 0; k < 9; k++)
            if (Et[k] != (k % 4 == 0 ? 1.0 : 0.0)) identity = 0;
        d->flags[i] = diagonal;
        /* 0: any E_tree; 1: E_tree = 1; 2 + k: and axis e_k; 5 + k: and axis -e_k */
        int kind = identity;
        for (int k = 0; identity && i > 0 && k < 3; k++) {
            const double *ax = m->axis + 3 * i;
            const int others_zero = ax[(k + 1) % 3] == 0.0 && ax[(k + 2) % 3] == 0.0;
            if (others_zero && ax[k] == 1.0) kind = 2 + k;
            if (others_zero && ax[k] == -1.0) kind = 5 + k;
        }
        d->flags[nbl + i] = kind;
        const double mw = m->mass[i], mb = -m->rho * m->volume[i];
        d->rc[4 * i] = mw + mb;
        for (int k = 0; k < 3; k++) d->rc[4 * i + 1 + k] = mw * m->cg[3 * i + k] + mb * m->cb[3 * i + k];
    }
    /* each thruster's unit wrench [d_k; r_k x d_k] at its link's origin */
    for (int k = 0; k < m->m; k++) {
        const double *dir = m->thr_dir + 3 * k, *r = m->thr_pos + 3 * k;
        double *w = d->thr_w + 6 * k;
        w[0] = dir[0], w[1] = dir[1], w[2] = dir[2];
        w[3] = r[1] * dir[2] - r[2] * dir[1];
        w[4] = r[2] * dir[0] - r[0] * dir[2];
        w[5] = r[0] * dir[1] - r[1] * dir[0];
    }
}
