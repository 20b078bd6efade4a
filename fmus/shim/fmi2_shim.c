/*
 * FMI 2.0 co-simulation shim in front of pythonfmu's binary.
 *
 * Why: pythonfmu's library leaves the Python C API unresolved and needs an interpreter that
 * finds its home, so a host with no Python in the process (a plain C host, `env -i`) cannot load
 * it; and it reports every Python exception as fmi2Fatal. This shim
 *   1. loads libpython with RTLD_GLOBAL, sets PYTHONHOME and starts the interpreter when the process
 *      has no Python yet, from resources/uvms_python.txt (recorded at build time) or
 *      UVMS_COSIM_LIBPYTHON and UVMS_COSIM_PYTHONHOME, then loads the real library
 *      (<id>_pythonfmu.so next to this one);
 *   2. forwards every fmi2 call, turning fmi2Fatal from a Python exception into fmi2Error (the
 *      instance stays usable: the exception was caught and logged), and the logger status with it.
 * Build: cc -shared -fPIC -O2 -I<fmi2 headers> -DMODEL_IDENTIFIER=<id> fmi2_shim.c -ldl
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define STR2(x) #x
#define STR(x) STR2(x)

typedef struct {
    fmi2Component inner;
    int error_logged; /* set by the logger when the current call logged an error */
    int host_logging; /* the host's loggingOn: messages below fmi2Warning are forwarded only then */
    int freed;        /* fmi2FreeInstance was called: the instance is gone, its log is dropped */
    fmi2CallbackFunctions callbacks; /* ours, handed to the real library */
    fmi2CallbackFunctions host_callbacks; /* a copy of the host's */
} Instance;

static void *lib = NULL;
static int started_python = 0;

static void leave_process(int status, void *unused) {
    /* With an interpreter started here (a host without Python), the libraries loaded into the
     * process by numpy and scipy cannot be torn down safely after it (the Fortran runtime of
     * scipy's LAPACK aborts with heap corruption in its destructor). The process is ending anyway:
     * flush the host's output and end it with its own status, without running those destructors.
     * Handlers the host registered with atexit before loading the FMU are therefore not run. */
    (void)unused;
    fflush(NULL);
    _exit(status);
}


#define API(name) static name##TYPE *p_##name = NULL;
API(fmi2GetTypesPlatform) API(fmi2GetVersion) API(fmi2SetDebugLogging) API(fmi2Instantiate)
API(fmi2FreeInstance) API(fmi2SetupExperiment) API(fmi2EnterInitializationMode)
API(fmi2ExitInitializationMode) API(fmi2Terminate) API(fmi2Reset) API(fmi2GetReal) API(fmi2GetInteger)
API(fmi2GetBoolean) API(fmi2GetString) API(fmi2SetReal) API(fmi2SetInteger) API(fmi2SetBoolean)
API(fmi2SetString) API(fmi2GetFMUstate) API(fmi2SetFMUstate) API(fmi2FreeFMUstate)
API(fmi2SerializedFMUstateSize) API(fmi2SerializeFMUstate) API(fmi2DeSerializeFMUstate)
API(fmi2GetDirectionalDerivative) API(fmi2SetRealInputDerivatives) API(fmi2GetRealOutputDerivatives)
API(fmi2DoStep) API(fmi2CancelStep) API(fmi2GetStatus) API(fmi2GetRealStatus) API(fmi2GetIntegerStatus)
API(fmi2GetBooleanStatus) API(fmi2GetStringStatus)

static void read_config(const char *dir, char *libpython, char *home, size_t n) {
    char path[4096];
    snprintf(path, sizeof path, "%s/../../resources/uvms_python.txt", dir);
    FILE *f = fopen(path, "r");
    char line[4096];
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (strncmp(line, "LIBPYTHON=", 10) == 0) snprintf(libpython, n, "%s", line + 10);
        if (strncmp(line, "PYTHONHOME=", 11) == 0) snprintf(home, n, "%s", line + 11);
    }
    if (f) fclose(f);
    const char *e;
    if ((e = getenv("UVMS_COSIM_LIBPYTHON")) && *e) snprintf(libpython, n, "%s", e);
    if ((e = getenv("UVMS_COSIM_PYTHONHOME")) && *e) snprintf(home, n, "%s", e);
}

static int load(const fmi2CallbackFunctions *cb, fmi2String name, fmi2String guid) {
    if (lib) return 1;
    Dl_info info;
    if (!dladdr((void *)&load, &info)) return 0;
    char self[4096];
    snprintf(self, sizeof self, "%s", info.dli_fname);
    const char *dir = dirname(self);
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) { /* no Python in this process: bring one */
        char libpython[4096] = "", home[4096] = "";
        read_config(dir, libpython, home, sizeof libpython);
        if (!dlopen(libpython, RTLD_NOW | RTLD_GLOBAL)) {
            if (cb && cb->logger)
                cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                           "cannot load the Python runtime '%s' (%s); set UVMS_COSIM_LIBPYTHON", libpython, dlerror());
            return 0;
        }
        if (*home && !getenv("PYTHONHOME")) setenv("PYTHONHOME", home, 0);
        const char *used = getenv("PYTHONHOME");
        char probe[4096];
        snprintf(probe, sizeof probe, "%s/lib/python%s/encodings/__init__.py", used ? used : "", PY_VERSION_DIR);
        FILE *f = used ? fopen(probe, "r") : NULL;
        if (!f) { /* Py_Initialize would abort the host: refuse instead */
            if (cb && cb->logger)
                cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                           "no Python standard library under PYTHONHOME '%s'; set UVMS_COSIM_PYTHONHOME",
                           used ? used : "(unset)");
            return 0;
        }
        fclose(f);
        /* Start the interpreter here and keep it for the life of the process: if pythonfmu started
         * it, its library would finalise it while the process exits, after which the Fortran
         * runtime of scipy's LAPACK frees buffers Python already released. */
        void (*init)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
        void *(*save)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
        if (init && save) {
            init(0);
            save(); /* release the GIL: pythonfmu takes it with PyGILState_Ensure on every call */
            started_python = 1;
        }
    }
    /* One copy of pythonfmu's library per FMU and process: hosts unload and reload FMUs (often from
     * a new extraction folder), and a fresh copy cannot instantiate a model whose Python module the
     * interpreter already imported. The copy is kept loaded and found again through a variable of
     * this process's environment named after the GUID. */
    char key[256], real[4096];
    snprintf(key, sizeof key, "UVMS_COSIM_LOADED_%s", guid ? guid : "none");
    for (char *k = key; *k; k++)
        if (!((*k >= 'A' && *k <= 'Z') || (*k >= 'a' && *k <= 'z') || (*k >= '0' && *k <= '9'))) *k = '_';
    const char *previous = getenv(key);
    if (previous) lib = dlopen(previous, RTLD_NOW | RTLD_NOLOAD);
    snprintf(real, sizeof real, "%s/%s_pythonfmu.so", dir, STR(MODEL_IDENTIFIER));
    if (!lib) {
        lib = dlopen(real, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
        if (lib) setenv(key, real, 1);
    }
    if (!lib) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", "cannot load %s (%s)", real, dlerror());
        return 0;
    }
#define LOAD(fn) p_##fn = (fn##TYPE *)dlsym(lib, #fn);
    LOAD(fmi2GetTypesPlatform) LOAD(fmi2GetVersion) LOAD(fmi2SetDebugLogging) LOAD(fmi2Instantiate)
    LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2Terminate) LOAD(fmi2Reset) LOAD(fmi2GetReal) LOAD(fmi2GetInteger)
    LOAD(fmi2GetBoolean) LOAD(fmi2GetString) LOAD(fmi2SetReal) LOAD(fmi2SetInteger) LOAD(fmi2SetBoolean)
    LOAD(fmi2SetString) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate)
    LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate) LOAD(fmi2DeSerializeFMUstate)
    LOAD(fmi2GetDirectionalDerivative) LOAD(fmi2SetRealInputDerivatives) LOAD(fmi2GetRealOutputDerivatives)
    LOAD(fmi2DoStep) LOAD(fmi2CancelStep) LOAD(fmi2GetStatus) LOAD(fmi2GetRealStatus) LOAD(fmi2GetIntegerStatus)
    LOAD(fmi2GetBooleanStatus) LOAD(fmi2GetStringStatus)
    if (started_python) {
        dlopen(info.dli_fname, RTLD_NOW | RTLD_NODELETE); /* the exit handler below must stay mapped */
        on_exit(leave_process, NULL);
    }
    return p_fmi2Instantiate != NULL;
}

static fmi2Status recoverable(fmi2Status s) { return s == fmi2Fatal ? fmi2Error : s; }

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    Instance *self = (Instance *)env;
    if (self->freed || !self->host_callbacks.logger) return;
    char text[8192];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    const char *cat = category;
    if (status == fmi2Fatal) { status = fmi2Error; cat = "logStatusError"; }
    if (status >= fmi2Error) self->error_logged = 1;
    if (status < fmi2Warning && !self->host_logging) return;
    /* The formatted text is passed as the format itself ('%' doubled), so that hosts which do not
     * apply printf formatting (ctypes callbacks, for one) still see the message. */
    char escaped[16384];
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = 0;
    self->host_callbacks.logger(self->host_callbacks.componentEnvironment, instance, status, cat, escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!load(cb, name, guid)) return NULL;
    Instance *self = (Instance *)calloc(1, sizeof(Instance));
    if (!self) return NULL;
    if (cb) {
        self->callbacks = *cb;
        self->host_callbacks = *cb;
    }
    self->callbacks.logger = logger;
    self->callbacks.componentEnvironment = self;
    /* The inner library always logs, so that errors reach the host (and this shim) whatever the
     * host's loggingOn; the shim filters what the host did not ask for. */
    self->host_logging = loggingOn;
    self->inner = p_fmi2Instantiate(name, type, guid, resources, &self->callbacks, visible, fmi2True);
    if (!self->inner) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "instantiation failed: the FMU's Python environment may be missing (see the FMU's "
                       "README section; UVMS_COSIM_SITE_PACKAGES, UVMS_COSIM_LIBPYTHON, UVMS_COSIM_PYTHONHOME)");
        free(self);
        return NULL;
    }
    return self;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *self = (Instance *)c;
    if (!self) return;
    p_fmi2FreeInstance(self->inner);
    /* The few bytes of this record are kept: pythonfmu may still call the logger with it as its
     * environment while the process winds down, and that must not touch freed memory. */
    self->inner = NULL;
    self->freed = 1;
}

#define IN(c) (((Instance *)(c))->inner)
/* The model reports an error by logging it with status fmi2Error (the Python side never raises
 * through pythonfmu, whose exception path is not safe to take repeatedly); such a call returns
 * fmi2Error whatever pythonfmu returned. */
#define FORWARD(fn, params, args)                                   \
    fmi2Status fn params {                                          \
        if (!p_##fn || !(c)) return fmi2Error;                      \
        ((Instance *)(c))->error_logged = 0;                        \
        fmi2Status status_ = recoverable(p_##fn args);              \
        if (((Instance *)(c))->error_logged && status_ < fmi2Error) status_ = fmi2Error; \
        return status_;                                             \
    }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    if (!c) return fmi2Error;
    ((Instance *)c)->host_logging = on; /* the inner library keeps logging: errors must get through */
    return fmi2OK;
}
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on, fmi2Real t1),
        (IN(c), tol_on, tol, t0, stop_on, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (IN(c)))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (IN(c)))
FORWARD(fmi2Terminate, (fmi2Component c), (IN(c)))
FORWARD(fmi2Reset, (fmi2Component c), (IN(c)))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (IN(c), vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (IN(c), vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (IN(c), vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (IN(c), vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (IN(c), vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (IN(c), vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (IN(c), vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), (IN(c), vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (IN(c), s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (IN(c), s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (IN(c), s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *n), (IN(c), s, n))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (IN(c), s, b, n))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s), (IN(c), b, n, s))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]), (IN(c), u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
        const fmi2Real v[]), (IN(c), vr, n, o, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
        fmi2Real v[]), (IN(c), vr, n, o, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean discard_history), (IN(c), t, h, discard_history))
FORWARD(fmi2CancelStep, (fmi2Component c), (IN(c)))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (IN(c), k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (IN(c), k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (IN(c), k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (IN(c), k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (IN(c), k, v))
