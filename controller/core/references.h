/* The task references x_d(t), x_d_dot(t), x_d_ddot(t) of a scenario (paper Section 3.1), all tasks in
 * one call, stacked as the controller takes them: [x_d of every task; x_d_dot^aug of every task;
 * x_d_ddot^aug of every task].
 *
 * Model (read-only, built by uvms.controller.references from the scenario; docs/core.md "references"):
 *   ints  = [n_tasks, n_nodes, n_scratch,
 *            per task  UVMS_REF_TASK_INTS: position node, orientation node (-1: none; not both), cg_momentum (0/1),
 *            per node  UVMS_REF_NODE_INTS: kind, d, count, reals offset, children offset (into the
 *                      children list), scratch offset,
 *            the children of the sums (node indices, each greater than its sum's)]
 *   reals = per node, at its offset:
 *            HOLD        x[d]
 *            MIN_JERK    t[count], p[count][d]                  (rest-to-rest quintics, Flash & Hogan)
 *            QUINTIC     t[count], p[count][d]                  (C2 Hermite, central-difference velocities)
 *            PERIODIC    center[d], amplitude[d], omega[d], phase[d], start, stop (inf: none), ramp
 *            SUM         (none: count children)
 *            ORIENTATION t[count], q[count][4], phi[count-1][3]  (slerp with a min-jerk profile; d = 3)
 * A vector node gives d values and d rates; an orientation node a unit quaternion (scalar first) and
 * world-frame angular velocity and acceleration. A cg-momentum task's rates are padded with
 * h_rot_d = 0 (Section 4). Data: n_scratch doubles (each node's slot of x, xd, xdd).
 */
#ifndef UVMS_REFERENCES_H
#define UVMS_REFERENCES_H

#include <stddef.h>

#include "uvms_core.h"

#define UVMS_REF_HEADER_INTS 3
#define UVMS_REF_TASK_INTS 3
#define UVMS_REF_NODE_INTS 6

typedef enum {
    UVMS_REF_HOLD = 0,
    UVMS_REF_MIN_JERK = 1,
    UVMS_REF_QUINTIC = 2,
    UVMS_REF_PERIODIC = 3,
    UVMS_REF_SUM = 4,
    UVMS_REF_ORIENTATION = 5
} uvms_ref_kind;

typedef struct {
    int n_tasks, n_nodes, n_scratch;
    int n_values, n_rates; /* sizes of the stacked x_d and of x_d_dot^aug (= of x_d_ddot^aug) */
    const int *task;       /* n_tasks x UVMS_REF_TASK_INTS */
    const int *node;       /* n_nodes x UVMS_REF_NODE_INTS */
    const int *children;
    const double *reals;
} uvms_references_model;

typedef struct {
    double *scratch; /* n_scratch */
} uvms_references_data;

/* sizeof(uvms_references_model) and sizeof(uvms_references_data), for callers that allocate them. */
size_t uvms_references_sizeof_model(void);
size_t uvms_references_sizeof_data(void);

/* Checks the buffers (sizes, kinds, offsets, strictly increasing times, finite values) and points m
 * into them; UVMS_BAD_INPUT if anything is out of range. */
uvms_status uvms_references_model_init(uvms_references_model *m, const int *ints, int n_ints, const double *reals,
                                       int n_reals);
size_t uvms_references_data_size(const uvms_references_model *m);
void uvms_references_data_init(const uvms_references_model *m, uvms_references_data *d, double *buffer);

/* out[n_values + 2 n_rates] = the stacked references of every task at time t. */
uvms_status uvms_references_eval(const uvms_references_model *m, uvms_references_data *d, double t, double *out);

#endif
