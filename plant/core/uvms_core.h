/* The compiled core of uvms-cosim: conventions shared by every kernel.
 *
 * Shape (MuJoCo's): a read-only model built once (by Python from the vehicle and scenario files, or by
 * an FMU from its resources), a data block that holds all state and scratch, and functions
 * fn(const model *m, data *d, ...) over flat row-major double arrays. No allocation inside a step.
 * Every kernel that can fail returns a uvms_status; none divides by zero.
 */
#ifndef UVMS_CORE_H
#define UVMS_CORE_H

#define UVMS_CORE_ABI 1 /* bumped whenever a struct layout or a signature changes */

typedef enum {
    UVMS_OK = 0,
    UVMS_SINGULAR = 1,  /* a matrix to factor or invert is singular or not positive definite */
    UVMS_BAD_INPUT = 2, /* a size, an index or a value out of range */
    UVMS_NONFINITE = 3  /* a result is NaN or infinite */
} uvms_status;

/* UVMS_CORE_ABI of the library, checked by every loader against its header. */
int uvms_core_abi(void);

#endif
