/* A co-simulation master in C with nothing but the C runtime: loads FMI 2.0 co-simulation FMUs,
 * wires them and runs the loop with the semantics of the project's master (orchestration/cosim/master.py,
 * Jacobi): start values before initialisation, initial value propagation to a fixed point, then at each
 * t_k every FMU gets the outputs published at t_k and steps; a row of the recorded outputs per t_k.
 * Built for Linux (dlopen) and Windows (LoadLibrary: run under wine), and for aarch64 (qemu), by
 * tests/test_native_fmus.py. usage: fmi2_loop PLAN    (PLAN: one directive per line)
 *   fmu NAME BINARY RESOURCE_URI GUID       an FMU (index 0, 1, ... in order)
 *   start FMU VR VALUE                     a start value, set before initialisation
 *   link FROM VR TO VR                     output -> input
 *   record FMU VR                          a column of the rows
 *   run STEPS H                            the time grid t_k = k H, k = 0..STEPS
 *   cycles N                               instead of running: N instantiate/free cycles of every FMU
 *   bench N                                instead of printing rows: N more steps timed (Linux only), and
 *                                          N exchanges alone; prints microseconds of the first
 *                                          fmi2Instantiate, per step and per exchange (benchmarks/)
 * Rows go to stdout with 17 significant digits; messages to stderr. */
#ifndef _WIN32
#define _POSIX_C_SOURCE 199309L
#endif
#include <math.h>
#include <stdarg.h>
#include <time.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define LOAD(path) ((void *)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#else
#include <dlfcn.h>
#define LOAD(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#endif

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_ITEMS 4096

typedef struct {
    char name[64];
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get;
    fmi2SetRealTYPE *set;
    fmi2TerminateTYPE *terminate;
    char uri[4096], guid[128];
} fmu;

typedef struct { int from, from_vr, to, to_vr; double value; } link;

/* The links' exchanges batched: one fmi2GetReal per source and one fmi2SetReal per target FMU. */
typedef struct {
    fmi2ValueReference vr[4096];
    double values[4096];
    int link[4096];
    size_t n;
} batch;
static batch GET[8], SET[8];

static fmu F[MAX_FMUS];
static int n_fmus;
static link L[MAX_ITEMS];
static int n_links;
static int start_fmu[MAX_ITEMS], start_vr[MAX_ITEMS], n_starts;
static double start_value[MAX_ITEMS];
static int rec_fmu[MAX_ITEMS], rec_vr[MAX_ITEMS], n_rec;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)category;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d] ", name, (int)status);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

/* Wall-clock seconds (the bench directive; 0 where there is no POSIX clock). */
static double now(void) {
#if defined(CLOCK_MONOTONIC) && !defined(_WIN32)
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#else
    return 0.0;
#endif
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

#define CHECK(call, what) do { if ((call) > fmi2Warning) { fprintf(stderr, "%s failed\n", what); exit(3); } } while (0)
#define BIND(f, field, type, name) \
    do { (f)->field = (type *)SYMBOL((f)->lib, name); if (!(f)->field) { fprintf(stderr, "missing %s\n", name); exit(2); } } while (0)

static void load(fmu *f, const char *binary) {
    f->lib = LOAD(binary);
    if (!f->lib) { fprintf(stderr, "cannot load %s\n", binary); exit(2); }
    BIND(f, instantiate, fmi2InstantiateTYPE, "fmi2Instantiate");
    BIND(f, free_instance, fmi2FreeInstanceTYPE, "fmi2FreeInstance");
    BIND(f, setup, fmi2SetupExperimentTYPE, "fmi2SetupExperiment");
    BIND(f, enter, fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode");
    BIND(f, exit_init, fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode");
    BIND(f, do_step, fmi2DoStepTYPE, "fmi2DoStep");
    BIND(f, get, fmi2GetRealTYPE, "fmi2GetReal");
    BIND(f, set, fmi2SetRealTYPE, "fmi2SetReal");
    BIND(f, terminate, fmi2TerminateTYPE, "fmi2Terminate");
}

static void instantiate(fmu *f) {
    f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, f->uri, &CALLBACKS, fmi2False, fmi2False);
    if (!f->c) { fprintf(stderr, "%s: fmi2Instantiate failed\n", f->name); exit(3); }
}

/* The batches of every FMU, from the links (once, after the plan is read). */
static void make_batches(void) {
    for (int i = 0; i < n_links; i++) {
        batch *g = &GET[L[i].from], *t = &SET[L[i].to];
        g->vr[g->n] = (fmi2ValueReference)L[i].from_vr;
        g->link[g->n++] = i;
        t->vr[t->n] = (fmi2ValueReference)L[i].to_vr;
        t->link[t->n++] = i;
    }
}

/* Every link's value from its source's output; returns whether any changed (1e-12 relative). */
static int get_outputs(void) {
    int changed = 0;
    for (int k = 0; k < n_fmus; k++) {
        batch *g = &GET[k];
        if (!g->n) continue;
        CHECK(F[k].get(F[k].c, g->vr, g->n, g->values), "fmi2GetReal");
        for (size_t j = 0; j < g->n; j++) {
            link *l = &L[g->link[j]];
            double v = g->values[j];
            if (!(fabs(v - l->value) <= 1e-12 * fmax(1.0, fabs(v)))) changed = 1;
            l->value = v;
        }
    }
    return changed;
}

static void set_inputs(int k) {
    batch *t = &SET[k];
    if (!t->n) return;
    for (size_t j = 0; j < t->n; j++) t->values[j] = L[t->link[j]].value;
    CHECK(F[k].set(F[k].c, t->vr, t->n, t->values), "fmi2SetReal");
}

static void row(double t) {
    printf("%.17g", t);
    for (int i = 0; i < n_rec; i++) {
        double v;
        fmi2ValueReference vr = (fmi2ValueReference)rec_vr[i];
        CHECK(F[rec_fmu[i]].get(F[rec_fmu[i]].c, &vr, 1, &v), "fmi2GetReal");
        printf(" %.17g", v);
    }
    printf("\n");
}

int main(int argc, char **argv) {
    if (argc != 2) { fprintf(stderr, "usage: fmi2_loop PLAN\n"); return 2; }
    FILE *plan = fopen(argv[1], "r");
    if (!plan) { fprintf(stderr, "cannot open %s\n", argv[1]); return 2; }
    char word[32], binary[4096];
    long steps = 0, cycles = 0, bench = 0;
    double h = 0;
    /* the plan */
    while (fscanf(plan, "%31s", word) == 1) {
        if (!strcmp(word, "fmu") && n_fmus < MAX_FMUS) {
            fmu *f = &F[n_fmus++];
            if (fscanf(plan, "%63s %4095s %4095s %127s", f->name, binary, f->uri, f->guid) != 4) return 2;
            load(f, binary);
        } else if (!strcmp(word, "start") && n_starts < MAX_ITEMS) {
            if (fscanf(plan, "%d %d %lf", &start_fmu[n_starts], &start_vr[n_starts], &start_value[n_starts]) != 3) return 2;
            n_starts++;
        } else if (!strcmp(word, "link") && n_links < MAX_ITEMS) {
            link *l = &L[n_links++];
            if (fscanf(plan, "%d %d %d %d", &l->from, &l->from_vr, &l->to, &l->to_vr) != 4) return 2;
            l->value = NAN;
        } else if (!strcmp(word, "record") && n_rec < MAX_ITEMS) {
            if (fscanf(plan, "%d %d", &rec_fmu[n_rec], &rec_vr[n_rec]) != 2) return 2;
            n_rec++;
        } else if (!strcmp(word, "run")) {
            if (fscanf(plan, "%ld %lf", &steps, &h) != 2) return 2;
        } else if (!strcmp(word, "bench")) {
            if (fscanf(plan, "%ld", &bench) != 1) return 2;
        } else if (!strcmp(word, "cycles")) {
            if (fscanf(plan, "%ld", &cycles) != 1) return 2;
        } else {
            fprintf(stderr, "plan: unknown directive %s\n", word);
            return 2;
        }
    }
    fclose(plan);
    if (n_links > 4096) return 2;
    make_batches();
    /* instantiate/free cycles (memory growth) */
    for (long c = 0; c < cycles; c++)
        for (int k = 0; k < n_fmus; k++) {
            instantiate(&F[k]);
            F[k].free_instance(F[k].c);
        }
    if (cycles) return 0;
    /* start values, initialisation with value propagation to a fixed point */
    double t_inst = now();
    for (int k = 0; k < n_fmus; k++) instantiate(&F[k]);
    t_inst = now() - t_inst;
    for (int i = 0; i < n_starts; i++) {
        fmi2ValueReference vr = (fmi2ValueReference)start_vr[i];
        CHECK(F[start_fmu[i]].set(F[start_fmu[i]].c, &vr, 1, &start_value[i]), "fmi2SetReal (start)");
    }
    for (int k = 0; k < n_fmus; k++) {
        CHECK(F[k].setup(F[k].c, fmi2False, 0.0, 0.0, fmi2True, steps * h), "fmi2SetupExperiment");
        CHECK(F[k].enter(F[k].c), "fmi2EnterInitializationMode");
    }
    get_outputs();
    for (int sweep = 0; sweep < 100; sweep++) {
        for (int k = 0; k < n_fmus; k++) set_inputs(k);
        if (!get_outputs()) break;
    }
    for (int k = 0; k < n_fmus; k++) CHECK(F[k].exit_init(F[k].c), "fmi2ExitInitializationMode");
    get_outputs();
    /* the loop: Jacobi, outputs of t_k in, one step each */
    double t_loop = now(), t_step[MAX_FMUS] = {0};
    for (long k = 0; k <= steps + bench; k++) {
        double t = k * h;
        if (bench && k == steps) t_loop = now();
        if (!bench) row(t);
        if (k == steps + bench) break;
        for (int i = 0; i < n_fmus; i++) {
            set_inputs(i);
            double t0 = bench && k >= steps ? now() : 0.0;
            CHECK(F[i].do_step(F[i].c, t, h, fmi2True), "fmi2DoStep");
            if (bench && k >= steps) t_step[i] += now() - t0;
        }
        get_outputs();
    }
    if (bench) { /* microseconds: first instantiation (all FMUs), a step, an exchange alone */
        t_loop = now() - t_loop;
        double t_x = now();
        for (long k = 0; k < bench; k++) {
            for (int i = 0; i < n_fmus; i++) set_inputs(i);
            get_outputs();
        }
        t_x = now() - t_x;
        printf("instantiate_us %.3f\nstep_us %.4f\nexchange_us %.4f\n", 1e6 * t_inst, 1e6 * t_loop / bench,
               1e6 * t_x / bench);
        for (int i = 0; i < n_fmus; i++) printf("doStep_%s_us %.4f\n", F[i].name, 1e6 * t_step[i] / bench);
    }
    for (int k = 0; k < n_fmus; k++) {
        CHECK(F[k].terminate(F[k].c), "fmi2Terminate");
        F[k].free_instance(F[k].c);
    }
    return 0;
}
