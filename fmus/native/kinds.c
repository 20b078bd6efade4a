/* The FMU kinds this binary holds: one binary per platform for all three FMUs of a build, the kind named
 * by resources/uvms_model.txt. */
#include <string.h>

#include "model.h"

extern const model_kind uvms_plant_kind, uvms_controller_kind, uvms_reference_kind;

static const model_kind *const KINDS[] = {&uvms_plant_kind, &uvms_controller_kind, &uvms_reference_kind};

const model_kind *model_kind_find(const char *name) {
    for (size_t i = 0; name && i < sizeof KINDS / sizeof KINDS[0]; i++)
        if (strcmp(KINDS[i]->name, name) == 0) return KINDS[i];
    return NULL;
}
