"""Test fixtures for issue #22: OSP systems of the foreign C FMUs (tests/foreign_fmus.py) on which
this project's master and libcosim must agree to the bit -- libcosim's multi-rate transfer rule and
its integer-nanosecond time grid -- and libcosim's side of the comparison, run in a process of its
own: ``python tests/libcosim_rules.py libcosim SYSTEM.xml STOP OUT.json``.

- ``rates.xml``: Dahlquist's x' = -x (integrator1 ``mass`` fed by gain2 ``damper``, k = -1, 0.1 s),
  then ``mass.x`` -> ``fast`` (gain2, 0.3 s) -> ``slow`` (gain2, 0.2 s), and ``mass.x`` through a
  LinearTransformation (factor 2) into ``two`` (0.2 s) and ``three`` (0.3 s). Base step 0.1 s.
  libcosim moves ``fast.y`` -> ``slow.u`` only every lcm(3, 2) = 6 base steps, and evaluates the
  function every lcm(2, 3) = 6 (its targets' rates); "whenever the source finishes" would move
  them every 3 and every base step.
- ``grid.xml``: the same loop alone at a base step of 0.04 s, where n x 0.04 and libcosim's
  n x 40 000 000 ns / 1e9 differ in the last bits (1.4 against 1.4000000000000001), and every
  step's dt = t_{n+1} - t_n is libcosim's (0.2 -> 0.24: 0.03999999999999998).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

OSP = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


def osp_system(simulators: list[tuple[str, str, float, dict]], links: list[tuple[str, str, str, str]],
               base: float, functions: str = "", signals: list[str] = ()) -> str:
    """An OSP system structure: simulators (name, FMU file, stepSize, initial values), variable
    connections (source, output, target, input), optional functions and signal connections."""
    sims = "\n".join(
        f'    <Simulator name="{n}" source="{f}" stepSize="{step!r}"><InitialValues>'
        + "".join(f'<InitialValue variable="{p}"><Real value="{v!r}"/></InitialValue>' for p, v in init.items())
        + "</InitialValues></Simulator>" for n, f, step, init in simulators)
    conns = "\n".join(f'    <VariableConnection><Variable simulator="{a}" name="{x}"/>'
                      f'<Variable simulator="{b}" name="{y}"/></VariableConnection>' for a, x, b, y in links)
    return (f'<?xml version="1.0" encoding="utf-8"?>\n<!-- Test fixture written by tests/libcosim_rules.py -->\n'
            f'<OspSystemStructure xmlns="{OSP}" version="0.1">\n  <StartTime>0.0</StartTime>\n'
            f'  <BaseStepSize>{base!r}</BaseStepSize>\n  <Algorithm>fixedStep</Algorithm>\n'
            f'  <Simulators>\n{sims}\n  </Simulators>\n'
            + (f"  <Functions>{functions}</Functions>\n" if functions else "")
            + f'  <Connections>\n{conns}\n' + "\n".join(signals) + '\n  </Connections>\n</OspSystemStructure>\n')


LOOP = [("mass", "integrator1.fmu", None, {"x_start": 1.0}), ("damper", "gain2.fmu", None, {"k": -1.0})]
LOOP_LINKS = [("mass", "x", "damper", "u"), ("damper", "y", "mass", "u")]
OUTPUTS = {"mass": "x", "damper": "y", "fast": "y", "slow": "y", "two": "y", "three": "y"}
VR = {"x": 2, "y": 2}  # integrator1.x and gain2.y


def write_systems(folder: Path) -> dict[str, Path]:
    """rates.xml and grid.xml next to the FMUs in ``folder`` (integrator1.fmu, gain2.fmu)."""
    loop = lambda step: [(n, f, step, init) for n, f, _, init in LOOP]  # noqa: E731
    rates = osp_system(
        loop(0.1) + [("fast", "gain2.fmu", 0.3, {"k": 1.0}), ("slow", "gain2.fmu", 0.2, {"k": 1.0}),
                     ("two", "gain2.fmu", 0.2, {"k": 1.0}), ("three", "gain2.fmu", 0.3, {"k": 1.0})],
        LOOP_LINKS + [("mass", "x", "fast", "u"), ("fast", "y", "slow", "u")], 0.1,
        functions='<LinearTransformation name="scale" factor="2.0" offset="0.0"/>',
        signals=['    <SignalConnection><Variable simulator="mass" name="x"/><Signal function="scale" name="in"/></SignalConnection>',
                 '    <SignalConnection><Signal function="scale" name="out"/><Variable simulator="two" name="u"/></SignalConnection>',
                 '    <SignalConnection><Signal function="scale" name="out"/><Variable simulator="three" name="u"/></SignalConnection>'])
    grid = osp_system(loop(0.04), LOOP_LINKS, 0.04)
    paths = {"rates": folder / "rates.xml", "grid": folder / "grid.xml"}
    paths["rates"].write_text(rates)
    paths["grid"].write_text(grid)
    return paths


def libcosim_run(system: Path, stop: float) -> dict[str, list[float]]:
    """libcosim's values of every simulator's output after each base step (its last-value
    observer), and the times, in seconds as libcosim converts them."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_osp_config_file(str(system))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    names = {s.name.decode(): s.index for s in execution.slave_infos()}
    out: dict[str, list[float]] = {"time": []}
    for name in names:
        out[f"{name}.{OUTPUTS[name]}"] = []
    while True:
        assert execution.step(1)
        status = execution.status()
        out["time"].append(status.current_time / 1e9)  # libcosim's own conversion (nanoseconds / 1e9)
        for name, index in names.items():
            out[f"{name}.{OUTPUTS[name]}"].append(observer.last_real_values(index, [VR[OUTPUTS[name]]])[0])
        if status.current_time >= round(stop * 1e9):
            return out


if __name__ == "__main__":
    import os

    if sys.argv[1:2] == ["libcosim"]:
        Path(sys.argv[4]).write_text(json.dumps(libcosim_run(Path(sys.argv[2]), float(sys.argv[3]))))
        print("CASE OK", flush=True)
        os._exit(0)  # without libcosim's teardown at exit (see tests/fmu_cases.py)
    raise SystemExit("usage: python tests/libcosim_rules.py libcosim SYSTEM.xml STOP OUT.json")
