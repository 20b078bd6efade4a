"""The one definition of each native FMU's interface: names, sizes, units, causality, variability,
start values and the C model's signal behind each variable. Both model descriptions (FMI 2.0 with
``name[k]`` scalars, FMI 3.0 with native arrays) and the C variable table (resources/uvms_variables.txt,
read by fmus/native/resources.c) are generated from it, so that none can drift from another.

The names, units and descriptions are those of the pythonfmu FMUs (``plant_fmu``, ``controller_fmu``,
``reference_fmu``; docs/interface.md), so that systems (SSP, OSP) wired by name run either flavour.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import numpy as np

from .base import UNITS
from .controller_fmu import STATE, error_units, task_units
from .plant_fmu import NU_UNITS

MOMENTUM_UNITS = ["kg.m/s"] * 3 + ["kg.m2/s"] * 3
LOG_CATEGORIES = (("logStatusError", "errors"), ("logStatusWarning", "warnings"), ("logAll", "every call"))


@dataclass(frozen=True)
class Variable:
    """One array signal of an FMU: ``name[1]`` ... ``name[size]`` in FMI 2.0, one Float64 array (a
    scalar if ``scalar``) in FMI 3.0; elements ``first`` ... ``first + size - 1`` of the C signal."""

    name: str
    size: int
    causality: str  # "input", "output", "parameter"
    variability: str  # "fixed", "tunable", "continuous"
    units: tuple[str, ...]
    description: str
    signal: str
    first: int = 0
    start: tuple[float, ...] | None = None
    scalar: bool = False

    def __post_init__(self):
        if len(self.units) != self.size or any(u not in UNITS for u in self.units):
            raise ValueError(f"{self.name}: units {self.units} are not {self.size} units of UNITS")
        if self.start is not None and len(self.start) != self.size:
            raise ValueError(f"{self.name}: {len(self.start)} start values for {self.size} elements")


@dataclass
class Interface:
    """The variables of one FMU (in value-reference order) and its identity."""

    kind: str  # the C model kind: "plant", "controller", "reference"
    model_name: str
    description: str
    variables: list[Variable] = field(default_factory=list)

    def add(self, name: str, size: int, causality: str, units, description: str, *, signal: str | None = None,
            first: int = 0, start=None, variability: str | None = None, scalar: bool = False) -> None:
        units = (units,) * size if isinstance(units, str) else tuple(units)
        if variability is None:
            variability = "tunable" if causality == "parameter" else "continuous"
        if start is not None:
            start = tuple(float(v) for v in np.asarray(start, dtype=float).reshape(-1))
        self.variables.append(Variable(name, size, causality, variability, units, description, signal or name, first,
                                       start, scalar))

    def scalar_names(self) -> list[str]:
        """The FMI 2.0 variable names, in value-reference order."""
        return [f"{v.name}[{k + 1}]" for v in self.variables for k in range(v.size)]


# ---------------------------------------------------------------------- the three FMUs
def plant_interface(model, max_step: float) -> Interface:
    """UVMSPlant (plant_fmu.PlantSlave): inputs tau_thr, tau_joint; the state, p_cg, the momenta and
    the link poses; the initial state, the current and the RK4 substep as fixed parameters."""
    n, m = model.n, model.m
    it = Interface("plant", "UVMSPlant", "UVMS plant: rigid bodies, added mass, damping, restoring forces, "
                   "thrusters (eq. 1a-1b)")
    it.add("tau_thr", m, "input", "N", "thruster forces", start=np.zeros(m))
    it.add("tau_joint", n, "input", "N.m", "joint torques", start=np.zeros(n))
    for name, size, unit, text in (("p", 3, "m", "base position, world NED"),
                                   ("q", 4, "1", "base attitude quaternion, scalar first"),
                                   ("theta", n, "rad", "joint angles"),
                                   ("nu", 6, NU_UNITS, "base velocity, body-fixed [linear; angular]"),
                                   ("theta_dot", n, "rad/s", "joint rates"),
                                   ("p_cg", 3, "m", "centre of gravity, world"),
                                   ("h_rigid", 6, MOMENTUM_UNITS, "momentum of the rigid bodies about the CG, world "
                                    "axes [linear; angular] (eq. 16): what the cg-momentum task drives"),
                                   ("h_with_fluid", 6, MOMENTUM_UNITS, "h_rigid plus the fluid's impulse (added mass, "
                                    "on the velocity relative to the water)")):
        it.add(name, size, "output", unit, text)
    for i, link in enumerate(model.vehicle.links):
        it.add(f"links.{link.name}.p", 3, "output", "m", f"origin of link {link.name}, world", signal="links.p",
               first=3 * i)
        it.add(f"links.{link.name}.q", 4, "output", "1", f"attitude of link {link.name}, scalar first",
               signal="links.q", first=4 * i)
    for name, size, unit, start in (("p_start", 3, "m", np.zeros(3)), ("q_start", 4, "1", [1.0, 0.0, 0.0, 0.0]),
                                    ("theta_start", n, "rad", np.zeros(n)), ("nu_start", 6, NU_UNITS, np.zeros(6)),
                                    ("theta_dot_start", n, "rad/s", np.zeros(n))):
        it.add(name, size, "parameter", unit, "initial state", start=start, variability="fixed")
    it.add("current", 3, "parameter", "m/s", "constant water current, world", start=np.zeros(3), variability="fixed")
    it.add("integrator_max_step", 1, "parameter", "s", "longest RK4 substep: the integration accuracy",
           start=[max_step], variability="fixed", scalar=True)
    return it


def controller_interface(controller) -> Interface:
    """TaskPriorityController (controller_fmu.ControllerSlave): the measured state and the references
    in; the command, the saturation flags and each task's value, error and sliding variable out; the
    diagonal gains as tunable parameters."""
    n, m = controller.model.n, controller.model.m
    it = Interface("controller", "TaskPriorityController", "Prioritized task-space controller with "
                   "structure-preserving thrust allocation (Sections 3-4)")
    for name, size, unit in STATE:
        size = size or n
        start = [1.0, 0.0, 0.0, 0.0] if name == "q" else np.zeros(size)
        it.add(name, size, "input", unit, "measured state (plant output)", signal="x", start=start,
               first=_state_offset(name, n))
    for t, offsets in zip(controller.tasks, reference_offsets(controller.tasks)):
        ux, uv, ua = task_units(t)
        for key, size, units, text, first in (("x_d", t.value_size, ux, "reference of task", offsets[0]),
                                              ("xd_d", t.dim, uv, "reference velocity of task", offsets[1]),
                                              ("xdd_d", t.dim, ua, "reference acceleration of task", offsets[2])):
            start = np.zeros(size)
            if key == "x_d" and t.kind == "frame-pose":
                start[3] = 1.0  # a unit quaternion
            it.add(f"{t.name}.{key}", size, "input", units, f"{text} {t.name}", signal="refs", first=first,
                   start=start)
    it.add("tau_thr", m, "output", "N", "thruster forces (eq. 37-38)", signal="tau")
    it.add("tau_joint", n, "output", "N.m", "joint torques", signal="tau", first=m)
    it.add("sat_thr", m, "output", "1", "1 where a thruster command exceeds its limits", signal="sat")
    it.add("sat_joint", n, "output", "1", "1 where a joint torque exceeds its limit", signal="sat", first=m)
    rows, values = controller.task_arrays.offset, controller.task_arrays.value_offset
    for i, t in enumerate(controller.tasks):
        ux, uv, _ = task_units(t)
        eu = error_units(t)
        it.add(f"{t.name}.x", t.value_size, "output", ux, f"value of task {t.name}", signal="task_x",
               first=int(values[i]))
        it.add(f"{t.name}.error", len(eu), "output", eu, f"error of task {t.name}", signal="x_tilde",
               first=int(rows[i]))
        it.add(f"{t.name}.s", t.dim, "output", uv, f"sliding variable s of task {t.name} (eq. 33)", signal="s",
               first=int(rows[i]))
    for i, (t, g) in enumerate(zip(controller.tasks, controller.gains)):
        for key in ("Lambda", "K", "D", "D_h"):
            value = getattr(g, key)
            if value is not None:
                # the diagonals of the stacked gains; D_h is D's on the momentum rows (remark after eq. 35)
                diag = np.diag(value)
                it.add(f"{t.name}.{key}", diag.shape[0], "parameter", "1", f"gain {key} of task {t.name} (diagonal)",
                       signal="D_diag" if key == "D_h" else f"{key}_diag",
                       first=int(rows[i]) + (3 if key == "D_h" else 0), start=diag)
    return it


def reference_interface(controller, trajectories) -> Interface:
    """ReferenceGenerator (reference_fmu.ReferenceSlave): x_d, xd_d, xdd_d of every task at the
    current time, slices of the stacked [x_d; x_d_dot; x_d_ddot] of every task (signal ``refs``)."""
    it = Interface("reference", "ReferenceGenerator", "Reference trajectories of every task of a scenario")
    offsets = reference_offsets(controller.tasks)
    for t, (ox, ov, oa) in zip(controller.tasks, offsets):
        ux, uv, ua = task_units(t)
        it.add(f"{t.name}.x_d", t.value_size, "output", ux, f"desired value of task {t.name}", signal="refs", first=ox)
        it.add(f"{t.name}.xd_d", t.dim, "output", uv, f"desired velocity of task {t.name}", signal="refs", first=ov)
        it.add(f"{t.name}.xdd_d", t.dim, "output", ua, f"desired acceleration of task {t.name}", signal="refs",
               first=oa)
    return it


def reference_offsets(tasks) -> list[tuple[int, int, int]]:
    """Where each task's x_d, x_d_dot, x_d_ddot start in the stacked references [x_d of every task;
    x_d_dot of every task; x_d_ddot of every task] (the core's layout, controller/core/references.h)."""
    values, rates = sum(t.value_size for t in tasks), sum(t.dim for t in tasks)
    out, ox, ov = [], 0, 0
    for t in tasks:
        out.append((ox, values + ov, values + rates + ov))
        ox, ov = ox + t.value_size, ov + t.dim
    return out


def _state_offset(name: str, n: int) -> int:
    """Where a state signal starts in x = [p; q; theta; nu; theta_dot]."""
    return {"p": 0, "q": 3, "theta": 7, "nu": 7 + n, "theta_dot": 13 + n}[name]


# ---------------------------------------------------------------------- generated files
def variable_table(it: Interface, version: int, token: str) -> str:
    """resources/uvms_variables.txt (format: docs/fmus.md): one row per value reference."""
    rows = []
    if version == 3:
        rows.append("x c time 0 1 time -")
    for v in it.variables:
        c, var = {"input": "i", "output": "o", "parameter": "p"}[v.causality], v.variability[0]
        if version == 3:
            rows.append(_row(c, var, v.signal, v.first, v.size, v.name, v.start))
        else:
            for k in range(v.size):
                start = None if v.start is None else (v.start[k],)
                rows.append(_row(c, var, v.signal, v.first + k, 1, f"{v.name}[{k + 1}]", start))
    body = "\n".join(f"{vr} {row}" for vr, row in enumerate(rows))
    return f"uvms-variables 1\n{token}\n{len(rows)}\n{body}\nend\n"


def _row(c: str, var: str, signal: str, first: int, count: int, name: str, start) -> str:
    values = "-" if start is None else " ".join(repr(float(x)) for x in start)
    return f"{c} {var} {signal} {first} {count} {name} {values}"


def _unit_definitions(root: Element, used: set[str]) -> None:
    defs = SubElement(root, "UnitDefinitions")
    for u in sorted(used):
        SubElement(SubElement(defs, "Unit", name=u), "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})


def _log_categories(root: Element) -> None:
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        SubElement(cats, "Category", name=name, description=text)


def _header(it: Interface, version: int, token: str, generation: str | None) -> Element:
    attrs = {"fmiVersion": "2.0" if version == 2 else "3.0", "modelName": it.model_name,
             ("guid" if version == 2 else "instantiationToken"): token, "description": it.description,
             "generationTool": "uvms-cosim (native FMI layer, fmus/native)", "variableNamingConvention": "structured"}
    if generation:
        attrs["generationDateAndTime"] = generation
    return Element("fmiModelDescription", attrs)


def model_description2(it: Interface, token: str, sources: list[str], stop: float, step: float,
                       generation: str | None = None) -> bytes:
    """modelDescription.xml for FMI 2.0: every array element a Real scalar ``name[k]``."""
    root = _header(it, 2, token, generation)
    cs = SubElement(root, "CoSimulation", modelIdentifier=it.model_name, needsExecutionTool="false",
                    canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
                    maxOutputDerivativeOrder="0", canRunAsynchronuously="false", canBeInstantiatedOnlyOncePerProcess="false",
                    canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                    providesDirectionalDerivative="false")
    files = SubElement(cs, "SourceFiles")
    for name in sources:
        SubElement(files, "File", name=name)
    _unit_definitions(root, {u for v in it.variables for u in v.units})
    _log_categories(root)
    SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop)), stepSize=repr(float(step)))
    mv = SubElement(root, "ModelVariables")
    index, outputs = 0, []
    for v in it.variables:
        for k in range(v.size):
            index += 1
            attrs = {"name": f"{v.name}[{k + 1}]", "valueReference": str(index - 1), "description": v.description,
                     "causality": v.causality, "variability": v.variability}
            if v.causality == "output":
                attrs["initial"] = "calculated"
                outputs.append(index)
            elif v.causality == "parameter":
                attrs["initial"] = "exact"
            sv = SubElement(mv, "ScalarVariable", attrs)
            real = {"unit": v.units[k]}
            if v.start is not None:
                real["start"] = repr(v.start[k])
            SubElement(sv, "Real", real)
    ms = SubElement(root, "ModelStructure")
    if outputs:
        # no direct feedthrough at communication points: outputs change in doStep only
        out = SubElement(ms, "Outputs")
        for i in outputs:
            SubElement(out, "Unknown", index=str(i), dependencies="")
        init = SubElement(ms, "InitialUnknowns")
        for i in outputs:
            SubElement(init, "Unknown", index=str(i))
    return _xml(root)


def model_description3(it: Interface, token: str, stop: float, step: float, generation: str | None = None) -> bytes:
    """modelDescription.xml for FMI 3.0: each signal one Float64 array (one unit when its elements share
    one; the mixed 6-vectors declare none, their descriptions say [linear; angular])."""
    root = _header(it, 3, token, generation)
    SubElement(root, "CoSimulation", modelIdentifier=it.model_name, canHandleVariableCommunicationStepSize="true",
               canGetAndSetFMUState="true", canSerializeFMUState="true", providesDirectionalDerivatives="false",
               providesAdjointDerivatives="false", hasEventMode="false", canReturnEarlyAfterIntermediateUpdate="false",
               providesIntermediateUpdate="false", canBeInstantiatedOnlyOncePerProcess="false")
    _unit_definitions(root, {v.units[0] for v in it.variables if len(set(v.units)) == 1})
    _log_categories(root)
    SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop)), stepSize=repr(float(step)))
    mv = SubElement(root, "ModelVariables")
    SubElement(mv, "Float64", name="time", valueReference="0", causality="independent", variability="continuous",
               description="simulation time")
    outputs = []
    for vr, v in enumerate(it.variables, start=1):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description, "causality": v.causality,
                 "variability": v.variability}
        if len(set(v.units)) == 1:
            attrs["unit"] = v.units[0]
        else:
            attrs["description"] += " [" + ", ".join(dict.fromkeys(v.units)) + " by element]"
        if v.causality == "output":
            attrs["initial"] = "calculated"
            outputs.append(vr)
        elif v.causality == "parameter":
            attrs["initial"] = "exact"
        if v.start is not None:
            attrs["start"] = " ".join(repr(x) for x in v.start)
        var = SubElement(mv, "Float64", attrs)
        if not v.scalar:
            SubElement(var, "Dimension", start=str(v.size))
    ms = SubElement(root, "ModelStructure")
    for vr in outputs:
        SubElement(ms, "Output", valueReference=str(vr), dependencies="")
    for vr in outputs:
        SubElement(ms, "InitialUnknown", valueReference=str(vr))
    return _xml(root)


def build_description(it: Interface, sources: list[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0): the C sources, C11, and the include folder."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    config = SubElement(root, "BuildConfiguration", modelIdentifier=it.model_name,
                        description="cc -std=c11 -O2 -shared -fPIC -I. *.c -lm")
    files = SubElement(config, "SourceFileSet", language="C11")
    for name in sources:
        SubElement(files, "SourceFile", name=name)
    SubElement(config, "Library", name="m", description="libm (not on Windows)")
    return _xml(root)


def _xml(root: Element) -> bytes:
    indent(root, "  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"
