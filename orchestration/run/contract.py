"""The interface contract of docs/interface.md, checked on any FMU: does it fit as the plant?"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmpy.validation import validate_fmu

from uvms.common.errors import UvmsError

from ..cosim.archives import one_line, read_model_description, warn_once, warn_undeclared_units

# signal -> (causality, unit of each element, size rule: a number or "n"/"m")
PLANT_CONTRACT = {
    "tau_thr": ("input", ["N"], "m"),
    "tau_joint": ("input", ["N.m"], "n"),
    "p": ("output", ["m"], 3),
    "q": ("output", ["1"], 4),
    "theta": ("output", ["rad"], "n"),
    "nu": ("output", ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"], 6),
    "theta_dot": ("output", ["rad/s"], "n"),
}


CONTRACTS = {"plant": "the plant (UVMSPlant)", "controller": "the controller-allocator (TaskPriorityController)",
             "reference": "the reference generator (ReferenceGenerator)"}
STATE = ("p", "q", "theta", "nu", "theta_dot")
REFERENCE_PARTS = ("x_d", "xd_d", "xdd_d")


def claimed_contract(variables: dict) -> str | None:
    """Which contract of docs/interface.md an FMU's interface claims: ``plant`` (thruster-force inputs),
    ``controller`` (thruster-force outputs), ``reference`` (``<task>.x_d`` outputs), or None."""
    causality = {v.causality for n, v in variables.items() if n.startswith("tau_thr[")}
    if "input" in causality:
        return "plant"
    if "output" in causality:
        return "controller"
    if any(v.causality == "output" and n.split("[")[0].endswith(".x_d") for n, v in variables.items()):
        return "reference"
    return None


def _sizes(variables: dict, base: str) -> int:
    return sum(1 for n in variables if n.startswith(base + "["))


def _signal(variables: dict, md, base: str, causality: str, units: list[str], expected: int,
            undeclared: list[str]) -> list[str]:
    """The problems of the signal ``base``[1..expected]: its size, each element's causality and unit.
    A unit that is declared must be the contract's; one left undeclared is accepted and noted in
    ``undeclared`` (pythonfmu 0.7 cannot declare units: docs/interface.md, "Units")."""
    found = _sizes(variables, base)
    if found != expected:
        return [f"{base}: expected {expected} elements {base}[1..{expected}], found {found}"]
    problems = []
    for k in range(expected):
        v = variables[f"{base}[{k + 1}]"]
        unit = units[k] if len(units) > 1 else units[0]
        if v.causality != causality:
            problems.append(f"{v.name}: causality {v.causality}, expected {causality}")
        mixed = len(set(units)) > 1  # an FMI 3.0 array has one unit: a mixed-unit one declares none
        if unit is None:
            continue
        if not v.unit:
            if not (mixed and md.fmiVersion == "3.0"):
                undeclared.append(v.name)
        elif v.unit != unit:
            problems.append(f"{v.name}: unit {v.unit}, expected {unit}")
    return problems


def _plant_problems(variables: dict, md, undeclared: list[str]) -> list[str]:
    n, m = _sizes(variables, "tau_joint"), _sizes(variables, "tau_thr")
    problems = []
    for base, (causality, units, rule) in PLANT_CONTRACT.items():
        problems += _signal(variables, md, base, causality, units, {"n": n, "m": m}.get(rule, rule), undeclared)
    return problems


def _controller_problems(variables: dict, md, undeclared: list[str]) -> list[str]:
    """The controller's side of the contract: the plant's state as inputs (as the plant gives them), the
    actuator commands and saturation flags as outputs, and each task's reference as inputs."""
    n, m = _sizes(variables, "tau_joint"), _sizes(variables, "tau_thr")
    problems = []
    for base, (causality, units, rule) in PLANT_CONTRACT.items():
        flipped = "output" if causality == "input" else "input"
        problems += _signal(variables, md, base, flipped, units, {"n": n, "m": m}.get(rule, rule), undeclared)
    problems += _signal(variables, md, "sat_thr", "output", [None], m, undeclared)
    problems += _signal(variables, md, "sat_joint", "output", [None], n, undeclared)
    tasks = sorted({name.split("[")[0][:-len(".error")] for name in variables if name.split("[")[0].endswith(".error")})
    if not tasks:
        problems.append("<task>.error: no task error outputs (docs/interface.md: one per task)")
    for t in tasks:
        for part in REFERENCE_PARTS:
            if not _sizes(variables, f"{t}.{part}"):
                problems.append(f"{t}.{part}: task {t} has no reference input {t}.{part}[...]")
    return problems


def _reference_problems(variables: dict, md, undeclared: list[str]) -> list[str]:
    """For each task, its desired value, velocity and acceleration as outputs, the last two of one size."""
    tasks = sorted({n.split("[")[0][:-len(".x_d")] for n, v in variables.items() if n.split("[")[0].endswith(".x_d")})
    problems = []
    for t in tasks:
        sizes = {part: _sizes(variables, f"{t}.{part}") for part in REFERENCE_PARTS}
        for part, size in sizes.items():
            if not size:
                problems.append(f"{t}.{part}: task {t} has no output {t}.{part}[...]")
            for k in range(size):
                v = variables.get(f"{t}.{part}[{k + 1}]")
                if v is None:
                    problems.append(f"{t}.{part}[{k + 1}]: missing ({size} elements found)")
                elif v.causality != "output":
                    problems.append(f"{v.name}: causality {v.causality}, expected output")
        if sizes["xd_d"] and sizes["xdd_d"] and sizes["xd_d"] != sizes["xdd_d"]:
            problems.append(f"{t}.xdd_d: {sizes['xdd_d']} elements, expected {sizes['xd_d']} as {t}.xd_d")
    return problems


CHECKS = {"plant": _plant_problems, "controller": _controller_problems, "reference": _reference_problems}


def check_fmu(path: Path, as_plant: bool = False, lenient: bool = False) -> list[str]:
    """fmpy's validation problems, then those of the contract the FMU claims (``claimed_contract``; the
    plant's, ``as_plant``): missing, mis-sized, wrong-causality or unit-mismatched variables, each
    named. With ``lenient`` the model description's problems are warnings (logged once), not problems."""
    return validate(path, as_plant, lenient)[1]


def validate(path: Path, as_plant: bool = False, lenient: bool = False) -> tuple[str | None, list[str]]:
    """(the contract checked, or None: FMI compliance only; the problems), as ``check_fmu``."""
    contract, fmi, problems, _ = judge(path, as_plant, lenient)
    return contract, fmi + problems


def judge(path: Path, as_plant: bool = False, lenient: bool = False) -> tuple[str | None, list[str], list[str], list[str]]:
    """(the contract checked or None, fmpy's validation problems, the contract's problems, the
    contract's variables that declare no unit)."""
    if not path.exists():
        raise UvmsError(f"{path}: no such FMU")
    md = read_model_description(path, lenient=True, quiet=True)  # the contract is checked whatever fmpy finds
    try:
        problems = [one_line(p) for p in validate_fmu(str(path))]
    except Exception as exc:
        raise UvmsError(f"{path}: not a readable FMU ({one_line(exc)})") from None
    if lenient:
        for p in problems:
            warn_once(str(path), p)
        problems = []
    from ..cosim.fmi import variables as elements

    variables = elements(md)  # FMI 3.0 arrays as their elements name[k]
    contract = "plant" if as_plant else claimed_contract(variables)
    if contract is None:
        return None, problems, [], []  # no contract claimed: the FMI validation only
    if as_plant and _sizes(variables, "tau_thr") == 0:
        return contract, problems, ["tau_thr: no thruster inputs tau_thr[1..m]: not a plant (docs/interface.md)"], []
    undeclared: list[str] = []
    return contract, problems, CHECKS[contract](variables, md, undeclared), undeclared


@dataclass(frozen=True)
class Verdict:
    """What ``run`` says of an FMU, from the one check ``validate`` and ``run`` share: ``refusal``
    (None: accepted), the contract it claims, the problems of fmpy's validation ``run`` does not
    refuse for, and the contract's variables it accepts without a declared unit."""

    refusal: str | None
    contract: str | None
    tolerated: list[str]
    undeclared: list[str]


def verdict(path: Path, lenient: bool = False, as_plant: bool = False) -> Verdict:
    """Whether ``run`` accepts the FMU at ``path`` (as ``run --plant`` when it claims the plant contract,
    or ``as_plant``): refused for model-description problems (without ``lenient``), no co-simulation
    interface or no binary for this platform, then a breach of the plant contract (a declared unit
    that is not the contract's among them); undeclared units are accepted (``warn_units``)."""
    from ..cosim.fmi import acceptance

    contract, fmi, problems, undeclared = judge(path, as_plant, lenient)
    refusal = acceptance(path, lenient)
    if refusal is None and contract == "plant" and problems:
        refusal = f"does not meet the plant interface (docs/interface.md): {problems[0]}"
    return Verdict(refusal, contract, fmi, undeclared)


def warn_units(path: Path, judged: Verdict, shown: str | None = None) -> None:
    """The one warning per FMU about the contract's variables it leaves without a unit."""
    warn_undeclared_units(path, shown or str(path), judged.undeclared,
                          "taken in the units of docs/interface.md (N, N.m, m, rad, m/s, rad/s)")
