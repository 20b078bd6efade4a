"""UVMSPlant3: the plant of eq. (1a)-(1b) as an FMI 3.0 co-simulation FMU built with pythonfmu3 (a thin
adapter over ``uvms.plant.Plant``, like the FMI 2.0 ``plant_fmu.PlantSlave``). Signals: docs/interface.md.

The signals are native FMI 3.0 arrays (``tau_thr`` is one Float64 variable with one Dimension of size
m, not m scalars ``tau_thr[k]``) with the same names as the FMI 2.0 plant, and each array carries its
unit (FMI 3.0 UnitDefinitions). An array has a single unit, so the 6-vectors of mixed units (``nu``,
``nu_start`` and ``h``: m/s and rad/s, kg.m/s and kg.m2/s) declare none; their descriptions say it.

pythonfmu3's binary turns every Python exception into fmi3Fatal (and drops the instance), and only
fmi3DoStep can return a status from Python. So no exception leaves this class: an error is logged
with status fmi3Error, the call has no effect (a refused value is not kept), and when the call was
not fmi3DoStep (setFloat64, which then returns fmi3OK) the next fmi3DoStep returns fmi3Error.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable
from xml.etree.ElementTree import Element

import numpy as np
from pythonfmu3 import Dimension, Fmi3Slave, Fmi3StepResult, Float64, Unit
from pythonfmu3.enums import Fmi3Causality as C
from pythonfmu3.enums import Fmi3Initial, Fmi3Status
from pythonfmu3.enums import Fmi3Variability as V

from uvms.plant import Plant, build_model, load_vehicle
from uvms.plant.signals import PlantSignals

from .base import CONFIG_FILE, UNITS, FMUError
from .plant_fmu import apply_start

NU_TEXT = " [linear (m/s); angular (rad/s)]: no unit declared, an FMI 3.0 array has one unit"
H_TEXT = " [linear (kg.m/s); angular (kg.m2/s)]: no unit declared, an FMI 3.0 array has one unit"


@dataclass
class _Signal:
    name: str
    array: np.ndarray  # the values, read and written in place
    settable: bool
    fixed: bool  # a fixed parameter: settable only before initialisation ends
    on_set: Callable[[], None] | None  # runs once after values are set
    refresh: Callable[[], None] | None  # runs once before values are read


class PlantSlave3(Fmi3Slave):
    """Inputs tau_thr, tau_joint; outputs the state, p_cg, the momenta h_rigid, h_with_fluid and the link poses."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "UVMS plant: rigid bodies, added mass, damping, restoring forces, thrusters (eq. 1a-1b)"
        folder = Path(self.resources) if self.resources else Path(".")
        cfg = folder / CONFIG_FILE
        config: dict[str, Any] = json.loads(cfg.read_text()) if cfg.exists() else {}
        vehicle = load_vehicle(folder / config.get("vehicle", "vehicle.toml"))
        self.model = build_model(vehicle)
        n, m = vehicle.n, vehicle.m
        self.plant = Plant(self.model)
        self.time = 0.0
        self.initialising = True
        self._pending: str | None = None  # the error of a call that could not return fmi3Error itself
        self._signals: dict[int, _Signal] = {}
        self._used_units: set[str] = set()

        self.tau_thr, self.tau_joint = np.zeros(m), np.zeros(n)
        self.p_start, self.q_start = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        self.theta_start, self.nu_start, self.theta_dot_start = np.zeros(n), np.zeros(6), np.zeros(n)
        self.current = np.zeros(3)
        self.max_step = np.array([self.plant.max_step])
        self.signals = PlantSignals(self.model, self.plant)  # the published arrays; derived ones computed when read
        self.out, self.links = self.signals.out, self.signals.links

        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous,
                                       description="simulation time", getter=lambda: self.time), nested=False)
        self._time_vr = len(self.vars) - 1
        self._add("tau_thr", self.tau_thr, C.input, "N", "thruster forces, along each thruster's direction")
        self._add("tau_joint", self.tau_joint, C.input, "N.m", "joint torques")
        for name, unit, text in (("p", "m", "base position, world NED"),
                                 ("q", "1", "base attitude quaternion [w, x, y, z], body to world"),
                                 ("theta", "rad", "joint angles"),
                                 ("nu", None, "base velocity, body-fixed" + NU_TEXT),
                                 ("theta_dot", "rad/s", "joint rates"),
                                 ("p_cg", "m", "centre of gravity of the whole vehicle, world"),
                                 ("h_rigid", None, "momentum of the rigid bodies about the CG, world axes (eq. 16): what the "
                                  "cg-momentum task drives" + H_TEXT),
                                 ("h_with_fluid", None, "h_rigid plus the fluid's impulse (added mass, on the velocity "
                                  "relative to the water)" + H_TEXT)):
            lazy = {"p_cg": self.signals.refresh_poses, "h_rigid": self.signals.refresh_momentum,
                    "h_with_fluid": self.signals.refresh_momentum}.get(name)
            self._add(name, self.out[name], C.output, unit, text, refresh=lazy)
        for name, (p, q) in self.links.items():
            self._add(f"links.{name}.p", p, C.output, "m", f"origin of link {name}, world", refresh=self.signals.refresh_poses)
            self._add(f"links.{name}.q", q, C.output, "1", f"attitude of link {name}, scalar first",
                      refresh=self.signals.refresh_poses)
        for name, arr, unit, text in (("p_start", self.p_start, "m", "initial base position"),
                                      ("q_start", self.q_start, "1", "initial base attitude quaternion"),
                                      ("theta_start", self.theta_start, "rad", "initial joint angles"),
                                      ("nu_start", self.nu_start, None, "initial base velocity" + NU_TEXT),
                                      ("theta_dot_start", self.theta_dot_start, "rad/s", "initial joint rates"),
                                      ("current", self.current, "m/s", "constant water current, world"),
                                      ("integrator_max_step", self.max_step, "s",
                                       "longest RK4 substep: the integration accuracy")):
            self._add(name, arr, C.parameter, unit, text, on_set=self._apply_start,
                      scalar=name == "integrator_max_step")
        self.register_units([Unit(u, **UNITS[u]) for u in sorted(self._used_units)])
        self._apply_start()

    # -- variables ---------------------------------------------------------------------------
    def _add(self, name: str, array: np.ndarray, causality: C, unit: str | None, description: str,
             on_set: Callable[[], None] | None = None, refresh: Callable[[], None] | None = None,
             scalar: bool = False) -> None:
        """Register ``array`` as one Float64 array variable (a scalar if ``scalar``)."""
        if unit is not None and unit not in UNITS:
            raise ValueError(f"unit {unit} of {name} is not in UNITS")
        parameter = causality == C.parameter
        variability = V.fixed if parameter else V.continuous
        initial = Fmi3Initial.exact if parameter else (Fmi3Initial.calculated if causality == C.output else None)
        dims = [] if scalar else [Dimension(start=str(array.shape[0]))]
        var = Float64(name, causality=causality, variability=variability, initial=initial, description=description,
                      dimensions=dims, unit=unit,
                      getter=(lambda: float(array[0])) if scalar else (lambda: array.tolist()),
                      setter=lambda v: None)  # never called: set_float64 writes the arrays itself
        self.register_variable(var, nested=False)
        self._signals[var.value_reference] = _Signal(name, array, causality in (C.input, C.parameter), parameter,
                                                     on_set, refresh)
        if unit is not None:
            self._used_units.add(unit)

    def set_float64(self, vrs, values) -> None:
        """All the values of the variables in ``vrs`` (each array whole, in order), checked first."""
        saved, hooks = [], []
        try:
            vals = np.asarray(values, dtype=float).reshape(-1)
            chunks, offset = [], 0
            for vr in vrs:
                sig = self._signals.get(vr)
                if sig is None:
                    name = "time" if vr == self._time_vr else None
                    raise FMUError(f"{self.instance_name}: setFloat64: " + (
                        f"{name} cannot be set" if name else f"no Float64 variable with value reference {vr}"))
                if not sig.settable:
                    raise FMUError(f"{self.instance_name}: {sig.name} cannot be set (an output)")
                if sig.fixed and not self.initialising:
                    raise FMUError(f"{self.instance_name}: {sig.name} is a fixed parameter: it can only be set "
                                   f"before initialisation ends")
                size = sig.array.shape[0]
                chunk = vals[offset:offset + size]
                offset += size
                if chunk.shape[0] != size:
                    offset = sum(self._signals[v].array.shape[0] for v in vrs if v in self._signals)
                    break
                bad = np.flatnonzero(~np.isfinite(chunk))
                if bad.size:
                    raise FMUError(f"{self.instance_name}: {sig.name}[{bad[0] + 1}]: the value set is not finite "
                                   f"({chunk[bad[0]]}) at t = {self.time:g} s")
                chunks.append((sig, chunk))
            if offset != vals.shape[0]:
                raise FMUError(f"{self.instance_name}: setFloat64: {vals.shape[0]} values given for {offset} "
                               f"array elements of the value references {list(vrs)}")
            for sig, chunk in chunks:
                saved.append((sig.array, sig.array.copy()))
                sig.array[:] = chunk
                if sig.on_set is not None and sig.on_set not in hooks:
                    hooks.append(sig.on_set)
            for hook in hooks:
                hook()
        except Exception as exc:
            for array, old in saved:  # a refused value is not kept
                array[:] = old
            for hook in hooks:
                try:
                    hook()
                except Exception:  # pragma: no cover - the old values were accepted before
                    pass
            self._fail(str(exc) if isinstance(exc, FMUError) else
                       f"{self.instance_name}: at t = {self.time:g} s: setting values: {exc}", pending=True)

    def get_float64(self, vrs) -> list[float]:
        """The values of the variables in ``vrs``, each array whole (row-major), in order."""
        try:
            sigs = []
            for vr in vrs:
                if vr == self._time_vr:
                    sigs.append(None)
                    continue
                sig = self._signals.get(vr)
                if sig is None:
                    raise FMUError(f"{self.instance_name}: getFloat64: no Float64 variable with value reference {vr}")
                sigs.append(sig)
            for hook in {s.refresh for s in sigs if s is not None and s.refresh is not None}:
                hook()
            out: list[float] = []
            for sig in sigs:
                out.extend([float(self.time)] if sig is None else sig.array.tolist())
            return out
        except Exception as exc:
            self._fail(str(exc) if isinstance(exc, FMUError) else
                       f"{self.instance_name}: at t = {self.time:g} s: {exc}")
            return [float("nan")] * sum(1 if s is None else s.array.shape[0] for s in
                                        (self._signals.get(vr) for vr in vrs))

    # -- the plant ---------------------------------------------------------------------------
    def _apply_start(self) -> None:
        apply_start(self)

    def _publish(self) -> None:
        self.signals.publish(self.plant.x)

    # -- FMI calls ---------------------------------------------------------------------------
    def _fail(self, message: str, pending: bool = False) -> None:
        message = " ".join(str(message).split())  # one line
        self.log(message, Fmi3Status.error, "logStatusError")
        if pending and self._pending is None:
            self._pending = message

    def enter_initialization_mode(self) -> None:
        self.initialising = True

    def exit_initialization_mode(self) -> None:
        self.initialising = False

    def terminate(self) -> None:
        pass

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        error = Fmi3StepResult(status=Fmi3Status.error)
        if self._pending is not None:
            message, self._pending = self._pending, None
            self._fail(f"{self.instance_name}: doStep at t = {current_time:g} s: not stepped: an earlier call "
                       f"failed: {message}")
            return error
        if not math.isfinite(current_time):
            self._fail(f"{self.instance_name}: doStep: the current time must be finite (got {current_time})")
            return error
        if not (math.isfinite(step_size) and step_size > 0):
            self._fail(f"{self.instance_name}: doStep at t = {current_time:g} s: the communication step "
                       f"must be positive (got {step_size})")
            return error
        try:
            self.plant.time = current_time
            self.plant.advance(step_size, self.tau_thr, self.tau_joint, checked=True)  # checked as they were set
            self._publish()
        except Exception as exc:  # a library error: name the FMU and the time
            self._fail(f"{self.instance_name}: at t = {current_time:g} s: {exc}")
            return error
        self.time = current_time + step_size
        return Fmi3StepResult()

    # -- FMU state (fmi3GetFMUState / fmi3SetFMUState / serialisation) -----------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            state = {"time": self.time, "initialising": self.initialising, "x": self.plant.x.tolist()}
            state.update({s.name: s.array.tolist() for s in self._signals.values() if s.settable})
            return state
        except Exception as exc:  # pragma: no cover - plain reads
            self._fail(f"{self.instance_name}: saving the state: {exc}", pending=True)
            return {}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            x = np.asarray(state["x"], dtype=float)
            values = {s.name: np.asarray(state[s.name], dtype=float) for s in self._signals.values() if s.settable}
            for s in self._signals.values():
                if s.settable and values[s.name].shape != s.array.shape:
                    raise FMUError(f"{s.name}: {values[s.name].shape[0]} values for {s.array.shape[0]} elements")
            self.plant.restore(x, float(state["time"]))  # checked before anything changes
            for s in self._signals.values():
                if s.settable:
                    s.array[:] = values[s.name]
            self.time, self.initialising = float(state["time"]), bool(state["initialising"])
            self.plant.max_step, self.plant.current = float(self.max_step[0]), self.current.copy()
            self._publish()
        except Exception as exc:
            self._fail(f"{self.instance_name}: restoring a state: {exc}", pending=True)

    # -- model description -------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        """pythonfmu3's description, with outputs declared without direct feedthrough at communication
        points (they change in doStep only), as the FMI 2.0 plant declares them."""
        root = super().to_xml(model_options)
        for output in root.find("ModelStructure").findall("Output"):
            output.set("dependencies", "")
        return root
