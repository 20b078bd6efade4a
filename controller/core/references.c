/* The task references (paper Section 3.1): min-jerk, quintic, periodic, held and summed vector
 * trajectories and min-jerk slerps of orientations, evaluated for every task in one call.
 * The operations, in their order, are those of the equations as uvms.controller.references documents
 * them (so that the figures equal its recorded ones to the last bit: tests/test_references_core.py). */
#include "references.h"

#include <math.h>

/* node record fields */
enum { N_KIND, N_D, N_COUNT, N_REALS, N_CHILDREN, N_SCRATCH };

size_t uvms_references_sizeof_model(void) { return sizeof(uvms_references_model); }
size_t uvms_references_sizeof_data(void) { return sizeof(uvms_references_data); }

//------------------------------ model ------------------------------

/* doubles a node's parameters take in reals (-1: a bad kind or count) */
static long node_reals(int kind, long d, long count) {
    switch (kind) {
    case UVMS_REF_HOLD: return d;
    case UVMS_REF_MIN_JERK:
    case UVMS_REF_QUINTIC: return count + count * d;
    case UVMS_REF_PERIODIC: return 4 * d + 3;
    case UVMS_REF_SUM: return 0;
    case UVMS_REF_ORIENTATION: return count + 4 * count + 3 * (count - 1);
    default: return -1;
    }
}

/* doubles of a node's output slot: x, xd, xdd */
static long node_slot(int kind, long d) { return kind == UVMS_REF_ORIENTATION ? 4 + 2 * d : 3 * d; }

/* the times t[0..count) finite and strictly increasing */
static int increasing(const double *t, int count) {
    for (int k = 0; k < count; k++)
        if (!isfinite(t[k]) || (k > 0 && !(t[k] > t[k - 1]))) return 0;
    return 1;
}

static int all_finite(const double *x, long n) {
    for (long k = 0; k < n; k++)
        if (!isfinite(x[k])) return 0;
    return 1;
}

/* one node's record against the buffers */
static int node_ok(const uvms_references_model *m, int i, int n_ints, int children_base, int n_reals) {
    const int *nd = m->node + UVMS_REF_NODE_INTS * i;
    int kind = nd[N_KIND], d = nd[N_D], count = nd[N_COUNT];
    long size = node_reals(kind, d, count);
    if (size < 0 || d < 1 || d > 1 << 20 || count < 0 || count > 1 << 24) return 0;
    if (kind == UVMS_REF_ORIENTATION && d != 3) return 0;
    if (kind != UVMS_REF_SUM && kind != UVMS_REF_PERIODIC && kind != UVMS_REF_HOLD && count < 1) return 0;
    if (nd[N_REALS] < 0 || (long)nd[N_REALS] + size > n_reals) return 0;
    if (nd[N_SCRATCH] < 0 || (long)nd[N_SCRATCH] + node_slot(kind, d) > m->n_scratch) return 0;
    const double *r = m->reals + nd[N_REALS];
    switch (kind) {
    case UVMS_REF_HOLD: return all_finite(r, d);
    case UVMS_REF_MIN_JERK:
    case UVMS_REF_QUINTIC: return increasing(r, count) && all_finite(r + count, (long)count * d);
    case UVMS_REF_PERIODIC:
        return all_finite(r, 4L * d) && isfinite(r[4 * d]) && !isnan(r[4 * d + 1]) && r[4 * d + 1] > r[4 * d] &&
               isfinite(r[4 * d + 2]) && r[4 * d + 2] >= 0.0;
    case UVMS_REF_ORIENTATION: return increasing(r, count) && all_finite(r + count, 7L * count - 3);
    default: break;
    }
    /* a sum: at least one child, each later in the node list (no cycle) and of its dimension */
    if (count < 1 || nd[N_CHILDREN] < 0 || (long)children_base + nd[N_CHILDREN] + count > n_ints) return 0;
    for (int c = 0; c < count; c++) {
        int child = m->children[nd[N_CHILDREN] + c];
        if (child <= i || child >= m->n_nodes) return 0;
        const int *cn = m->node + UVMS_REF_NODE_INTS * child;
        if (cn[N_KIND] == UVMS_REF_ORIENTATION || cn[N_D] != d) return 0;
    }
    return 1;
}

uvms_status uvms_references_model_init(uvms_references_model *m, const int *ints, int n_ints, const double *reals,
                                       int n_reals) {
    /* header and record counts */
    if (!m || !ints || n_ints < UVMS_REF_HEADER_INTS || n_reals < 0 || (n_reals > 0 && !reals))
        return UVMS_BAD_INPUT;
    m->n_tasks = ints[0], m->n_nodes = ints[1], m->n_scratch = ints[2];
    if (m->n_tasks < 0 || m->n_nodes < 0 || m->n_scratch < 0 || m->n_tasks > 1 << 20 || m->n_nodes > 1 << 20)
        return UVMS_BAD_INPUT;
    long children_base = UVMS_REF_HEADER_INTS + (long)UVMS_REF_TASK_INTS * m->n_tasks +
                         (long)UVMS_REF_NODE_INTS * m->n_nodes;
    if (children_base > n_ints) return UVMS_BAD_INPUT;
    m->task = ints + UVMS_REF_HEADER_INTS;
    m->node = m->task + UVMS_REF_TASK_INTS * m->n_tasks;
    m->children = ints + children_base;
    m->reals = reals;
    /* every node */
    for (int i = 0; i < m->n_nodes; i++)
        if (!node_ok(m, i, n_ints, (int)children_base, n_reals)) return UVMS_BAD_INPUT;
    /* every task: a vector position node, an orientation node or none; the stacked sizes */
    m->n_values = m->n_rates = 0;
    for (int k = 0; k < m->n_tasks; k++) {
        const int *tk = m->task + UVMS_REF_TASK_INTS * k;
        if (tk[0] < -1 || tk[0] >= m->n_nodes || (tk[0] == -1 && tk[1] == -1) ||
            (tk[0] >= 0 && m->node[UVMS_REF_NODE_INTS * tk[0] + N_KIND] == UVMS_REF_ORIENTATION))
            return UVMS_BAD_INPUT;
        if (tk[1] != -1 && (tk[1] < 0 || tk[1] >= m->n_nodes ||
                            m->node[UVMS_REF_NODE_INTS * tk[1] + N_KIND] != UVMS_REF_ORIENTATION))
            return UVMS_BAD_INPUT;
        if ((tk[2] != 0 && tk[2] != 1) || (tk[2] == 1 && tk[1] != -1)) return UVMS_BAD_INPUT;
        int d = tk[0] >= 0 ? m->node[UVMS_REF_NODE_INTS * tk[0] + N_D] : 0;
        m->n_values += d + (tk[1] != -1 ? 4 : 0);
        m->n_rates += d + (tk[1] != -1 || tk[2] ? 3 : 0);
    }
    return UVMS_OK;
}

size_t uvms_references_data_size(const uvms_references_model *m) { return (size_t)m->n_scratch; }

void uvms_references_data_init(const uvms_references_model *m, uvms_references_data *d, double *buffer) {
    (void)m;
    d->scratch = buffer;
}

//------------------------------ profiles ------------------------------

/* s, s', s'' of 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1], clamped outside (Flash & Hogan) */
static void min_jerk_profile(double tau, double *s, double *sd, double *sdd) {
    if (tau <= 0.0) {
        *s = *sd = *sdd = 0.0;
        return;
    }
    if (tau >= 1.0) {
        *s = 1.0, *sd = *sdd = 0.0;
        return;
    }
    double t2 = pow(tau, 2), t3 = pow(tau, 3), t4 = pow(tau, 4), t5 = pow(tau, 5);
    *s = 10 * t3 - 15 * t4 + 6 * t5;
    *sd = 30 * t2 - 60 * t3 + 30 * t4;
    *sdd = 60 * tau - 180 * t2 + 120 * t3;
}

/* segment k of [t_k, t_k+1) holding t (Python's bisect_right, NaN included), clamped to 0..count-2 */
static int segment(const double *times, int count, double t) {
    int lo = 0, hi = count;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (t < times[mid]) hi = mid;
        else lo = mid + 1;
    }
    int k = lo - 1;
    return k < 0 ? 0 : k < count - 2 ? k : count - 2;
}

/* a point of the waypoints at rest */
static void at_rest(const double *p, int d, double *x, double *xd, double *xdd) {
    for (int i = 0; i < d; i++) x[i] = p[i], xd[i] = 0.0, xdd[i] = 0.0;
}

//------------------------------ vector trajectories ------------------------------

/* rest-to-rest min-jerk segments between waypoints */
static void min_jerk(const double *r, int d, int count, double t, double *x, double *xd, double *xdd) {
    const double *times = r, *P = r + count;
    if (t <= times[0] || count == 1) return at_rest(P, d, x, xd, xdd);
    if (t >= times[count - 1]) return at_rest(P + (count - 1) * d, d, x, xd, xdd);
    int k = segment(times, count, t);
    double t0 = times[k], T = times[k + 1] - times[k], T2 = pow(T, 2), s, sd, sdd;
    min_jerk_profile((t - t0) / T, &s, &sd, &sdd);
    double a = sd / T, b = sdd / T2;
    for (int i = 0; i < d; i++) {
        double p = P[k * d + i], dp = P[(k + 1) * d + i] - P[k * d + i];
        x[i] = p + s * dp, xd[i] = a * dp, xdd[i] = b * dp;
    }
}

/* central-difference velocity at waypoint k (zero at the ends) */
static double waypoint_velocity(const double *times, const double *P, int d, int count, int k, int i) {
    if (k == 0 || k == count - 1) return 0.0;
    return (P[(k + 1) * d + i] - P[(k - 1) * d + i]) / (times[k + 1] - times[k - 1]);
}

/* piecewise quintic Hermite through the waypoints, zero acceleration at each (C2) */
static void quintic(const double *r, int d, int count, double t, double *x, double *xd, double *xdd) {
    const double *times = r, *P = r + count;
    if (t <= times[0] || count == 1) return at_rest(P, d, x, xd, xdd);
    if (t >= times[count - 1]) return at_rest(P + (count - 1) * d, d, x, xd, xdd);
    int k = segment(times, count, t);
    double t0 = times[k], T = times[k + 1] - times[k], T2 = pow(T, 2);
    double u = (t - t0) / T, u2 = pow(u, 2), u3 = pow(u, 3), u4 = pow(u, 4), u5 = pow(u, 5);
    /* the basis and its first two derivatives */
    double h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5, h1 = u - 6 * u3 + 8 * u4 - 3 * u5;
    double h2 = -4 * u3 + 7 * u4 - 3 * u5, h3 = 10 * u3 - 15 * u4 + 6 * u5;
    double d0 = -30 * u2 + 60 * u3 - 30 * u4, d1 = 1 - 18 * u2 + 32 * u3 - 15 * u4;
    double d2 = -12 * u2 + 28 * u3 - 15 * u4, d3 = 30 * u2 - 60 * u3 + 30 * u4;
    double a0 = -60 * u + 180 * u2 - 120 * u3, a1 = -36 * u + 96 * u2 - 60 * u3;
    double a2 = -24 * u + 84 * u2 - 60 * u3, a3 = 60 * u - 180 * u2 + 120 * u3;
    for (int i = 0; i < d; i++) {
        double p0 = P[k * d + i], p1 = P[(k + 1) * d + i];
        double v0 = waypoint_velocity(times, P, d, count, k, i) * T;
        double v1 = waypoint_velocity(times, P, d, count, k + 1, i) * T;
        x[i] = h0 * p0 + h1 * v0 + h2 * v1 + h3 * p1;
        xd[i] = (d0 * p0 + d1 * v0 + d2 * v1 + d3 * p1) / T;
        xdd[i] = (a0 * p0 + a1 * v0 + a2 * v1 + a3 * p1) / T2;
    }
}

/* center + a(t) amplitude sin(omega (t - start) + phase), a(t) ramped by min-jerk profiles, frozen
 * outside [start, stop] */
static void periodic(const double *r, int d, double t, double *x, double *xd, double *xdd) {
    const double *center = r, *amplitude = r + d, *omega = r + 2 * d, *phase = r + 3 * d;
    double start = r[4 * d], stop = r[4 * d + 1], ramp = r[4 * d + 2];
    double tt = start > t ? start : t;
    tt = stop < tt ? stop : tt;
    /* the envelope a, a', a'' at tt */
    double a = 1.0, ad = 0.0, add = 0.0;
    if (ramp > 0) {
        double a1, d1, dd1, a2 = 1.0, d2 = 0.0, dd2 = 0.0;
        min_jerk_profile((tt - start) / ramp, &a1, &d1, &dd1);
        if (isfinite(stop)) min_jerk_profile((stop - tt) / ramp, &a2, &d2, &dd2);
        d1 = d1 / ramp, dd1 = dd1 / pow(ramp, 2), d2 = -d2 / ramp, dd2 = dd2 / pow(ramp, 2);
        a = a1 * a2, ad = d1 * a2 + a1 * d2, add = dd1 * a2 + 2 * d1 * d2 + a1 * dd2;
    }
    int moving = tt == t;
    if (!moving) ad = add = 0.0;
    double dt = tt - start, ad2 = 2 * ad;
    /* each coordinate's sinusoid */
    for (int i = 0; i < d; i++) {
        double A = amplitude[i], w = omega[i], arg = w * dt + phase[i];
        double sn = sin(arg), cs = cos(arg), wt = moving ? w : 0.0;
        x[i] = center[i] + a * A * sn;
        xd[i] = A * (ad * sn + a * wt * cs);
        xdd[i] = A * (add * sn + ad2 * wt * cs - a * (wt * wt) * sn);
    }
}

static void vector(const uvms_references_model *m, uvms_references_data *dd, int i, double t, double *x, double *xd,
                   double *xdd);

/* the sum of the children, in order */
static void sum(const uvms_references_model *m, uvms_references_data *dd, const int *nd, double t, double *x,
                double *xd, double *xdd) {
    const int *child = m->children + nd[N_CHILDREN];
    int d = nd[N_D];
    vector(m, dd, child[0], t, x, xd, xdd);
    for (int c = 1; c < nd[N_COUNT]; c++) {
        double *slot = dd->scratch + m->node[UVMS_REF_NODE_INTS * child[c] + N_SCRATCH];
        vector(m, dd, child[c], t, slot, slot + d, slot + 2 * d);
        for (int j = 0; j < d; j++) x[j] = x[j] + slot[j], xd[j] = xd[j] + slot[d + j], xdd[j] = xdd[j] + slot[2 * d + j];
    }
}

/* vector node i at t */
static void vector(const uvms_references_model *m, uvms_references_data *dd, int i, double t, double *x, double *xd,
                   double *xdd) {
    const int *nd = m->node + UVMS_REF_NODE_INTS * i;
    const double *r = m->reals + nd[N_REALS];
    switch (nd[N_KIND]) {
    case UVMS_REF_HOLD: return at_rest(r, nd[N_D], x, xd, xdd);
    case UVMS_REF_MIN_JERK: return min_jerk(r, nd[N_D], nd[N_COUNT], t, x, xd, xdd);
    case UVMS_REF_QUINTIC: return quintic(r, nd[N_D], nd[N_COUNT], t, x, xd, xdd);
    case UVMS_REF_PERIODIC: return periodic(r, nd[N_D], t, x, xd, xdd);
    default: return sum(m, dd, nd, t, x, xd, xdd);
    }
}

//------------------------------ orientation ------------------------------

/* q(t) = q_k (x) exp(s(tau) phi_k), omega = R s' phi_k / T, omega_dot = R s'' phi_k / T^2 (world frame) */
static void orientation(const double *r, int count, double t, double *q, double *w, double *wd) {
    const double *times = r, *Q = r + count, *Phi = r + 5 * count;
    int k = -1;
    if (t <= times[0] || count == 1) k = 0;
    else if (t >= times[count - 1]) k = count - 1;
    if (k >= 0) {
        for (int i = 0; i < 4; i++) q[i] = Q[4 * k + i];
        for (int i = 0; i < 3; i++) w[i] = wd[i] = 0.0;
        return;
    }
    k = segment(times, count, t);
    double t0 = times[k], T = times[k + 1] - times[k], T2 = pow(T, 2), s, sd, sdd;
    double qw = Q[4 * k], qx = Q[4 * k + 1], qy = Q[4 * k + 2], qz = Q[4 * k + 3];
    double p0 = Phi[3 * k], p1 = Phi[3 * k + 1], p2 = Phi[3 * k + 2];
    min_jerk_profile((t - t0) / T, &s, &sd, &sdd);
    /* exp(s phi) */
    double v0 = s * p0, v1 = s * p1, v2 = s * p2, ew, ex, ey, ez;
    double ang = sqrt(v0 * v0 + v1 * v1 + v2 * v2);
    if (ang < 1e-12) {
        double n = sqrt(1 + 0.25 * ang * ang);
        ew = 1.0 / n, ex = 0.5 * v0 / n, ey = 0.5 * v1 / n, ez = 0.5 * v2 / n;
    } else {
        double sa = sin(ang / 2);
        ew = cos(ang / 2), ex = sa * v0 / ang, ey = sa * v1 / ang, ez = sa * v2 / ang;
    }
    /* q = q_k (x) exp(s phi) and its rotation matrix */
    double qa = qw * ew - qx * ex - qy * ey - qz * ez;
    double qb = qw * ex + qx * ew + qy * ez - qz * ey;
    double qc = qw * ey - qx * ez + qy * ew + qz * ex;
    double qd = qw * ez + qx * ey - qy * ex + qz * ew;
    double R[9] = {1 - 2 * (qc * qc + qd * qd), 2 * (qb * qc - qa * qd), 2 * (qb * qd + qa * qc),
                   2 * (qb * qc + qa * qd), 1 - 2 * (qb * qb + qd * qd), 2 * (qc * qd - qa * qb),
                   2 * (qb * qd - qa * qc), 2 * (qc * qd + qa * qb), 1 - 2 * (qb * qb + qc * qc)};
    q[0] = qa, q[1] = qb, q[2] = qc, q[3] = qd;
    /* the constant axis' rates in the world frame */
    double a = sd / T, b = sdd / T2;
    double r0 = a * p0, r1 = a * p1, r2 = a * p2, c0 = b * p0, c1 = b * p1, c2 = b * p2;
    for (int i = 0; i < 3; i++) {
        w[i] = R[3 * i] * r0 + R[3 * i + 1] * r1 + R[3 * i + 2] * r2;
        wd[i] = R[3 * i] * c0 + R[3 * i + 1] * c1 + R[3 * i + 2] * c2;
    }
}

//------------------------------ every task ------------------------------

uvms_status uvms_references_eval(const uvms_references_model *m, uvms_references_data *d, double t, double *out) {
    double *x = out, *xd = out + m->n_values, *xdd = out + m->n_values + m->n_rates;
    /* each task's block of x_d, x_d_dot^aug and x_d_ddot^aug */
    for (int k = 0; k < m->n_tasks; k++) {
        const int *tk = m->task + UVMS_REF_TASK_INTS * k;
        if (tk[0] >= 0) {
            int n = m->node[UVMS_REF_NODE_INTS * tk[0] + N_D];
            vector(m, d, tk[0], t, x, xd, xdd);
            x += n, xd += n, xdd += n;
        }
        if (tk[1] >= 0) {
            const int *nd = m->node + UVMS_REF_NODE_INTS * tk[1];
            orientation(m->reals + nd[N_REALS], nd[N_COUNT], t, x, xd, xdd);
            x += 4, xd += 3, xdd += 3;
        } else if (tk[2]) { /* h_rot_d = 0 (Section 4) */
            for (int i = 0; i < 3; i++) xd[i] = xdd[i] = 0.0;
            xd += 3, xdd += 3;
        }
    }
    return UVMS_OK;
}
