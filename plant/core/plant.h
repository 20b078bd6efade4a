/* The plant of uvms-cosim: the equations of motion (1a)-(1b) of the paper for a vehicle-manipulator
 * system, in C11 (issue #19).
 *
 *     M(theta) zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(eta) = B(theta) u      (1b)
 *
 * Conventions (as uvms.plant): motion vectors [v; w] (linear first), forces [f; n]; body 0 is the
 * floating base with body-fixed velocity nu, body i >= 1 hangs from parent[i] < i by revolute joint i
 * (coordinate theta[i-1], velocity index 5 + i); quaternions [w, x, y, z] rotate body to world (NED).
 * The link inertias are 6x6 generalised inertias at the link origin (rigid + added mass).
 * State x = [xi; zeta] = [p(3); q(4); theta(n); nu(6); theta_dot(n)] (13 + 2n), N = 6 + n, X = 13 + 2n.
 * Inputs u = [tau_thr(m); tau_joint(n)]. water = [V_c(3); a_c(3)] (world): a uniform current and its
 * acceleration; NULL is still water. All matrices are row-major; the link stacks are nb blocks.
 *
 * Shape (MuJoCo's): the model is read-only and points into the caller's ints/reals buffers (layout in
 * docs/core.md, "plant"); the data block holds every per-link quantity and all scratch, in one buffer
 * of uvms_plant_data_size() doubles the caller allocates. No function allocates.
 */
#ifndef UVMS_PLANT_H
#define UVMS_PLANT_H

#include <stddef.h>

#include "uvms_core.h"

/* ints[] = [nb, m, parent[0..nb), thr_link[0..m)] */
#define UVMS_PLANT_INTS(nb, m) (2 + (nb) + (m))
/* reals[] = [gravity, rho, E_tree 9nb, r_tree 3nb, axis 3nb, I 36nb, I_rb 36nb, mass nb, cg 3nb,
 *            volume nb, cb 3nb, D_lin 36nb, D_quad 6nb, r_d 3nb, thr_pos 3m, thr_dir 3m] */
#define UVMS_PLANT_REALS(nb, m) (2 + 140 * (nb) + 6 * (m))

typedef struct {
    int nb;               /* links, base included */
    int n;                /* joints, nb - 1 */
    int m;                /* thrusters */
    const int *parent;    /* (nb) parent[0] = -1, 0 <= parent[i] < i */
    const int *thr_link;  /* (m) link of each thruster */
    double gravity;       /* m/s^2, along +z (NED) */
    double rho;           /* fluid density, kg/m^3 */
    const double *E_tree; /* (nb,3,3) rotation parent axes -> joint axes at theta = 0 */
    const double *r_tree; /* (nb,3) joint origin in parent coordinates */
    const double *axis;   /* (nb,3) unit joint axis, child coordinates (row 0 unused) */
    const double *I;      /* (nb,6,6) generalised inertia at the link origin (rigid + added mass) */
    const double *I_rb;   /* (nb,6,6) its rigid-body part */
    const double *mass;   /* (nb) */
    const double *cg;     /* (nb,3) centre of gravity, link coordinates */
    const double *volume; /* (nb) displaced volume */
    const double *cb;     /* (nb,3) centre of buoyancy */
    const double *D_lin;  /* (nb,6,6) linear damping at r_d */
    const double *D_quad; /* (nb,6) quadratic damping at r_d */
    const double *r_d;    /* (nb,3) damping point */
    const double *thr_pos; /* (m,3) thruster position, link coordinates */
    const double *thr_dir; /* (m,3) unit thrust direction */
} uvms_plant_model;

typedef struct {
    double *E;        /* (nb,3,3) rotation block of i_X_parent(i) (uvms_joint_rotations) */
    double *gl;       /* (nb,3) apparent gravity g e_z - a_c in link coordinates */
    double *v;        /* (nb,6) link velocities (relative to the water in the dynamics) */
    double *vJ;       /* (nb,6) joint velocities S_i theta_dot_i */
    double *f;        /* (nb,6) external link forces (thrust, damping, restoring) */
    double *a;        /* (nb,6) link accelerations */
    double *fr;       /* (nb,6) RNEA link forces, momenta */
    double *c;        /* (nb,6) ABA: v_i x vJ_i */
    double *IA;       /* (nb,6,6) ABA articulated inertias, CRBA composite inertias (upper triangles) */
    double *pA;       /* (nb,6) ABA bias forces */
    double *U;        /* (nb,6) ABA IA_i S_i */
    double *Dd;       /* (nb) ABA 1 / (S_i^T U_i) */
    double *uu;       /* (nb) ABA tau_i - S_i^T pA_i */
    double *Ia;       /* (6,6) ABA: the base's Cholesky factor */
    double *R;        /* (nb,3,3) link rotations (world) */
    double *o;        /* (nb,3) link origins (world) */
    double *J;        /* (nb,6,N) body Jacobians */
    double *Jd;       /* (nb,6,N) their time derivatives */
    double *W;        /* (6,N) scratch of the N x N terms */
    double *W2;       /* (6,N) scratch of the N x N terms */
    double *flags;    /* (2,nb) 1 where D_lin is diagonal; 0 any E_tree, 1 E_tree = 1, 2 + k / 5 + k and axis +e_k / -e_k
                       * (uvms_plant_data_init) */
    double *cs;       /* (nb,2) cos, sin theta_i of the last uvms_joint_rotations */
    double *cs0;      /* (nb,2) those of an RK4 step's first stage */
    double *thr_w;    /* (m,6) unit wrench [d_k; r_k x d_k] of each thruster (uvms_plant_data_init) */
    double *rc;       /* (nb,4) restoring constants m - rho V, m c_g - rho V c_b (uvms_plant_data_init) */
    double *zeta_r;   /* (N) velocities relative to the water */
    double *acc;      /* (N) accelerations */
    double *xr;       /* (X) RK4 state relative to the water */
    double *xs;       /* (X) RK4 stage state */
    double *k;        /* (4,X) RK4 stage derivatives */
} uvms_plant_data;

/* ---- model and data ------------------------------------------------------------------------- */

/* Point m into ints/reals (no copy) after checking sizes and indices: UVMS_BAD_INPUT if wrong. */
uvms_status uvms_plant_model_init(uvms_plant_model *m, const int *ints, int n_ints, const double *reals,
                                  int n_reals);
/* Doubles of the data buffer of model m. */
size_t uvms_plant_data_size(const uvms_plant_model *m);
/* Point d into buffer (uvms_plant_data_size(m) doubles, zeroed here). */
void uvms_plant_data_init(const uvms_plant_model *m, uvms_plant_data *d, double *buffer);

/* ---- step ----------------------------------------------------------------------------------- */

/* x_out = x_in after dt under held u in the current water (V_c(s) = V_c + a_c s): `substeps` classical
 * RK4 steps of the state relative to the water, quaternion renormalised (eq. 1a-1b). x_out may be x_in.
 * UVMS_SINGULAR if an articulated inertia is singular, UVMS_NONFINITE if the state diverged. */
uvms_status uvms_plant_advance(const uvms_plant_model *m, uvms_plant_data *d, const double *x_in, const double *u,
                               const double *water, double dt, int substeps, double *x_out);

/* ---- whole evaluations (the Python API and the FMUs' outputs) ------------------------------- */

/* zeta_dot of eq. (1b) by ABA in the water's frame, + the current's rate. */
uvms_status uvms_plant_forward_dynamics(const uvms_plant_model *m, uvms_plant_data *d, const double *xi,
                                        const double *zeta, const double *u, const double *water, double *zeta_dot);
/* tau = M (zeta_dot - zeta_dot_c) + C(zeta_r) zeta_r + D zeta_r + g - B_thr tau_thr (RNEA); tau_thr NULL: 0. */
void uvms_plant_inverse_dynamics(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                                 const double *zeta_dot, const double *tau_thr, const double *water, double *tau);
/* -sum_i J_i^T f_i of the damping (on zeta_r) and/or the restoring link forces: D zeta_r, g(eta). */
void uvms_plant_link_force_terms(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                                 const double *water, int damping, int restoring, double *out);
/* C(theta, zeta) zeta by RNEA (still water). */
void uvms_plant_coriolis_forces(const uvms_plant_model *m, uvms_plant_data *d, const double *theta,
                                const double *zeta, double *out);
/* M(theta) (N x N) by CRBA. */
void uvms_plant_mass_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, double *M);
/* C(theta, zeta) and D(theta, zeta) (N x N each, still water; either may be NULL). */
void uvms_plant_velocity_terms(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                               double *C, double *D);
/* At xi: link poses R (nb,3,3), o (nb,3), body Jacobians J (nb,6,N), M, p_cg (3), g(eta) (N), B(theta)
 * (N x (m+n), eq. 3). Any output may be NULL. */
void uvms_plant_configuration(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, double *R, double *o,
                              double *J, double *M, double *p_cg, double *g, double *B);
/* Body Jacobians J (nb,6,N) and their rates Jd (nb,6,N) at theta, theta_dot (Jd may be NULL). */
void uvms_plant_jacobians(const uvms_plant_model *m, uvms_plant_data *d, const double *theta,
                          const double *theta_dot, double *J, double *Jd);
/* Link poses R, o and the links' quaternions quat (nb,4; w >= 0) and the CG (3); any may be NULL. */
void uvms_plant_poses(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, double *R, double *o,
                      double *quat, double *cg);
/* The rigid bodies' momentum and the total (with the fluid's impulse on the velocities relative to
 * V_c; V_c NULL: still water) about the CG, world axes, eq. (16); h_fluid may be NULL. */
void uvms_plant_momenta(const uvms_plant_model *m, uvms_plant_data *d, const double *xi, const double *zeta,
                        const double *V_c, double *h_rigid, double *h_fluid);

/* RNEA and ABA with their kinematics (joint rotations, link velocities of zeta) done first: tau for
 * zeta_dot, and zeta_dot for tau_joint, under link forces f_ext (nb,6; NULL: none), no current. */
void uvms_plant_rnea(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                     const double *zeta_dot, const double *f_ext, double *tau);
uvms_status uvms_plant_aba(const uvms_plant_model *m, uvms_plant_data *d, const double *theta, const double *zeta,
                           const double *tau_joint, const double *f_ext, double *zeta_dot);

/* ---- for bindings: one call, two arguments ----------------------------------------------------- */

enum {
    UVMS_PLANT_CALL_ADVANCE = 0,           /* a = {m, d, x_in, u, water, x_out, {dt, substeps}} */
    UVMS_PLANT_CALL_FORWARD_DYNAMICS = 1,  /* a = {m, d, xi, zeta, u, water, zeta_dot} */
    UVMS_PLANT_CALL_INVERSE_DYNAMICS = 2,  /* a = {m, d, xi, zeta, zeta_dot, tau_thr, water, tau} */
    UVMS_PLANT_CALL_MASS_MATRIX = 3,       /* a = {m, d, theta, M} */
    UVMS_PLANT_CALL_CONFIGURATION = 4,     /* a = {m, d, xi, R, o, J, M, p_cg, g, B} */
    UVMS_PLANT_CALL_VELOCITY_TERMS = 5,    /* a = {m, d, theta, zeta, C, D} */
    UVMS_PLANT_CALL_POSES = 6,             /* a = {m, d, xi, R, o, quat, cg} */
    UVMS_PLANT_CALL_MOMENTA = 7            /* a = {m, d, xi, zeta, V_c, h_rigid, h_fluid} */
};
/* Run evaluation op on the argument vector a (the arguments of the function named, in order; NULL
 * where that function allows it); returns its status (UVMS_OK for the void ones), UVMS_BAD_INPUT for
 * an unknown op. What a binding calls: a ctypes call costs per argument converted. */
int uvms_plant_call(int op, void *const *a);

/* ---- the algorithms (Featherstone, RBDA 2008), over the per-link quantities of d ------------- */

/* d->E[i]: rotation block of i_X_parent(i), Rot(axis_i, theta_i)^T E_tree_i (and d->cs). */
void uvms_joint_rotations(const uvms_plant_model *m, uvms_plant_data *d, const double *theta);
/* The same from the cosines and sines already in d->cs. */
void uvms_joint_rotations_cs(const uvms_plant_model *m, uvms_plant_data *d);
/* From d->E: link rotations R and origins o (world). */
void uvms_forward_kinematics(const uvms_plant_model *m, const uvms_plant_data *d, const double *p,
                             const double *quat, double *R, double *o);
/* From d->E: d->v, d->vJ of zeta = [nu; theta_dot]. */
void uvms_link_velocities(const uvms_plant_model *m, uvms_plant_data *d, const double *zeta);
/* From d->E: d->gl, the apparent gravity g e_z - a_c (a_c NULL: 0) in every link's coordinates. */
void uvms_apparent_gravity(const uvms_plant_model *m, uvms_plant_data *d, const double *quat, const double *a_c);
/* From d->gl, d->v: d->f, restoring + damping + thrust (tau_thr NULL: none) per link. */
void uvms_link_forces(const uvms_plant_model *m, uvms_plant_data *d, const double *tau_thr);
/* RNEA from d->E, d->v, d->vJ: tau = generalised force producing zeta_dot (f_ext NULL: none). */
void uvms_rnea(const uvms_plant_model *m, uvms_plant_data *d, const double *zeta_dot, const double *f_ext,
               double *tau);
/* CRBA from d->E: M (N x N). */
void uvms_crba(const uvms_plant_model *m, uvms_plant_data *d, double *M);
/* ABA from d->E, d->v, d->vJ: zeta_dot for joint torques tau_joint and link forces f_ext (NULL: none).
 * UVMS_SINGULAR when an articulated inertia is not positive definite, UVMS_NONFINITE when it is not finite. */
uvms_status uvms_aba(const uvms_plant_model *m, uvms_plant_data *d, const double *tau_joint, const double *f_ext,
                     double *zeta_dot);
/* From d->E: body Jacobians J (nb,6,N), and Jd (nb,6,N) for theta_dot when Jd is not NULL. */
void uvms_link_jacobians(const uvms_plant_model *m, const uvms_plant_data *d, const double *theta_dot, double *J,
                         double *Jd);
/* C = sum_i J_i^T (I_i Jd_i + fbar(I_i v_i) J_i), with M_dot - 2C skew. */
void uvms_coriolis_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *J, const double *Jd,
                          const double *zeta, double *C);
/* D = sum_i J_i^T T_d^T (D_lin + diag(D_quad |v_d|)) T_d J_i. */
void uvms_damping_matrix(const uvms_plant_model *m, uvms_plant_data *d, const double *J, const double *zeta,
                         double *D);
/* sum_i m_i (o_i + R_i c_i) / sum_i m_i. */
void uvms_centre_of_gravity(const uvms_plant_model *m, const double *R, const double *o, double *cg);
/* Rotation matrix -> quaternion (Shepperd), w >= 0. */
void uvms_rot_to_quat(const double *R, double *q);

#endif
