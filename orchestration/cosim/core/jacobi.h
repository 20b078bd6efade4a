/* The FMI calls of the master's Jacobi step in one call (orchestration/cosim/batch.py): for every
 * component its fmi2SetReal of the inputs and its fmi2DoStep, then for every component its
 * fmi2GetReal of the outputs, through the functions' addresses that the Python master took from the
 * FMUs' binaries. The moves between the components' buffers, the checks of the outputs and every
 * message stay in Python.
 *
 * The table has one row of UVMS_JACOBI_COLUMNS int64 per component (0: no such call):
 *   set function, instance, set value references, set count, set buffer, doStep function,
 *   get function, get value references, get count, get buffer, FMI 1.0 (1: doStep's flag is a char).
 * where[UVMS_JACOBI_CALL] is the call being made (4 row + which: 0 set, 1 step, 2 get), written before
 * each call (the watchdog reads it while an FMU computes); where[UVMS_JACOBI_STATUS] a failed status.
 */
#ifndef UVMS_JACOBI_H
#define UVMS_JACOBI_H

#include <stdint.h>

enum {
    UVMS_JACOBI_SET, UVMS_JACOBI_HANDLE, UVMS_JACOBI_SET_VR, UVMS_JACOBI_SET_N, UVMS_JACOBI_SET_BUF,
    UVMS_JACOBI_STEP, UVMS_JACOBI_GET, UVMS_JACOBI_GET_VR, UVMS_JACOBI_GET_N, UVMS_JACOBI_GET_BUF,
    UVMS_JACOBI_FMI1, UVMS_JACOBI_COLUMNS
};
enum { UVMS_JACOBI_CALL, UVMS_JACOBI_STATUS };

/* Sets and steps every component from t by h, then gets every component's outputs. -1 if every status
 * was OK or Warning (0 or 1), else the call that returned another (its status in where[STATUS]); the
 * calls after it are not made. */
int uvms_jacobi_calls(const int64_t *table, int rows, double t, double h, int64_t *where);

#endif
