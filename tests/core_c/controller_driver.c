/* A C driver of the compiled controller, for the memory-safety test (tests/test_controller_core_c.py):
 * reads a model (ints, reals) and states from a text file, runs uvms_controller_update on each over a
 * data block of exactly uvms_controller_data_size doubles from calloc, and writes the statuses and the
 * outputs (%.17g). Usage: controller_driver IN OUT. */
#include <stdio.h>
#include <stdlib.h>

#include "controller.h"

int main(int argc, char **argv) {
    if (argc != 3) return 2;
    FILE *in = fopen(argv[1], "r"), *out = fopen(argv[2], "w");
    if (!in || !out) return 2;
    /* the model's buffers, allocated to their exact sizes */
    int n_ints, n_reals, K;
    if (fscanf(in, "%d", &n_ints) != 1) return 3;
    int *ints = malloc(sizeof(int) * (size_t)n_ints);
    for (int k = 0; k < n_ints; k++)
        if (fscanf(in, "%d", ints + k) != 1) return 3;
    if (fscanf(in, "%d", &n_reals) != 1) return 3;
    double *reals = malloc(sizeof(double) * (size_t)n_reals);
    for (int k = 0; k < n_reals; k++)
        if (fscanf(in, "%lf", reals + k) != 1) return 3;
    uvms_controller_model m;
    uvms_status st = uvms_controller_model_init(&m, ints, n_ints, reals, n_reals);
    fprintf(out, "%d\n", (int)st);
    if (st != UVMS_OK) return 0;
    /* the data block */
    double *buffer = calloc(uvms_controller_data_size(&m), sizeof(double));
    uvms_controller_data d;
    uvms_controller_data_init(&m, &d, buffer);
    /* each state: xi, zeta, refs (contiguous in the data), one update, its outputs */
    size_t n_in = (size_t)(7 + m.n + m.N + m.values + 2 * m.rows);
    size_t n_out = (size_t)(2 * m.n_u + m.N + 2 * m.rows);
    if (fscanf(in, "%d", &K) != 1) return 3;
    for (int k = 0; k < K; k++) {
        for (size_t j = 0; j < n_in; j++)
            if (fscanf(in, "%lf", d.xi + j) != 1) return 3;
        st = uvms_controller_update(&m, &d);
        fprintf(out, "%d", (int)st);
        for (size_t j = 0; j < n_out; j++) fprintf(out, " %.17g", d.u[j]);
        fprintf(out, "\n");
    }
    free(buffer), free(reals), free(ints);
    fclose(in), fclose(out);
    return 0;
}
