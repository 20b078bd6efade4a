"""The interface contract of docs/interface.md, checked on any FMU: does it fit as the plant?"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmpy.validation import validate_fmu

from uvms.plant.errors import UvmsError

from .cosim.archives import one_line, read_model_description, warn_once, warn_undeclared_units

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


@dataclass(frozen=True)
class Verdict:
    """What ``run`` says of an FMU (``validate`` prints the same): ``refusal`` (None: accepted), and
    the variables it accepts without a declared unit."""

    refusal: str | None
    undeclared: list[str]


def check_fmu(path: Path, as_plant: bool = False, lenient: bool = False) -> list[str]:
    """fmpy's validation problems, then, for an FMU with a ``tau_thr`` input (or any, ``as_plant``),
    the plant contract: missing, mis-sized, wrong-causality or unit-mismatched variables, each named.
    With ``lenient`` the model description's problems are warnings (logged once), not problems."""
    if not path.exists():
        raise UvmsError(f"{path}: no such FMU")
    try:
        problems = [one_line(p) for p in validate_fmu(str(path))]
    except Exception as exc:
        raise UvmsError(f"{path}: not a readable FMU ({one_line(exc)})") from None
    if lenient:
        for p in problems:
            warn_once(str(path), p)
        problems = []
    return problems + plant_problems(path, as_plant)[0]


def is_plant(path: Path) -> bool:
    """Whether the FMU has thruster inputs ``tau_thr[k]``: then the plant contract applies to it."""
    from .cosim.fmi import variables as elements
    return any(n.startswith("tau_thr[") for n in elements(read_model_description(path, lenient=True, quiet=True)))


def plant_problems(path: Path, as_plant: bool = False) -> tuple[list[str], list[str]]:
    """The plant contract of docs/interface.md on the FMU at ``path``: (problems, the contract's
    variables that declare no unit). A unit that is declared must be the contract's; one left
    undeclared is accepted (pythonfmu 0.7 cannot declare units). Not a plant (no ``tau_thr``
    inputs): no problem, unless ``as_plant``."""
    from .cosim.fmi import variables as elements

    md = read_model_description(path, lenient=True, quiet=True)  # the contract is checked whatever fmpy finds
    variables = elements(md)  # FMI 3.0 arrays as their elements name[k]
    if not any(n.startswith("tau_thr[") for n in variables):
        if as_plant:
            return ["tau_thr: no thruster inputs tau_thr[1..m]: not a plant (docs/interface.md)"], []
        return [], []  # not a plant: the generic validation only
    problems, undeclared, sizes = [], [], {}
    for base in PLANT_CONTRACT:
        sizes[base] = sum(1 for n in variables if n.startswith(base + "["))
    n, m = sizes["tau_joint"], sizes["tau_thr"]
    for base, (causality, units, rule) in PLANT_CONTRACT.items():
        expected = {"n": n, "m": m}.get(rule, rule)
        if sizes[base] != expected:
            problems.append(f"{base}: expected {expected} elements {base}[1..{expected}], found {sizes[base]}")
            continue
        for k in range(expected):
            v = variables[f"{base}[{k + 1}]"]
            unit = units[k] if len(units) > 1 else units[0]
            if v.causality != causality:
                problems.append(f"{v.name}: causality {v.causality}, expected {causality}")
            mixed = len(set(units)) > 1  # an FMI 3.0 array has one unit: a mixed-unit one declares none
            if not v.unit:
                if not (mixed and md.fmiVersion == "3.0"):
                    undeclared.append(v.name)
            elif v.unit != unit:
                problems.append(f"{v.name}: unit {v.unit}, expected {unit}")
    if n and sizes["theta"] != n:
        problems.append(f"theta: {sizes['theta']} elements for {n} joint torques")
    return problems, undeclared


def verdict(path: Path, lenient: bool = False, as_plant: bool = False) -> Verdict:
    """Whether ``run`` (``run --plant`` for a plant, or ``as_plant``) accepts the FMU at ``path``: the
    one check ``validate`` and ``run`` share. Refused: model-description problems (without
    ``lenient``), no co-simulation interface or no binary for this platform, then any breach of the
    plant contract; undeclared units are accepted (``warn_units``)."""
    from .cosim.fmi import acceptance

    refusal = acceptance(path, lenient)
    if refusal is not None:
        return Verdict(refusal, [])
    if not (as_plant or is_plant(path)):
        return Verdict(None, [])
    problems, undeclared = plant_problems(path, as_plant=True)
    if problems:
        return Verdict(f"does not meet the plant interface (docs/interface.md): {problems[0]}", undeclared)
    return Verdict(None, undeclared)


def warn_units(path: Path, verdict_: Verdict, shown: str | None = None) -> None:
    """The one warning per FMU about the plant variables it leaves without a unit."""
    warn_undeclared_units(path, shown or str(path), verdict_.undeclared,
                          "taken in the units of docs/interface.md (N, N.m, m, rad, m/s, rad/s)")
