"""Benchmark of the native FMUs (issue #20), figures and ratios in one run:

- the first ``fmi2Instantiate`` of the three native FMUs of the paper scenario in a fresh process (the
  C host, tests/c_host/fmi2_loop.c: no Python; reading resources/ and building the models);
- the FMI overhead per communication step: the exchange of every connected value (one fmi2GetReal per
  source, one fmi2SetReal per target FMU) timed alone, beside a whole step of the three FMUs
  (exchange + the three doSteps: plant interval, controller update, references) in the same host;
- ``uvms-cosim run paper`` with the native FMUs (every output recorded): its real-time factor, beside
  ``uvms-cosim simulate paper`` (the stepping loop without FMUs) on the same machine;
- Pinocchio's ``aba`` on the rigid aiauv, to scale the absolute figures to the issue's machine (2.9 us).

Run: ``.venv/bin/python benchmarks/bench_native_fmus.py [--rounds 5]``
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
from bench_controller import pinocchio_aba_us  # the one Pinocchio aba timing the figures are scaled by
from fmpy import read_model_description

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from uvms.controller.scenario import load_scenario  # noqa: E402
from uvms.fmus.native_build import build_native_fmus  # noqa: E402
from uvms.orchestration.run.cosimulate import default_system  # noqa: E402

HOST = Path(__file__).parents[1] / "tests" / "c_host" / "fmi2_loop.c"
KINDS = ("plant", "controller", "reference")
AT_ABA_US = 2.9  # the issue's machine
TARGETS = {"instantiate_ms": 10.0, "overhead_us": 2.0, "run_rtf": 200.0}


def plan(folders: dict[str, Path], system, bench: int) -> str:
    index = {k: i for i, k in enumerate(KINDS)}
    vr = {k: {v.name: v.valueReference for v in read_model_description(str(folders[k])).modelVariables} for k in KINDS}
    lines = []
    for k in KINDS:
        md = read_model_description(str(folders[k]))
        lines.append(f"fmu {k} {folders[k]}/binaries/linux64/{md.coSimulation.modelIdentifier}.so "
                     f"file://{folders[k]}/resources {md.guid}")
    for comp, values in system.start_values.items():
        lines += [f"start {index[comp]} {vr[comp][n]} {float(v)!r}" for n, v in values.items()]
    lines += [f"link {index[c.source]} {vr[c.source][c.output]} {index[c.target]} {vr[c.target][c.input]}"
              for c in system.connections]
    lines += ["run 100 0.01", f"bench {bench}"]
    return "\n".join(lines) + "\n"


def rtf(command: str, out: Path) -> float:
    cli = str(Path(sys.executable).with_name("uvms-cosim"))
    done = subprocess.run([cli, command, "paper", "--out", str(out)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    return float(json.loads((out / "summary.json").read_text())["real_time_factor"])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=4000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-native-") as tmp:
        work = Path(tmp)
        fmus = build_native_fmus("paper", out_dir=work / "fmus")
        folders = {}
        for k in KINDS:
            with zipfile.ZipFile(fmus[k]) as z:
                z.extractall(work / k)
            folders[k] = work / k
        system, _ = default_system(load_scenario("paper"), fmus)
        (work / "plan.txt").write_text(plan(folders, system, args.steps))
        host = work / "fmi2_loop"
        subprocess.run([shutil.which("cc") or "gcc", "-std=c11", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                        str(HOST), "-o", str(host), "-ldl", "-lm"], check=True)
        figures: dict[str, list[float]] = {}
        for _ in range(args.rounds):  # alternating: a fresh host process, then the two runs
            out = subprocess.run(["env", "-i", str(host), str(work / "plan.txt")], capture_output=True, text=True,
                                 check=True).stdout.split()
            got = dict(zip(out[0::2], map(float, out[1::2])))
            for key in ("instantiate_us", "step_us", "exchange_us", *(f"doStep_{k}_us" for k in KINDS)):
                figures.setdefault(key, []).append(got[key])
            figures.setdefault("run_rtf", []).append(rtf("run", work / "run"))
            figures.setdefault("simulate_rtf", []).append(rtf("simulate", work / "sim"))
        links = len(system.connections)
    med = {k: statistics.median(v) for k, v in figures.items()}
    aba = pinocchio_aba_us()
    scale = (AT_ABA_US / aba) if aba else 1.0  # this machine's figures as on the issue's
    print(f"machine: {platform.machine()}, {platform.processor() or platform.platform()}, "
          f"python {platform.python_version()}; Pinocchio aba (aiauv rigid): "
          f"{f'{aba:.2f} us' if aba else 'n/a'} (the issue's machine: {AT_ABA_US} us)")
    print(f"paper scenario, 3 native FMI 2.0 FMUs, {links} connected scalars, medians of {args.rounds} rounds:")
    print(f"  first fmi2Instantiate of the three (fresh process): {med['instantiate_us'] / 1000:.2f} ms, "
          f"{med['instantiate_us'] / 3000:.2f} ms each (target <= {TARGETS['instantiate_ms']:g} ms)")
    print(f"  FMI overhead per step (every connected value exchanged): {med['exchange_us']:.2f} us "
          f"(scaled {med['exchange_us'] * scale:.2f} us; target <= {TARGETS['overhead_us']:g} us); a whole step of "
          f"the three FMUs in the C host {med['step_us']:.1f} us, the overhead {med['exchange_us'] / med['step_us']:.1%}"
          f" of it; C host real-time factor {10000 / med['step_us']:.0f}")
    print("  doStep alone: " + ", ".join(f"{k} {med[f'doStep_{k}_us']:.1f} us (scaled {med[f'doStep_{k}_us'] * scale:.1f})"
                                         for k in KINDS))
    print(f"  uvms-cosim run paper (native FMUs, every output recorded): real-time factor {med['run_rtf']:.1f} "
          f"(target >= {TARGETS['run_rtf']:g}); simulate paper on this machine: {med['simulate_rtf']:.1f} "
          f"(run / simulate {med['run_rtf'] / med['simulate_rtf']:.2f})")


if __name__ == "__main__":
    main()
