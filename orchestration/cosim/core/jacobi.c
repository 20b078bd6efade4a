/* The master's Jacobi step: the FMI calls of every component through their addresses (jacobi.h). */
#include "jacobi.h"

#include <stddef.h>

/* fmi2GetReal, fmi2SetReal, fmiGetReal, fmiSetReal */
typedef int (*fmi_values)(void *component, const unsigned int vr[], size_t n, double values[]);
/* fmi2DoStep (noSetFMUStatePriorToCurrentPoint: an int) and fmiDoStep (newStep: a char) */
typedef int (*fmi2_do_step)(void *component, double t, double h, int flag);
typedef int (*fmi1_do_step)(void *component, double t, double h, char flag);

/* a get or set of one row's block */
static int values(int64_t function, const int64_t *row, int vr, int n, int buf) {
    return ((fmi_values)(uintptr_t)function)((void *)(uintptr_t)row[UVMS_JACOBI_HANDLE],
                                             (const unsigned int *)(uintptr_t)row[vr], (size_t)row[n],
                                             (double *)(uintptr_t)row[buf]);
}

/* a doStep of one row, with noSetFMUStatePriorToCurrentPoint / newStep true */
static int step(const int64_t *row, double t, double h) {
    void *c = (void *)(uintptr_t)row[UVMS_JACOBI_HANDLE];
    if (row[UVMS_JACOBI_FMI1]) return ((fmi1_do_step)(uintptr_t)row[UVMS_JACOBI_STEP])(c, t, h, 1);
    return ((fmi2_do_step)(uintptr_t)row[UVMS_JACOBI_STEP])(c, t, h, 1);
}

static int failed(int status) { return status != 0 && status != 1; }

int uvms_jacobi_calls(const int64_t *table, int rows, double t, double h, int64_t *where) {
    /* set and step every component */
    for (int i = 0; i < rows; i++) {
        const int64_t *row = table + (ptrdiff_t)UVMS_JACOBI_COLUMNS * i;
        int status;
        if (row[UVMS_JACOBI_SET]) {
            where[UVMS_JACOBI_CALL] = 4 * i + 0;
            status = values(row[UVMS_JACOBI_SET], row, UVMS_JACOBI_SET_VR, UVMS_JACOBI_SET_N, UVMS_JACOBI_SET_BUF);
            if (failed(status)) return where[UVMS_JACOBI_STATUS] = status, 4 * i + 0;
        }
        where[UVMS_JACOBI_CALL] = 4 * i + 1;
        status = step(row, t, h);
        if (failed(status)) return where[UVMS_JACOBI_STATUS] = status, 4 * i + 1;
    }
    /* get every component's outputs */
    for (int i = 0; i < rows; i++) {
        const int64_t *row = table + (ptrdiff_t)UVMS_JACOBI_COLUMNS * i;
        if (!row[UVMS_JACOBI_GET]) continue;
        where[UVMS_JACOBI_CALL] = 4 * i + 2;
        int status = values(row[UVMS_JACOBI_GET], row, UVMS_JACOBI_GET_VR, UVMS_JACOBI_GET_N, UVMS_JACOBI_GET_BUF);
        if (failed(status)) return where[UVMS_JACOBI_STATUS] = status, 4 * i + 2;
    }
    return -1;
}
