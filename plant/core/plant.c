/* The plant's whole evaluations: eq. (1a)-(1b) at a state in the water's frame, the matrices the
 * controller takes, the poses and momenta the plant publishes, and the RK4 interval.
 *
 * The water's frame (uvms.plant.dynamics): in a uniform current V_c (world) with acceleration a_c, the
 * recursions run on the velocities relative to the water, zeta_r = zeta - [R_0^T V_c; 0], with weight
 * and buoyancy under the apparent gravity g e_z - a_c, and
 *     zeta_dot = zeta_dot_r + [R_0^T a_c - omega x c; 0],   c = R_0^T V_c.
 */
#include <math.h>
#include <string.h>

#include "plant.h"
#include "spatial.h"

/* zeta_r = zeta - [c; 0], c = R_0^T V_c, R_0 of the state's quaternion (V_c NULL: still water). */
static void to_water_frame(const uvms_plant_model *m, const double *xi, const double *zeta, const double *V_c,
                           double *zeta_r, double *c, double *R0) {
    quat_to_rot(xi + 3, R0);
    memcpy(zeta_r, zeta, (size_t)(6 + m->n) * sizeof(double));
    if (!V_c) {
        c[0] = c[1] = c[2] = 0.0;
        return;
    }
    current_in_base(R0, V_c, c);
    for (int k = 0; k < 3; k++) zeta_r[k] -= c[k];
}

/* out = d/dt (R_0^T V_c) = R_0^T a_c - omega x c. */
static void current_rate(const double *R0, const double *omega, const double *c, const double *a_c, double *out) {
    const double zero[3] = {0.0, 0.0, 0.0};
    current_in_base(R0, a_c ? a_c : zero, out);
    out[0] -= omega[1] * c[2] - omega[2] * c[1];
    out[1] -= omega[2] * c[0] - omega[0] * c[2];
    out[2] -= omega[0] * c[1] - omega[1] * c[0];
}

/* The joint rotations, the apparent gravity, the link velocities relative to the water and the link forces. */
UVMS_INLINE void link_terms_cs(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta_r,
                          const double *tau_thr, const double *a_c, int have_cs) {
    if (have_cs) uvms_joint_rotations_cs(m, d);
    else uvms_joint_rotations(m, d, xi + 7);
    uvms_apparent_gravity(m, d, xi + 3, a_c);
    uvms_link_velocities(m, d, zeta_r);
    uvms_link_forces(m, d, tau_thr);
}

UVMS_INLINE void link_terms(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta_r,
                            const double *tau_thr, const double *a_c) {
    link_terms_cs(m, d, xi, zeta_r, tau_thr, a_c, 0);
}

UVMS_HOT uvms_status uvms_plant_forward_dynamics(const uvms_plant_model *m, uvms_plant_data *d, const double *xi,
                                        const double *zeta, const double *u, const double *water, double *zeta_dot) {
    double c[3], R0[9], rate[3];
    const double *a_c = water ? water + 3 : NULL;
    /* eq. (1b) by ABA on the velocities relative to the water */
    to_water_frame(m, xi, zeta, water, d->zeta_r, c, R0);
    link_terms(m, d, xi, d->zeta_r, u, a_c);
    const uvms_status st = uvms_aba(m, d, u + m->m, d->f, zeta_dot);
    if (st != UVMS_OK) return st;
    /* plus the current's rate in base coordinates */
    current_rate(R0, zeta + 3, c, a_c, rate);
    for (int k = 0; k < 3; k++) zeta_dot[k] += rate[k];
    return UVMS_OK;
}

void uvms_plant_inverse_dynamics(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                                 const double *zeta_dot, const double *tau_thr, const double *water, double *tau) {
    double c[3], R0[9], rate[3];
    const double *a_c = water ? water + 3 : NULL;
    const int N = 6 + m->n;
    /* the acceleration relative to the water */
    to_water_frame(m, xi, zeta, water, d->zeta_r, c, R0);
    current_rate(R0, zeta + 3, c, a_c, rate);
    memcpy(d->acc, zeta_dot, (size_t)N * sizeof(double));
    for (int k = 0; k < 3; k++) d->acc[k] -= rate[k];
    /* RNEA with the external link forces */
    link_terms(m, d, xi, d->zeta_r, tau_thr, a_c);
    uvms_rnea(m, d, d->acc, d->f, tau);
}

void uvms_plant_link_force_terms(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                                 const double *water, int damping, int restoring, double *out) {
    double c[3], R0[9];
    const int nb = m->nb, N = 6 + m->n;
    /* the link forces of the chosen kind alone */
    to_water_frame(m, xi, zeta, water, d->zeta_r, c, R0);
    uvms_joint_rotations(m, d, xi + 7);
    uvms_apparent_gravity(m, d, xi + 3, water ? water + 3 : NULL);
    if (!restoring) memset(d->gl, 0, (size_t)(3 * nb) * sizeof(double));
    uvms_link_velocities(m, d, d->zeta_r);
    if (!damping) memset(d->v, 0, (size_t)(6 * nb) * sizeof(double));
    uvms_link_forces(m, d, NULL);
    /* -sum_i J_i^T f_i: RNEA at rest */
    memset(d->v, 0, (size_t)(6 * nb) * sizeof(double));
    memset(d->vJ, 0, (size_t)(6 * nb) * sizeof(double));
    memset(d->acc, 0, (size_t)N * sizeof(double));
    uvms_rnea(m, d, d->acc, d->f, out);
}

void uvms_plant_coriolis_forces(const uvms_plant_model *m, uvms_plant_data *d, const double *theta,
                                const double *zeta, double *out) {
    /* RNEA at zero acceleration without external forces */
    uvms_joint_rotations(m, d, theta);
    uvms_link_velocities(m, d, zeta);
    memset(d->acc, 0, (size_t)(6 + m->n) * sizeof(double));
    uvms_rnea(m, d, d->acc, NULL, out);
}

void uvms_plant_rnea(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                     const double *zeta_dot, const double *f_ext, double *tau) {
    uvms_joint_rotations(m, d, theta);
    uvms_link_velocities(m, d, zeta);
    uvms_rnea(m, d, zeta_dot, f_ext, tau);
}

uvms_status uvms_plant_aba(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                           const double *tau_joint, const double *f_ext, double *zeta_dot) {
    uvms_joint_rotations(m, d, theta);
    uvms_link_velocities(m, d, zeta);
    return uvms_aba(m, d, tau_joint, f_ext, zeta_dot);
}

void uvms_plant_mass_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, double *M) {
    uvms_joint_rotations(m, d, theta);
    uvms_crba(m, d, M);
}

void uvms_plant_velocity_terms(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                               double *C, double *D) {
    /* J, J-dot, then C and D from them */
    uvms_joint_rotations(m, d, theta);
    uvms_link_jacobians(m, d, zeta + 6, d->J, C ? d->Jd : NULL);
    if (C) uvms_coriolis_matrix(m, d, d->J, d->Jd, zeta, C);
    if (D) uvms_damping_matrix(m, d, d->J, zeta, D);
}

void uvms_plant_jacobians(const uvms_plant_model *m, uvms_plant_data *d, const double *theta,
                          const double *theta_dot, double *J, double *Jd) {
    uvms_joint_rotations(m, d, theta);
    uvms_link_jacobians(m, d, theta_dot, J, Jd);
}

void uvms_plant_configuration(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, double *R, double *o,
                              double *J, double *M, double *p_cg, double *g, double *B) {
    const int nb = m->nb, n = m->n, N = 6 + n, nu = m->m + n;
    double *Rl = R ? R : d->R, *ol = o ? o : d->o, *Jl = J ? J : d->J;
    /* poses, Jacobians, M, the CG */
    uvms_joint_rotations(m, d, xi + 7);
    uvms_forward_kinematics(m, d, xi, xi + 3, Rl, ol);
    uvms_link_jacobians(m, d, NULL, Jl, NULL);
    if (M) uvms_crba(m, d, M);
    if (p_cg) uvms_centre_of_gravity(m, Rl, ol, p_cg);
    /* g(eta) = -sum_i J_i^T f_i of the restoring forces at rest (gravity g e_z via R_i) */
    if (g) {
        const double gw0 = -0.0, gw1 = -0.0, gw2 = m->gravity - 0.0;
        for (int i = 0; i < nb; i++)
            for (int k = 0; k < 3; k++)
                d->gl[3 * i + k] = Rl[9 * i + k] * gw0 + Rl[9 * i + 3 + k] * gw1 + Rl[9 * i + 6 + k] * gw2;
        memset(d->v, 0, (size_t)(6 * nb) * sizeof(double));
        uvms_link_forces(m, d, NULL);
        for (int c = 0; c < N; c++) g[c] = 0.0;
        for (int i = 0; i < nb; i++)
            for (int j = 0; j < 6; j++) {
                const double x = -d->f[6 * i + j];
                for (int c = 0; c < N; c++) g[c] += Jl[i * 6 * N + j * N + c] * x;
            }
    }
    /* B(theta) of eq. (3): J_link^T [d; r x d] per thruster, the identity for the joints */
    if (B) {
        for (int k = 0; k < N * nu; k++) B[k] = 0.0;
        for (int k = 0; k < m->m; k++) {
            const double *dir = m->thr_dir + 3 * k, *r = m->thr_pos + 3 * k;
            const double f[6] = {dir[0], dir[1], dir[2], r[1] * dir[2] - r[2] * dir[1], r[2] * dir[0] - r[0] * dir[2],
                                 r[0] * dir[1] - r[1] * dir[0]};
            const double *Jk = Jl + m->thr_link[k] * 6 * N;
            for (int c = 0; c < N; c++) d->acc[c] = 0.0;
            for (int j = 0; j < 6; j++)
                for (int c = 0; c < N; c++) d->acc[c] += Jk[j * N + c] * f[j];
            for (int c = 0; c < N; c++) B[c * nu + k] = d->acc[c];
        }
        for (int j = 0; j < n; j++) B[(6 + j) * nu + m->m + j] = 1.0;
    }
}

void uvms_plant_poses(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, double *R, double *o,
                      double *quat, double *cg) {
    double *Rl = R ? R : d->R, *ol = o ? o : d->o;
    uvms_joint_rotations(m, d, xi + 7);
    uvms_forward_kinematics(m, d, xi, xi + 3, Rl, ol);
    if (quat)
        for (int i = 0; i < m->nb; i++) uvms_rot_to_quat(Rl + 9 * i, quat + 4 * i);
    if (cg) uvms_centre_of_gravity(m, Rl, ol, cg);
}

/* h = sum_i 0_X*_i (I[i] v_i) (I = I_a - I_b per link if I_b is not NULL): at the base origin, base axes. */
static void base_momentum(const uvms_plant_model *m, uvms_plant_data *d, const double *I_a, const double *I_b,
                          double *h) {
    double *hl = d->fr, Id[36];
    for (int i = 0; i < m->nb; i++) {
        const double *Ii = I_a + 36 * i;
        if (I_b) {
            for (int k = 0; k < 36; k++) Id[k] = Ii[k] - I_b[36 * i + k];
            Ii = Id;
        }
        mat6v(Ii, d->v + 6 * i, hl + 6 * i);
    }
    /* children before parents, towards the base */
    for (int i = m->nb - 1; i > 0; i--) {
        double t[6];
        xforce_t(d->E + 9 * i, m->r_tree + 3 * i, hl + 6 * i, t);
        for (int k = 0; k < 6; k++) hl[6 * m->parent[i] + k] += t[k];
    }
    for (int k = 0; k < 6; k++) h[k] = hl[k];
}

/* A momentum at the base origin in base axes, about the CG (base coordinates r), in world axes. */
static void about_cg(const double *R0, const double *r, const double *hb, double *h) {
    const double *lin = hb;
    const double ang[3] = {hb[3] - (r[1] * lin[2] - r[2] * lin[1]), hb[4] - (r[2] * lin[0] - r[0] * lin[2]),
                           hb[5] - (r[0] * lin[1] - r[1] * lin[0])};
    for (int k = 0; k < 3; k++) {
        h[k] = R0[3 * k] * lin[0] + R0[3 * k + 1] * lin[1] + R0[3 * k + 2] * lin[2];
        h[3 + k] = R0[3 * k] * ang[0] + R0[3 * k + 1] * ang[1] + R0[3 * k + 2] * ang[2];
    }
}

void uvms_plant_momenta(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                        const double *V_c, double *h_rigid, double *h_fluid) {
    double hb[6], hf[6], cg[3], r[3], dp[3];
    const double *R0 = d->R;
    /* the rigid bodies' momentum at the base origin, eq. (16) */
    uvms_joint_rotations(m, d, xi + 7);
    uvms_forward_kinematics(m, d, xi, xi + 3, d->R, d->o);
    uvms_link_velocities(m, d, zeta);
    base_momentum(m, d, m->I_rb, NULL, hb);
    /* shifted to the CG (base coordinates r), world axes */
    uvms_centre_of_gravity(m, d->R, d->o, cg);
    for (int k = 0; k < 3; k++) dp[k] = cg[k] - xi[k];
    for (int k = 0; k < 3; k++) r[k] = R0[k] * dp[0] + R0[3 + k] * dp[1] + R0[6 + k] * dp[2];
    about_cg(R0, r, hb, h_rigid);
    if (!h_fluid) return;
    /* + the fluid's impulse, on the velocities relative to the water */
    memcpy(d->zeta_r, zeta, (size_t)(6 + m->n) * sizeof(double));
    if (V_c)
        for (int k = 0; k < 3; k++) d->zeta_r[k] -= R0[k] * V_c[0] + R0[3 + k] * V_c[1] + R0[6 + k] * V_c[2];
    uvms_link_velocities(m, d, d->zeta_r);
    base_momentum(m, d, m->I, m->I_rb, hf);
    for (int k = 0; k < 6; k++) hf[k] = hb[k] + hf[k];
    about_cg(R0, r, hf, h_fluid);
}

/* xdot = d/dt [p; q; theta; nu_r; theta_dot] at s into a piece of current: eq. (1a) with
 * p_dot = R_0 nu_r + V_c(s), and eq. (1b) in the water's frame. */
UVMS_INLINE uvms_status water_frame_derivative(const uvms_plant_model *m, uvms_plant_data *d, const double *x_r,
                                          const double *u, const double *water, double s, int have_cs, double *xdot) {
    const int n = m->n;
    const double *xi = x_r, *zr = x_r + 7 + n;
    /* eq. (1a): xi_dot = T(xi) zeta_r, without forming T */
    const double w = xi[3], x = xi[4], y = xi[5], z = xi[6];
    const double v0 = zr[0], v1 = zr[1], v2 = zr[2], o0 = zr[3], o1 = zr[4], o2 = zr[5];
    xdot[0] = (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2;
    xdot[1] = 2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2;
    xdot[2] = 2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2;
    xdot[3] = 0.5 * (-x * o0 - y * o1 - z * o2);
    xdot[4] = 0.5 * (w * o0 - z * o1 + y * o2);
    xdot[5] = 0.5 * (z * o0 + w * o1 - x * o2);
    xdot[6] = 0.5 * (-y * o0 + x * o1 + w * o2);
    for (int j = 0; j < n; j++) xdot[7 + j] = zr[6 + j];
    /* plus the water's own motion */
    if (water)
        for (int k = 0; k < 3; k++) xdot[k] += water[k] + water[3 + k] * s;
    /* eq. (1b) by ABA */
    link_terms_cs(m, d, xi, zr, u, water ? water + 3 : NULL, have_cs);
    return uvms_aba(m, d, u + m->m, d->f, xdot + 7 + n);
}

/* cos, sin of theta_0 + delta from those of theta_0 (cs0) by the angle-sum rule, with cos, sin delta by
 * their Taylor series to delta^10 (|delta| <= 0.1: truncation below 3e-19); theta = theta_0 + delta by
 * libm when the step is larger. Within 1e-15 of libm: the stages of one RK4 step call it 4 times less. */
UVMS_INLINE void stage_cos_sin(const double *cs0, double delta, double theta, double *out) {
    if (!(fabs(delta) <= 0.1)) {
        out[0] = cos(theta), out[1] = sin(theta);
        return;
    }
    const double d2 = delta * delta;
    const double sd =
        delta * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0) * (1.0 - d2 * (1.0 / 72.0)))));
    const double cd = 1.0 - d2 * (1.0 / 2.0) * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0) *
                                                (1.0 - d2 * (1.0 / 56.0) * (1.0 - d2 * (1.0 / 90.0)))));
    out[0] = cs0[0] * cd - cs0[1] * sd;
    out[1] = cs0[1] * cd + cs0[0] * sd;
}

UVMS_HOT uvms_status uvms_plant_advance(const uvms_plant_model *m, uvms_plant_data *d, const double *x_in, const double *u,
                               const double *water, double dt, int substeps, double *x_out) {
    const int n = m->n, X = 13 + 2 * n;
    double c[3], R0[9];
    if (substeps < 1 || !(dt > 0.0) || !isfinite(dt)) return UVMS_BAD_INPUT;
    /* the state relative to the water */
    double *xr = d->xr, *xs = d->xs, *k = d->k;
    memcpy(xr, x_in, (size_t)X * sizeof(double));
    to_water_frame(m, x_in, x_in + 7 + n, water, xr + 7 + n, c, R0);
    /* classical RK4: stages at s, s + h/2, s + h/2, s + h from xr + c h k_prev; quaternion renormalised */
    const double h = dt / substeps;
    for (int step = 0; step < substeps; step++) {
        const double s = step * h;
        for (int stage = 0; stage < 4; stage++) {
            const double cs = stage == 0 ? 0.0 : (stage < 3 ? 0.5 : 1.0);
            if (stage == 0) memcpy(xs, xr, (size_t)X * sizeof(double));
            else
                for (int j = 0; j < X; j++) xs[j] = xr[j] + cs * h * k[(stage - 1) * X + j];
            /* the joints' cos, sin: by libm at the first stage, then by the angle-sum rule from it */
            if (stage == 0) {
                for (int j = 0; j < n; j++) d->cs[2 * j + 2] = cos(xs[7 + j]), d->cs[2 * j + 3] = sin(xs[7 + j]);
                memcpy(d->cs0, d->cs, (size_t)(2 * m->nb) * sizeof(double));
            } else
                for (int j = 0; j < n; j++) stage_cos_sin(d->cs0 + 2 * j + 2, cs * h * k[(stage - 1) * X + 7 + j],
                                                           xs[7 + j], d->cs + 2 * j + 2);
            const uvms_status st = water_frame_derivative(m, d, xs, u, water, s + cs * h, 1, k + stage * X);
            if (st != UVMS_OK) return st;
        }
        for (int j = 0; j < X; j++) xr[j] += (h / 6.0) * (k[j] + 2.0 * k[X + j] + 2.0 * k[2 * X + j] + k[3 * X + j]);
        const double norm = sqrt(xr[3] * xr[3] + xr[4] * xr[4] + xr[5] * xr[5] + xr[6] * xr[6]);
        if (!(norm > 0.0) || !isfinite(norm)) return UVMS_NONFINITE;
        for (int j = 3; j < 7; j++) xr[j] /= norm;
    }
    /* back to absolute velocities, with the current at the end of the interval */
    quat_to_rot(xr + 3, R0);
    if (water)
        for (int j = 0; j < 3; j++) {
            const double V1 = water[j] + water[3 + j] * dt;
            for (int i = 0; i < 3; i++) xr[7 + n + i] += R0[3 * j + i] * V1;
        }
    for (int j = 0; j < X; j++)
        if (!isfinite(xr[j])) return UVMS_NONFINITE;
    memcpy(x_out, xr, (size_t)X * sizeof(double));
    return UVMS_OK;
}
