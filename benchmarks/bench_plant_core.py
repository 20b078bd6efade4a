"""The plant's C core alone (issue #19): microseconds per call of uvms_plant_advance (10 ms, 3 RK4
substeps), uvms_plant_forward_dynamics, uvms_plant_mass_matrix and the bias forces (inverse dynamics at
zero acceleration) for aiauv, timed in a C loop (the same sources and flags as the library: -std=c11
-O2), so that bench_dynamics.py's figures from Python split into the core's time and the binding's.
Each figure is the minimum over many short batches. Run: ``.venv/bin/python benchmarks/bench_plant_core.py``.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from uvms.plant import build_model, load_vehicle

CORE = Path(__file__).resolve().parent.parent / "plant" / "core"
HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "plant.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e6 + t.tv_nsec * 1e-3; }
#define BEST(label, call) do { double best = 1e30; for (int r = 0; r < 400; r++) { double t0 = now(); \
    for (int i = 0; i < 10; i++) { call; } double t = (now() - t0) / 10; if (t < best) best = t; } \
    printf("%-22s %8.3f\n", label, best); } while (0)
int main(void) {
    int ni, nr; if (scanf("%d", &ni) != 1) return 2; int *ints = malloc(sizeof(int) * ni);
    for (int k = 0; k < ni; k++) if (scanf("%d", &ints[k]) != 1) return 2;
    if (scanf("%d", &nr) != 1) return 2; double *reals = malloc(sizeof(double) * nr);
    for (int k = 0; k < nr; k++) if (scanf("%lf", &reals[k]) != 1) return 2;
    uvms_plant_model m; if (uvms_plant_model_init(&m, ints, ni, reals, nr) != UVMS_OK) return 3;
    const int X = 13 + 2 * m.n, N = 6 + m.n; double *x = calloc(X, sizeof(double)), *u = calloc(m.m + m.n, sizeof(double));
    for (int k = 0; k < X; k++) if (scanf("%lf", &x[k]) != 1) return 2;
    for (int k = 0; k < m.m + m.n; k++) if (scanf("%lf", &u[k]) != 1) return 2;
    uvms_plant_data d; double *buffer = malloc(sizeof(double) * uvms_plant_data_size(&m)); uvms_plant_data_init(&m, &d, buffer);
    double *out = calloc(X + N * N, sizeof(double)), *zero = calloc(N, sizeof(double));
    BEST("interval", uvms_plant_advance(&m, &d, x, u, NULL, 0.01, 3, out));
    BEST("forward_dynamics", uvms_plant_forward_dynamics(&m, &d, x, x + 7 + m.n, u, NULL, out));
    BEST("mass_matrix", uvms_plant_mass_matrix(&m, &d, x + 7, out));
    BEST("bias_forces", uvms_plant_inverse_dynamics(&m, &d, x, x + 7 + m.n, zero, NULL, NULL, out));
    return 0;
}
"""


def main() -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("bench_plant_core: no C compiler")
    model = build_model(load_vehicle("aiauv"))
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    x = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q), rng.uniform(-0.5, 0.5, model.n),
                        0.3 * rng.normal(size=6 + model.n)])
    u = rng.normal(size=model.m + model.n)
    words = [str(model.core.ints.size), *map(str, model.core.ints), str(model.core.reals.size),
             *(repr(float(v)) for v in np.concatenate([model.core.reals, x, u]))]
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "bench.c", Path(tmp) / "bench"
        src.write_text(HARNESS)
        subprocess.run([cc, "-std=c11", "-O2", "-D_POSIX_C_SOURCE=199309L", f"-I{CORE}", str(src),
                        *map(str, sorted(CORE.glob("*.c"))), "-lm", "-o", str(exe)], check=True)
        done = subprocess.run([str(exe)], input=" ".join(words), capture_output=True, text=True, check=True)
    print("aiauv, the C core alone (a C loop, -O2), microseconds per call:")
    for line in done.stdout.splitlines():
        print("  " + line)


if __name__ == "__main__":
    main()
