/* The plant's entry points for bindings (uvms.plant.binding, ctypes): uvms_plant_call(op, args) runs
 * the evaluation `op` on an argument vector the binding prepared once (the model, the data block and
 * its staging arrays), so that a call from Python converts two arguments instead of up to ten.
 * Each case forwards to the function of plant.h named in its comment, the arguments in its order. */
#include "plant.h"

int uvms_plant_call(int op, void *const *a) {
    const uvms_plant_model *m = a[0];
    uvms_plant_data *d = a[1];
    switch (op) {
    case UVMS_PLANT_CALL_ADVANCE: { /* uvms_plant_advance; a[6] = {dt, substeps} */
        const double *step = a[6];
        return uvms_plant_advance(m, d, a[2], a[3], a[4], step[0], (int)step[1], a[5]);
    }
    case UVMS_PLANT_CALL_FORWARD_DYNAMICS: /* uvms_plant_forward_dynamics */
        return uvms_plant_forward_dynamics(m, d, a[2], a[3], a[4], a[5], a[6]);
    case UVMS_PLANT_CALL_INVERSE_DYNAMICS: /* uvms_plant_inverse_dynamics */
        uvms_plant_inverse_dynamics(m, d, a[2], a[3], a[4], a[5], a[6], a[7]);
        return UVMS_OK;
    case UVMS_PLANT_CALL_MASS_MATRIX: /* uvms_plant_mass_matrix */
        uvms_plant_mass_matrix(m, d, a[2], a[3]);
        return UVMS_OK;
    case UVMS_PLANT_CALL_CONFIGURATION: /* uvms_plant_configuration */
        uvms_plant_configuration(m, d, a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9]);
        return UVMS_OK;
    case UVMS_PLANT_CALL_VELOCITY_TERMS: /* uvms_plant_velocity_terms */
        uvms_plant_velocity_terms(m, d, a[2], a[3], a[4], a[5]);
        return UVMS_OK;
    case UVMS_PLANT_CALL_POSES: /* uvms_plant_poses */
        uvms_plant_poses(m, d, a[2], a[3], a[4], a[5], a[6]);
        return UVMS_OK;
    case UVMS_PLANT_CALL_MOMENTA: /* uvms_plant_momenta */
        uvms_plant_momenta(m, d, a[2], a[3], a[4], a[5], a[6]);
        return UVMS_OK;
    default:
        return UVMS_BAD_INPUT;
    }
}
