"""The interface contract of docs/interface.md, checked on any FMU: does it fit as the plant?"""

from __future__ import annotations

from pathlib import Path

from fmpy.validation import validate_fmu

from uvms.common.errors import UvmsError

from ..cosim.archives import one_line, read_model_description, warn_once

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


def check_fmu(path: Path, as_plant: bool = False, lenient: bool = False) -> list[str]:
    """fmpy's validation problems, then, for an FMU with a ``tau_thr`` input (or any, ``as_plant``),
    the plant contract: missing, mis-sized, wrong-causality or unit-mismatched variables, each named.
    With ``lenient`` the model description's problems are warnings (logged once), not problems."""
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
    if not any(n.startswith("tau_thr[") for n in variables):
        if as_plant:
            return problems + ["tau_thr: no thruster inputs tau_thr[1..m]: not a plant (docs/interface.md)"]
        return problems  # not a plant: the generic validation only
    sizes = {}
    for base, (_, _, rule) in PLANT_CONTRACT.items():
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
            mixed = len(set(units)) > 1  # an FMI 3.0 array has one unit: a mixed-unit one may declare none
            if (v.unit or "") != unit and not (mixed and not v.unit and md.fmiVersion == "3.0"):
                problems.append(f"{v.name}: unit {v.unit or '(none)'}, expected {unit}")
    if n and sizes["theta"] != n:
        problems.append(f"theta: {sizes['theta']} elements for {n} joint torques")
    return problems
