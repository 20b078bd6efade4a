/* Test driver of the plant core (tests/test_plant_core_c.py): reads a model and states from stdin,
 * prints every output of the core for each state, one "name v1 v2 ..." line each (%.17g), and the
 * statuses of the refused inputs. Built with -fsanitize=address,undefined and run under valgrind. */
#include <stdio.h>
#include <stdlib.h>

#include "plant.h"

static int read_ints(int *a, int count) {
    for (int k = 0; k < count; k++)
        if (scanf("%d", &a[k]) != 1) return 0;
    return 1;
}

static int read_reals(double *a, int count) {
    for (int k = 0; k < count; k++)
        if (scanf("%lf", &a[k]) != 1) return 0;
    return 1;
}

static void put(const char *name, int k, const double *a, int count) {
    printf("%s %d", name, k);
    for (int i = 0; i < count; i++) printf(" %.17g", a[i]);
    printf("\n");
}

int main(void) {
    /* the model's buffers */
    int n_ints, n_reals;
    if (scanf("%d", &n_ints) != 1 || n_ints < 2 || n_ints > 1000000) return 2;
    int *ints = malloc(sizeof(int) * (size_t)n_ints);
    if (!read_ints(ints, n_ints) || scanf("%d", &n_reals) != 1 || n_reals < 1 || n_reals > 100000000) return 2;
    double *reals = malloc(sizeof(double) * (size_t)n_reals);
    if (!read_reals(reals, n_reals)) return 2;
    uvms_plant_model m;
    if (uvms_plant_model_init(&m, ints, n_ints, reals, n_reals) != UVMS_OK) return 3;
    /* refused buffers: a size one short, a parent out of range */
    printf("status.short %d\n", (int)uvms_plant_model_init(&(uvms_plant_model){0}, ints, n_ints - 1, reals, n_reals));
    if (m.nb > 1) {
        const int saved = ints[2 + m.nb - 1];
        ints[2 + m.nb - 1] = m.nb;
        printf("status.parent %d\n", (int)uvms_plant_model_init(&(uvms_plant_model){0}, ints, n_ints, reals, n_reals));
        ints[2 + m.nb - 1] = saved;
    }
    /* the data block */
    uvms_plant_data d;
    double *buffer = malloc(sizeof(double) * uvms_plant_data_size(&m));
    uvms_plant_data_init(&m, &d, buffer);
    const int nb = m.nb, n = m.n, N = 6 + n, X = 13 + 2 * n, nu = m.m + n;
    double *x = malloc(sizeof(double) * (size_t)X), *u = malloc(sizeof(double) * (size_t)nu);
    double *zd = malloc(sizeof(double) * (size_t)N), *f_ext = malloc(sizeof(double) * (size_t)(6 * nb));
    double water[6], *out = malloc(sizeof(double) * (size_t)(N * (N + nu) + 12 * nb * N + 64 * nb));
    double *out2 = malloc(sizeof(double) * (size_t)(6 * nb * N + N * N));
    int states;
    if (scanf("%d", &states) != 1) return 2;
    for (int k = 0; k < states; k++) {
        /* a state: x, u, zeta_dot, f_ext, water */
        if (!read_reals(x, X) || !read_reals(u, nu) || !read_reals(zd, N) || !read_reals(f_ext, 6 * nb) ||
            !read_reals(water, 6))
            return 2;
        const double *xi = x, *zeta = x + 7 + n, *theta = x + 7;
        uvms_plant_mass_matrix(&m, &d, theta, out);
        put("mass_matrix", k, out, N * N);
        printf("status.fd %d %d\n", k, (int)uvms_plant_forward_dynamics(&m, &d, xi, zeta, u, NULL, out));
        put("forward_dynamics", k, out, N);
        uvms_plant_forward_dynamics(&m, &d, xi, zeta, u, water, out);
        put("forward_dynamics.current", k, out, N);
        uvms_plant_inverse_dynamics(&m, &d, xi, zeta, zd, NULL, NULL, out);
        put("inverse_dynamics", k, out, N);
        uvms_plant_inverse_dynamics(&m, &d, xi, zeta, zd, NULL, water, out);
        put("inverse_dynamics.current", k, out, N);
        uvms_plant_coriolis_forces(&m, &d, theta, zeta, out);
        put("coriolis_forces", k, out, N);
        uvms_plant_link_force_terms(&m, &d, xi, zeta, NULL, 1, 0, out);
        put("damping_forces", k, out, N);
        uvms_plant_link_force_terms(&m, &d, xi, zeta, water, 0, 1, out);
        put("restoring_forces.accelerating", k, out, N);
        uvms_plant_velocity_terms(&m, &d, theta, zeta, out, out2);
        put("coriolis_matrix", k, out, N * N);
        put("damping_matrix", k, out2, N * N);
        uvms_plant_configuration(&m, &d, xi, NULL, NULL, NULL, NULL, NULL, out, out + N);
        put("configuration_kernel.g", k, out, N);
        put("configuration_kernel.B", k, out + N, N * nu);
        uvms_plant_jacobians(&m, &d, theta, zeta + 6, out, out2);
        put("link_jacobians", k, out, 6 * nb * N);
        put("rbda.link_jacobians.Jd", k, out2, 6 * nb * N);
        uvms_plant_poses(&m, &d, xi, out, out + 9 * nb, out + 12 * nb, out + 16 * nb);
        put("link_poses.R", k, out, 9 * nb);
        put("link_poses.o", k, out + 9 * nb, 3 * nb);
        put("pose_signals.quat", k, out + 12 * nb, 4 * nb);
        put("pose_signals.cg", k, out + 16 * nb, 3);
        uvms_plant_momenta(&m, &d, xi, zeta, water, out, out + 6);
        put("momenta.rigid", k, out, 6);
        put("momentum.current", k, out + 6, 6);
        uvms_plant_rnea(&m, &d, theta, zeta, zd, f_ext, out);
        put("rbda.rnea", k, out, N);
        uvms_plant_aba(&m, &d, theta, zeta, u + m.m, f_ext, out);
        put("rbda.aba", k, out, N);
        printf("status.advance %d %d\n", k, (int)uvms_plant_advance(&m, &d, x, u, NULL, 0.01, 3, out));
        put("rk4_interval", k, out, X);
        /* the interval in a current and its acceleration, in place (x_out = x_in) */
        for (int i = 0; i < X; i++) out[i] = x[i];
        uvms_plant_advance(&m, &d, out, u, water, 0.01, 3, out);
        put("rk4_interval.current", k, out, X);
    }
    /* refused intervals */
    printf("status.dt %d\n", (int)uvms_plant_advance(&m, &d, x, u, NULL, 0.0, 3, out));
    printf("status.substeps %d\n", (int)uvms_plant_advance(&m, &d, x, u, NULL, 0.01, 0, out));
    free(ints), free(reals), free(buffer), free(x), free(u), free(zd), free(f_ext), free(out), free(out2);
    return 0;
}
