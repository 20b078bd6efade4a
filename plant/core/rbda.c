/* The recursive multibody algorithms (Featherstone, Rigid Body Dynamics Algorithms, 2008) over the
 * generalised link inertias (rigid + added mass, Schmidt-Didlaukies et al. 2018), giving eq. (1b):
 * rnea (inverse dynamics), crba (M), aba (forward dynamics), the C and D matrices. */
#include <math.h>
#include <string.h>

#include "plant.h"
#include "spatial.h"

/* Symmetric 6x6 matrices of the recursions (articulated and composite inertias) are kept by their upper
 * triangle alone: entry (a, b) is read at (min, max), and the lower triangle is never written. */
#define SYM(M, a, b) ((a) <= (b) ? (M)[6 * (a) + (b)] : (M)[6 * (b) + (a)])

/* A' = E^T A E, B' = E^T B E, C' = E^T C E (A' full, C' its upper triangle) of a symmetric 6x6
 * I = [[A, B], [B^T, C]] (upper triangle), for any rotation E. */
UVMS_INLINE void xinertia_rotate(const double *restrict E, const double *restrict I, double *restrict A1,
                                 double *restrict B1, double *restrict C1) {
    double AE[9], BE[9], CE[9];
    /* A E, B E, C E */
    UVMS_UNROLL
    for (int k = 0; k < 3; k++)
        UVMS_UNROLL
        for (int b = 0; b < 3; b++) {
            const double e0 = E[b], e1 = E[3 + b], e2 = E[6 + b];
            AE[3 * k + b] = SYM(I, k, 0) * e0 + SYM(I, k, 1) * e1 + SYM(I, k, 2) * e2;
            BE[3 * k + b] = I[6 * k + 3] * e0 + I[6 * k + 4] * e1 + I[6 * k + 5] * e2;
            CE[3 * k + b] = SYM(I, 3 + k, 3) * e0 + SYM(I, 3 + k, 4) * e1 + SYM(I, 3 + k, 5) * e2;
        }
    /* A', B', C' (A', C' upper triangles) */
    UVMS_UNROLL
    for (int a = 0; a < 3; a++) {
        const double e0 = E[a], e1 = E[3 + a], e2 = E[6 + a];
        UVMS_UNROLL
        for (int b = 0; b < 3; b++) {
            B1[3 * a + b] = e0 * BE[b] + e1 * BE[3 + b] + e2 * BE[6 + b];
            if (b >= a) {
                A1[3 * a + b] = e0 * AE[b] + e1 * AE[3 + b] + e2 * AE[6 + b];
                C1[3 * a + b] = e0 * CE[b] + e1 * CE[3 + b] + e2 * CE[6 + b];
            }
        }
    }
    UVMS_UNROLL
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < a; b++) A1[3 * a + b] = A1[3 * b + a];
}

/* The same for E = Rot(e_k, theta)^T (E_tree = 1, a coordinate axis: c, s of +-theta): M' = Rot M Rot^T
 * mixes rows and columns i, j = k + 1, k + 2 alone, 24 products per block instead of 54. */
UVMS_INLINE void rotate_plane(const double *restrict M, int i, int j, int k, double c, double s,
                              double *restrict out) {
    double P[9];
    /* P = Rot M */
    UVMS_UNROLL
    for (int b = 0; b < 3; b++) {
        P[3 * i + b] = c * M[3 * i + b] - s * M[3 * j + b];
        P[3 * j + b] = s * M[3 * i + b] + c * M[3 * j + b];
        P[3 * k + b] = M[3 * k + b];
    }
    /* out = P Rot^T */
    UVMS_UNROLL
    for (int a = 0; a < 3; a++) {
        out[3 * a + i] = c * P[3 * a + i] - s * P[3 * a + j];
        out[3 * a + j] = s * P[3 * a + i] + c * P[3 * a + j];
        out[3 * a + k] = P[3 * a + k];
    }
}

UVMS_INLINE void xinertia_rotate_axis(int i, int j, int k, double c, double s, const double *restrict I,
                                      double *restrict A1, double *restrict B1, double *restrict C1) {
    double A[9], B[9], C[9];
    UVMS_UNROLL
    for (int a = 0; a < 3; a++)
        UVMS_UNROLL
        for (int b = 0; b < 3; b++)
            A[3 * a + b] = SYM(I, a, b), B[3 * a + b] = I[6 * a + 3 + b], C[3 * a + b] = SYM(I, 3 + a, 3 + b);
    rotate_plane(A, i, j, k, c, s, A1);
    rotate_plane(B, i, j, k, c, s, B1);
    rotate_plane(C, i, j, k, c, s, C1);
}

/* out += T(r)^T [[A', B'], [B'^T, C']] T(r) (upper triangle), T(r) = [[1, -r^], [0, 1]]: with W = B' - A' r^,
 * [[A', W], [W^T, C' + r^ W - B'^T r^]]. */
UVMS_INLINE void xinertia_translate_add(double *restrict out, const double *restrict r, const double *restrict A1,
                                        const double *restrict B1, const double *restrict C1) {
    /* W = B' - A' r^ (kept in AE), the off-diagonal block and A' */
    const double rx = r[0], ry = r[1], rz = r[2];
    double Wm[9];
    UVMS_UNROLL
    for (int a = 0; a < 3; a++) {
        const double a0 = A1[3 * a], a1 = A1[3 * a + 1], a2 = A1[3 * a + 2];
        const double W0 = B1[3 * a] - (a1 * rz - a2 * ry);
        const double W1 = B1[3 * a + 1] - (a2 * rx - a0 * rz);
        const double W2 = B1[3 * a + 2] - (a0 * ry - a1 * rx);
        Wm[3 * a] = W0, Wm[3 * a + 1] = W1, Wm[3 * a + 2] = W2;
        out[6 * a + 3] += W0;
        out[6 * a + 4] += W1;
        out[6 * a + 5] += W2;
        UVMS_UNROLL
        for (int b = a; b < 3; b++) out[6 * a + b] += A1[3 * a + b];
    }
    /* C' + r^ W - B'^T r^ (symmetric) */
    UVMS_UNROLL
    for (int b = 0; b < 3; b++) {
        const double w0 = Wm[b], w1 = Wm[3 + b], w2 = Wm[6 + b];
        const double rw[3] = {ry * w2 - rz * w1, rz * w0 - rx * w2, rx * w1 - ry * w0};
        for (int a = 0; a <= b; a++) {
            const double b0 = B1[a], b1 = B1[3 + a], b2 = B1[6 + a];
            const double bxr = b == 0 ? b1 * rz - b2 * ry : (b == 1 ? b2 * rx - b0 * rz : b0 * ry - b1 * rx);
            out[6 * (3 + a) + 3 + b] += C1[3 * a + b] + rw[a] - bxr;
        }
    }
}


/* out += X_i^T I X_i (upper triangles) for a symmetric 6x6 I and X_i = (E_i, r_i), by blocks; the rotation
 * by planes when joint i turns about a coordinate axis with E_tree = 1 (d->flags). */
UVMS_INLINE void xinertia_t_add(const uvms_plant_model *m, const uvms_plant_data *d, int link,
                                double *restrict out, const double *restrict I) {
    double A1[9], B1[9], C1[9];
    const int kind = (int)d->flags[m->nb + link];
    const double c = d->cs[2 * link], s = d->cs[2 * link + 1];
    switch (kind) {
    case 2: xinertia_rotate_axis(1, 2, 0, c, s, I, A1, B1, C1); break;
    case 3: xinertia_rotate_axis(2, 0, 1, c, s, I, A1, B1, C1); break;
    case 4: xinertia_rotate_axis(0, 1, 2, c, s, I, A1, B1, C1); break;
    case 5: xinertia_rotate_axis(1, 2, 0, c, -s, I, A1, B1, C1); break;
    case 6: xinertia_rotate_axis(2, 0, 1, c, -s, I, A1, B1, C1); break;
    case 7: xinertia_rotate_axis(0, 1, 2, c, -s, I, A1, B1, C1); break;
    default: xinertia_rotate(d->E + 9 * link, I, A1, B1, C1);
    }
    xinertia_translate_add(out, m->r_tree + 3 * link, A1, B1, C1);
}

/* U = I S for a joint axis S = [0; axis] of a symmetric 6x6 I (upper triangle); for a joint about +-e_k
 * (d->flags) the column 3 + k of I, signed: the same numbers without the products by 0 and 1. */
UVMS_INLINE void inertia_column(const double *restrict I, int col, double sg, double *restrict U) {
    UVMS_UNROLL
    for (int q = 0; q < 6; q++) U[q] = sg * SYM(I, q, col);
}

UVMS_INLINE void inertia_times_axis(const double *restrict I, double kind, const double *restrict s,
                                    double *restrict U) {
    switch ((int)kind) {
    case 2: inertia_column(I, 3, 1.0, U); return;
    case 3: inertia_column(I, 4, 1.0, U); return;
    case 4: inertia_column(I, 5, 1.0, U); return;
    case 5: inertia_column(I, 3, -1.0, U); return;
    case 6: inertia_column(I, 4, -1.0, U); return;
    case 7: inertia_column(I, 5, -1.0, U); return;
    default:
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) U[k] = SYM(I, k, 3) * s[0] + SYM(I, k, 4) * s[1] + SYM(I, k, 5) * s[2];
    }
}

/* Solve A x = b for a symmetric positive-definite 6x6 A (its upper triangle) by Cholesky into L (6x6). */
UVMS_INLINE uvms_status spd_solve6(const double *restrict A, const double *restrict b, double *restrict L,
                                   double *restrict x) {
    double inv[6];
    /* A = L L^T (inv: the reciprocals of L's diagonal, one division per column) */
    UVMS_UNROLL
    for (int j = 0; j < 6; j++) {
        double s = A[6 * j + j];
        for (int k = 0; k < j; k++) s -= L[6 * j + k] * L[6 * j + k];
        if (!isfinite(s)) return UVMS_NONFINITE;
        if (!(s > 0.0)) return UVMS_SINGULAR;
        L[6 * j + j] = sqrt(s);
        inv[j] = 1.0 / L[6 * j + j];
        UVMS_UNROLL
        for (int i = j + 1; i < 6; i++) {
            s = A[6 * j + i];
            for (int k = 0; k < j; k++) s -= L[6 * i + k] * L[6 * j + k];
            L[6 * i + j] = s * inv[j];
        }
    }
    /* L y = b, then L^T x = y */
    UVMS_UNROLL
    for (int i = 0; i < 6; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++) s -= L[6 * i + k] * x[k];
        x[i] = s * inv[i];
    }
    for (int i = 5; i >= 0; i--) {
        double s = x[i];
        UVMS_UNROLL
        for (int k = i + 1; k < 6; k++) s -= L[6 * k + i] * x[k];
        x[i] = s * inv[i];
    }
    return UVMS_OK;
}

UVMS_HOT void uvms_rnea(const uvms_plant_model *m, uvms_plant_data *d, const double *zeta_dot, const double *f_ext,
               double *tau) {
    const int nb = m->nb;
    double *a = d->a, *f = d->fr;
    /* pass 1, base to tips: a_i = X_i a_p + S_i qdd_i + v_i x vJ_i; f_i = I a_i + v_i x* I v_i - f_ext_i */
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) a[k] = zeta_dot[k];
    for (int i = 0; i < nb; i++) {
        double *ai = a + 6 * i, *fi = f + 6 * i;
        const double *vi = d->v + 6 * i;
        if (i > 0) {
            double t[6], cv[6];
            xmotion(d->E + 9 * i, m->r_tree + 3 * i, a + 6 * m->parent[i], t);
            crm6_joint(vi, d->vJ + 6 * i, cv);
            const double qdd = zeta_dot[5 + i];
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) ai[k] = t[k] + cv[k];
            UVMS_UNROLL
            for (int k = 0; k < 3; k++) ai[3 + k] = ai[3 + k] + m->axis[3 * i + k] * qdd;
        }
        double Ia[6], Iv[6], vIv[6];
        mat6v(m->I + 36 * i, ai, Ia);
        mat6v(m->I + 36 * i, vi, Iv);
        crf6(vi, Iv, vIv);
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) fi[k] = (Ia[k] + vIv[k]) - (f_ext ? f_ext[6 * i + k] : 0.0);
    }
    /* pass 2, tips to base: tau_i = S_i^T f_i, f_p += X_i^T f_i */
    for (int i = nb - 1; i > 0; i--) {
        const double *fi = f + 6 * i, *s = m->axis + 3 * i;
        double t[6];
        tau[5 + i] = s[0] * fi[3] + s[1] * fi[4] + s[2] * fi[5];
        xforce_t(d->E + 9 * i, m->r_tree + 3 * i, fi, t);
        double *fp = f + 6 * m->parent[i];
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) fp[k] += t[k];
    }
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) tau[k] = f[k];
}

UVMS_HOT void uvms_crba(const uvms_plant_model *m, uvms_plant_data *d, double *M) {
    const int nb = m->nb, N = 6 + m->n;
    double *IC = d->IA;
    /* composite inertias, tips to base: I^c_p += X_i^T I^c_i X_i (upper triangles) */
    memcpy(IC, m->I, sizeof(double) * 36 * (size_t)nb);
    for (int i = nb - 1; i > 0; i--)
        xinertia_t_add(m, d, i, IC + 36 * m->parent[i], IC + 36 * i);
    /* M_b = I^c_0 */
    for (int k = 0; k < N * N; k++) M[k] = 0.0;
    UVMS_UNROLL
    for (int r = 0; r < 6; r++)
        UVMS_UNROLL
        for (int c = 0; c < 6; c++) M[r * N + c] = SYM(IC, r, c);
    /* F = I^c_i S_i carried up the path: M_ij = S_j^T F, M_bm column = F in base coordinates */
    for (int i = 1; i < nb; i++) {
        const double *s = m->axis + 3 * i, *Ic = IC + 36 * i;
        double F[6], G[6];
        inertia_times_axis(Ic, d->flags[nb + i], s, F);
        M[(5 + i) * N + 5 + i] = s[0] * F[3] + s[1] * F[4] + s[2] * F[5];
        int j = i;
        while (j > 0) {
            xforce_t(d->E + 9 * j, m->r_tree + 3 * j, F, G);
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) F[k] = G[k];
            j = m->parent[j];
            if (j > 0) {
                const double *sj = m->axis + 3 * j;
                M[(5 + i) * N + 5 + j] = sj[0] * F[3] + sj[1] * F[4] + sj[2] * F[5];
                M[(5 + j) * N + 5 + i] = M[(5 + i) * N + 5 + j];
            }
        }
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) M[k * N + 5 + i] = F[k], M[(5 + i) * N + k] = F[k];
    }
}

UVMS_HOT uvms_status uvms_aba(const uvms_plant_model *m, uvms_plant_data *d, const double *tau_joint, const double *f_ext,
                     double *zeta_dot) {
    const int nb = m->nb;
    double *restrict c = d->c, *restrict IA = d->IA, *restrict pA = d->pA, *restrict U = d->U, *restrict D = d->Dd;
    double *restrict u = d->uu, *restrict a = d->a;
    const double *restrict I = m->I, *restrict v = d->v, *restrict vJ = d->vJ, *restrict axis = m->axis;
    const double *restrict E = d->E, *restrict r_tree = m->r_tree;
    const int *restrict parent = m->parent;
    /* pass 1: c_i = v_i x vJ_i, pA_i = v_i x* I_i v_i - f_ext_i, IA_i = I_i */
    memcpy(IA, I, sizeof(double) * 36 * (size_t)nb);
    for (int i = 0; i < nb; i++) {
        double Iv[6];
        crm6_joint(v + 6 * i, vJ + 6 * i, c + 6 * i);
        mat6v(I + 36 * i, v + 6 * i, Iv);
        crf6(v + 6 * i, Iv, pA + 6 * i);
        if (f_ext)
            UVMS_UNROLL
            for (int k = 0; k < 6; k++) pA[6 * i + k] -= f_ext[6 * i + k];
    }
    /* pass 2, tips to base: U_i = IA_i S_i, D_i = S_i^T U_i, u_i = tau_i - S_i^T pA_i, articulated inertias */
    for (int i = nb - 1; i > 0; i--) {
        const double s0 = axis[3 * i], s1 = axis[3 * i + 1], s2 = axis[3 * i + 2];
        const double *restrict IAi = IA + 36 * i, *restrict pAi = pA + 6 * i, *restrict ci = c + 6 * i;
        double *restrict Ui = U + 6 * i;
        inertia_times_axis(IAi, d->flags[nb + i], axis + 3 * i, Ui);
        const double Di = s0 * Ui[3] + s1 * Ui[4] + s2 * Ui[5];
        u[i] = tau_joint[i - 1] - (s0 * pAi[3] + s1 * pAi[4] + s2 * pAi[5]);
        if (!isfinite(Di)) return UVMS_NONFINITE;
        if (!(Di > 0.0)) return UVMS_SINGULAR;
        const double inv_d = 1.0 / Di, ud = u[i] * inv_d;
        D[i] = inv_d;
        /* Ia = IA_i - U_i U_i^T / D_i (upper triangle), pa = pA_i + Ia c_i + U_i u_i / D_i */
        double Ia[36], pa[6], t[6];
        UVMS_UNROLL
        for (int q = 0; q < 6; q++) {
            const double Uq = Ui[q] * inv_d;
            UVMS_UNROLL
            for (int k = q; k < 6; k++) Ia[6 * q + k] = IAi[6 * q + k] - Uq * Ui[k];
        }
        UVMS_UNROLL
        for (int q = 0; q < 6; q++)
            pa[q] = (pAi[q] + (SYM(Ia, q, 0) * ci[0] + SYM(Ia, q, 1) * ci[1] + SYM(Ia, q, 2) * ci[2] +
                               SYM(Ia, q, 3) * ci[3] + SYM(Ia, q, 4) * ci[4] + SYM(Ia, q, 5) * ci[5])) + Ui[q] * ud;
        /* IA_p += X_i^T Ia X_i, pA_p += X_i^T pa */
        const int p = parent[i];
        xinertia_t_add(m, d, i, IA + 36 * p, Ia);
        xforce_t(E + 9 * i, r_tree + 3 * i, pa, t);
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) pA[6 * p + k] += t[k];
    }
    /* pass 3, base to tips: IA_0 a_0 = -pA_0 (IA_0 by its upper triangle) */
    double b0[6];
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) b0[k] = -pA[k];
    const uvms_status st = spd_solve6(IA, b0, d->Ia, a);
    if (st != UVMS_OK) return st;
    UVMS_UNROLL
    for (int k = 0; k < 6; k++) zeta_dot[k] = a[k];
    /* qdd_i = (u_i - U_i^T a'_i) / D_i, a'_i = X_i a_p + c_i, a_i = a'_i + S_i qdd_i */
    for (int i = 1; i < nb; i++) {
        double ai[6];
        const double *restrict Ui = U + 6 * i, *restrict ci = c + 6 * i;
        xmotion(E + 9 * i, r_tree + 3 * i, a + 6 * parent[i], ai);
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) ai[k] += ci[k];
        const double qdd = (u[i] - (Ui[0] * ai[0] + Ui[1] * ai[1] + Ui[2] * ai[2] + Ui[3] * ai[3] + Ui[4] * ai[4] +
                                    Ui[5] * ai[5])) * D[i];
        double *restrict an = a + 6 * i;
        UVMS_UNROLL
        for (int k = 0; k < 3; k++) an[k] = ai[k], an[3 + k] = ai[3 + k] + axis[3 * i + k] * qdd;
        zeta_dot[5 + i] = qdd;
    }
    return UVMS_OK;
}

void uvms_coriolis_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *J, const double *Jd,
                          const double *zeta, double *C) {
    const int nb = m->nb, N = 6 + m->n, S = 6 * N;
    double *W = d->W;
    for (int k = 0; k < N * N; k++) C[k] = 0.0;
    for (int i = 0; i < nb; i++) {
        const double *Ji = J + i * S, *Jdi = Jd + i * S, *Ii = m->I + 36 * i;
        double v[6], h[6], Fb[36];
        /* v_i = J_i zeta, h = I_i v_i, Fb = fbar(h) = [[0, -f^], [-f^, -n^]] */
        UVMS_UNROLL
        for (int r = 0; r < 6; r++) {
            double s = 0.0;
            for (int c = 0; c < N; c++) s += Ji[r * N + c] * zeta[c];
            v[r] = s;
        }
        mat6v(Ii, v, h);
        UVMS_UNROLL
        for (int k = 0; k < 36; k++) Fb[k] = 0.0;
        Fb[4] = h[2], Fb[5] = -h[1], Fb[9] = -h[2], Fb[11] = h[0], Fb[15] = h[1], Fb[16] = -h[0];
        Fb[19] = h[2], Fb[20] = -h[1], Fb[24] = -h[2], Fb[26] = h[0], Fb[30] = h[1], Fb[31] = -h[0];
        Fb[22] = h[5], Fb[23] = -h[4], Fb[27] = -h[5], Fb[29] = h[3], Fb[33] = h[4], Fb[34] = -h[3];
        /* W = I_i Jd_i + fbar(I_i v_i) J_i */
        UVMS_UNROLL
        for (int r = 0; r < 6; r++)
            for (int c = 0; c < N; c++) {
                double acc = 0.0;
                UVMS_UNROLL
                for (int k = 0; k < 6; k++) acc += Ii[6 * r + k] * Jdi[k * N + c] + Fb[6 * r + k] * Ji[k * N + c];
                W[r * N + c] = acc;
            }
        /* C += J_i^T W */
        for (int r = 0; r < N; r++)
            for (int c = 0; c < N; c++) {
                double acc = 0.0;
                UVMS_UNROLL
                for (int k = 0; k < 6; k++) acc += Ji[k * N + r] * W[k * N + c];
                C[r * N + c] += acc;
            }
    }
}

void uvms_damping_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *J, const double *zeta,
                         double *D) {
    const int nb = m->nb, N = 6 + m->n, S = 6 * N;
    double *TJ = d->W, *DTJ = d->W2;
    for (int k = 0; k < N * N; k++) D[k] = 0.0;
    for (int i = 0; i < nb; i++) {
        const double *Ji = J + i * S, *r = m->r_d + 3 * i, *Dl = m->D_lin + 36 * i, *Dq = m->D_quad + 6 * i;
        double vd[6];
        /* T_d J_i: the damping point's velocity rows v + w x r_d */
        for (int c = 0; c < N; c++) {
            const double w0 = Ji[3 * N + c], w1 = Ji[4 * N + c], w2 = Ji[5 * N + c];
            TJ[c] = Ji[c] + w1 * r[2] - w2 * r[1];
            TJ[N + c] = Ji[N + c] + w2 * r[0] - w0 * r[2];
            TJ[2 * N + c] = Ji[2 * N + c] + w0 * r[1] - w1 * r[0];
            TJ[3 * N + c] = w0, TJ[4 * N + c] = w1, TJ[5 * N + c] = w2;
        }
        UVMS_UNROLL
        for (int k = 0; k < 6; k++) {
            double s = 0.0;
            for (int c = 0; c < N; c++) s += TJ[k * N + c] * zeta[c];
            vd[k] = s;
        }
        /* (D_lin + diag(D_quad |v_d|)) T_d J_i */
        UVMS_UNROLL
        for (int k = 0; k < 6; k++)
            for (int c = 0; c < N; c++) {
                double acc = Dq[k] * fabs(vd[k]) * TJ[k * N + c];
                UVMS_UNROLL
                for (int l = 0; l < 6; l++) acc += Dl[6 * k + l] * TJ[l * N + c];
                DTJ[k * N + c] = acc;
            }
        /* D += (T_d J_i)^T (...) */
        for (int a = 0; a < N; a++)
            for (int c = 0; c < N; c++) {
                double acc = 0.0;
                UVMS_UNROLL
                for (int k = 0; k < 6; k++) acc += TJ[k * N + a] * DTJ[k * N + c];
                D[a * N + c] += acc;
            }
    }
}
