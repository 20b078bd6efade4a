/* An FMI 2.0 host with no Python in the process whose threads all instantiate at once: the first
 * fmi2Instantiate of every FMU binary in the process races the others, which must start the
 * embedded Python runtime exactly once between them. Each thread then initialises its instance,
 * steps it and frees it. Used by tests/test_fmi_layer.py under `env -i`.
 * usage: fmi2_threads THREADS STEPS STEP_SIZE UNZIPDIR MODEL_IDENTIFIER GUID [UNZIPDIR ID GUID]...
 *   thread k uses FMU k mod (number of FMUs given); prints "ok THREADS" when every thread succeeded */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    char uri[4200], guid[256];
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

typedef struct {
    const Fmu *fmu;
    int index, steps, failed;
    double h;
} Job;

static pthread_barrier_t start_line;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)category;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d] ", name, status);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

/* one thread: instantiate (all threads released at once), initialise, step, terminate, free */
static void *run(void *arg) {
    Job *job = (Job *)arg;
    const Fmu *f = job->fmu;
    char name[32];
    snprintf(name, sizeof name, "thread%d", job->index);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    pthread_barrier_wait(&start_line);
    fmi2Component c = f->instantiate(name, fmi2CoSimulation, f->guid, f->uri, &cb, fmi2False, fmi2False);
    if (!c) {
        job->failed = 1;
        return NULL;
    }
    int bad = f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || f->enter(c) > fmi2Warning ||
              f->exit_init(c) > fmi2Warning;
    for (int k = 0; k < job->steps && !bad; k++) bad = f->step(c, k * job->h, job->h, fmi2True) > fmi2Warning;
    bad |= f->terminate(c) > fmi2Warning;
    f->free_instance(c);
    job->failed = bad ? 2 : 0;
    return NULL;
}

#define GET(field, fn) \
    if (!(*(void **)&f->field = dlsym(lib, #fn))) { fprintf(stderr, "missing %s\n", #fn); return 0; }

static int load(Fmu *f, const char *dir, const char *id, const char *guid) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(f->uri, sizeof f->uri, "file://%s/resources", dir);
    snprintf(f->guid, sizeof f->guid, "%s", guid);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 0; }
    GET(instantiate, fmi2Instantiate) GET(setup, fmi2SetupExperiment) GET(enter, fmi2EnterInitializationMode)
    GET(exit_init, fmi2ExitInitializationMode) GET(step, fmi2DoStep) GET(terminate, fmi2Terminate)
    GET(free_instance, fmi2FreeInstance)
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 7 || (argc - 4) % 3) {
        fprintf(stderr, "usage: fmi2_threads THREADS STEPS H DIR ID GUID [DIR ID GUID]...\n");
        return 2;
    }
    int threads = atoi(argv[1]), steps = atoi(argv[2]), n_fmus = (argc - 4) / 3;
    if (threads < 1 || threads > 64 || n_fmus > 8) return 2;
    Fmu fmus[8];
    for (int i = 0; i < n_fmus; i++)
        if (!load(&fmus[i], argv[4 + 3 * i], argv[5 + 3 * i], argv[6 + 3 * i])) return 2;
    pthread_t tid[64];
    Job jobs[64];
    pthread_barrier_init(&start_line, NULL, (unsigned)threads);
    for (int k = 0; k < threads; k++) {
        jobs[k] = (Job){&fmus[k % n_fmus], k, steps, -1, atof(argv[3])};
        if (pthread_create(&tid[k], NULL, run, &jobs[k]) != 0) return 2;
    }
    int failed = 0;
    for (int k = 0; k < threads; k++) {
        pthread_join(tid[k], NULL);
        if (jobs[k].failed) fprintf(stderr, "thread %d failed (%s)\n", k, jobs[k].failed == 1 ? "instantiate" : "run");
        failed += jobs[k].failed != 0;
    }
    pthread_barrier_destroy(&start_line);
    if (failed) return 3;
    printf("ok %d\n", threads);
    return 0;
}
