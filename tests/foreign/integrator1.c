/* integrator1: a hand-written FMI 1.0 co-simulation (stand-alone) FMU, x' = u.
 *
 * Test fixture of tests/foreign_fmus.py. FMI 1.0 requires every function to be exported with the
 * model identifier as prefix: integrator1_fmiDoStep, integrator1_fmiGetReal, ...
 *
 *   vr 0  x_start  parameter (causality internal), start 1   settable before fmiInitializeSlave only
 *   vr 1  u        input, start 0                             settable at any time
 *   vr 2  x        output                                     the state; x = x_start at fmiInitializeSlave
 *
 * fmiDoStep(t, h) integrates exactly for an input held constant over the step: x <- x + h * u.
 * It refuses h <= 0 and a t that is not the FMU's own time (tStart of fmiInitializeSlave, then the
 * previous communication point) with fmiError and a message through the logger. */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi1Functions.h"

#define MODEL_IDENTIFIER integrator1
#define GUID "{2f0d7a54-6b1e-4c3a-9e77-0b5d1c9a4e21}"

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define FMI(name) CAT(MODEL_IDENTIFIER, name)

#if defined(__GNUC__)
#define EXPORT __attribute__((visibility("default")))
#else
#define EXPORT
#endif

enum { VR_X_START = 0, VR_U = 1, VR_X = 2 };

typedef struct {
    double x_start, u, x, time;
    int initialized;
    char *name;
    fmi1CallbackFunctions functions;
} Instance;

static void fail(Instance *m, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the logger takes a printf format; the message is passed as the format and holds no '%' */
    for (char *p = msg; *p; p++) if (*p == '%') *p = ' ';
    if (m && m->functions.logger) m->functions.logger(m, m->name, fmi1Error, "error", msg);
}

#define INSTANCE(c) Instance *m = (Instance *)(c); if (!m) return fmi1Error

EXPORT const char *FMI(fmiGetTypesPlatform)(void) { return "standard32"; }
EXPORT const char *FMI(fmiGetVersion)(void) { return "1.0"; }

EXPORT fmi1Status FMI(fmiSetDebugLogging)(fmi1Component c, fmi1Boolean loggingOn) {
    INSTANCE(c); (void)loggingOn; return fmi1OK;
}

EXPORT fmi1Component FMI(fmiInstantiateSlave)(fmi1String instanceName, fmi1String fmuGUID, fmi1String fmuLocation,
                                              fmi1String mimeType, fmi1Real timeout, fmi1Boolean visible,
                                              fmi1Boolean interactive, fmi1CallbackFunctions functions,
                                              fmi1Boolean loggingOn) {
    (void)fmuLocation; (void)mimeType; (void)timeout; (void)visible; (void)interactive; (void)loggingOn;
    const char *name = instanceName ? instanceName : "integrator1";
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        if (functions.logger) functions.logger(NULL, name, fmi1Error, "error", "integrator1: wrong GUID");
        return NULL;
    }
    Instance *m = (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->name = (char *)malloc(strlen(name) + 1);
    if (!m->name) { free(m); return NULL; }
    strcpy(m->name, name);
    m->functions = functions;
    m->x_start = 1.0;
    m->u = 0.0;
    m->x = m->x_start;
    return m;
}

EXPORT fmi1Status FMI(fmiInitializeSlave)(fmi1Component c, fmi1Real tStart, fmi1Boolean stopTimeDefined,
                                          fmi1Real tStop) {
    INSTANCE(c); (void)stopTimeDefined; (void)tStop;
    if (m->initialized) {
        fail(m, "fmiInitializeSlave: already initialized (fmiResetSlave first)");
        return fmi1Error;
    }
    m->time = tStart;
    m->x = m->x_start;
    m->initialized = 1;
    return fmi1OK;
}

EXPORT fmi1Status FMI(fmiTerminateSlave)(fmi1Component c) { INSTANCE(c); return fmi1OK; }

EXPORT fmi1Status FMI(fmiResetSlave)(fmi1Component c) {
    INSTANCE(c);
    m->x_start = 1.0;
    m->u = 0.0;
    m->x = m->x_start;
    m->time = 0.0;
    m->initialized = 0;
    return fmi1OK;
}

EXPORT void FMI(fmiFreeSlaveInstance)(fmi1Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    free(m->name);
    free(m);
}

EXPORT fmi1Status FMI(fmiGetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, fmi1Real value[]) {
    INSTANCE(c);
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_X_START: value[i] = m->x_start; break;
        case VR_U: value[i] = m->u; break;
        case VR_X: value[i] = m->initialized ? m->x : m->x_start; break;
        default:
            fail(m, "fmiGetReal: no Real variable with value reference %u", vr[i]);
            return fmi1Error;
        }
    }
    return fmi1OK;
}

EXPORT fmi1Status FMI(fmiSetReal)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, const fmi1Real value[]) {
    INSTANCE(c);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_X_START) {
            if (m->initialized) {
                fail(m, "fmiSetReal: x_start is a parameter, it cannot be set after fmiInitializeSlave");
                return fmi1Error;
            }
        } else if (vr[i] == VR_X) {
            fail(m, "fmiSetReal: x is an output, it cannot be set");
            return fmi1Error;
        } else if (vr[i] != VR_U) {
            fail(m, "fmiSetReal: no Real variable with value reference %u", vr[i]);
            return fmi1Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_X_START) m->x_start = value[i];
        else m->u = value[i];
    }
    return fmi1OK;
}

static fmi1Status no_variable(Instance *m, const char *function, size_t nvr) {
    if (nvr == 0) return fmi1OK;
    fail(m, "%s: this FMU has no variable of that type", function);
    return fmi1Error;
}

EXPORT fmi1Status FMI(fmiGetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, fmi1Integer value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiGetInteger", nvr);
}
EXPORT fmi1Status FMI(fmiGetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, fmi1Boolean value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiGetBoolean", nvr);
}
EXPORT fmi1Status FMI(fmiGetString)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, fmi1String value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiGetString", nvr);
}
EXPORT fmi1Status FMI(fmiSetInteger)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, const fmi1Integer value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiSetInteger", nvr);
}
EXPORT fmi1Status FMI(fmiSetBoolean)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, const fmi1Boolean value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiSetBoolean", nvr);
}
EXPORT fmi1Status FMI(fmiSetString)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr, const fmi1String value[]) {
    INSTANCE(c); (void)vr; (void)value; return no_variable(m, "fmiSetString", nvr);
}

EXPORT fmi1Status FMI(fmiSetRealInputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                                                  const fmi1Integer order[], const fmi1Real value[]) {
    INSTANCE(c); (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi1OK;
    fail(m, "fmiSetRealInputDerivatives: canInterpolateInputs is false");
    return fmi1Error;
}

EXPORT fmi1Status FMI(fmiGetRealOutputDerivatives)(fmi1Component c, const fmi1ValueReference vr[], size_t nvr,
                                                   const fmi1Integer order[], fmi1Real value[]) {
    INSTANCE(c); (void)vr; (void)order; (void)value;
    if (nvr == 0) return fmi1OK;
    fail(m, "fmiGetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi1Error;
}

EXPORT fmi1Status FMI(fmiCancelStep)(fmi1Component c) {
    INSTANCE(c);
    fail(m, "fmiCancelStep: fmiDoStep is never asynchronous");
    return fmi1Error;
}

EXPORT fmi1Status FMI(fmiDoStep)(fmi1Component c, fmi1Real currentCommunicationPoint, fmi1Real communicationStepSize,
                                 fmi1Boolean newStep) {
    INSTANCE(c); (void)newStep;
    if (!m->initialized) {
        fail(m, "fmiDoStep: call fmiInitializeSlave first");
        return fmi1Error;
    }
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        fail(m, "fmiDoStep: the communication step must be positive (h = %g)", communicationStepSize);
        return fmi1Error;
    }
    if (fabs(currentCommunicationPoint - m->time) > 1e-9 * (1.0 + fabs(m->time))) {
        fail(m, "fmiDoStep: currentCommunicationPoint %.17g is not the FMU's time %.17g",
             currentCommunicationPoint, m->time);
        return fmi1Error;
    }
    m->x += communicationStepSize * m->u;   /* exact for u held constant over the step */
    m->time = currentCommunicationPoint + communicationStepSize;
    return fmi1OK;
}

EXPORT fmi1Status FMI(fmiGetStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Status *value) {
    INSTANCE(c);
    if (s != fmi1DoStepStatus) return fmi1Discard;
    *value = fmi1OK;
    return fmi1OK;
}
EXPORT fmi1Status FMI(fmiGetRealStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Real *value) {
    INSTANCE(c);
    if (s != fmi1LastSuccessfulTime) return fmi1Discard;
    *value = m->time;
    return fmi1OK;
}
EXPORT fmi1Status FMI(fmiGetIntegerStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Integer *value) {
    INSTANCE(c); (void)s; (void)value; return fmi1Discard;
}
EXPORT fmi1Status FMI(fmiGetBooleanStatus)(fmi1Component c, const fmi1StatusKind s, fmi1Boolean *value) {
    INSTANCE(c); (void)s; (void)value; return fmi1Discard;
}
EXPORT fmi1Status FMI(fmiGetStringStatus)(fmi1Component c, const fmi1StatusKind s, fmi1String *value) {
    INSTANCE(c); (void)s; (void)value; return fmi1Discard;
}
