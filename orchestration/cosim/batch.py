"""The FMI calls of a Jacobi step in one call into the compiled core: for every component its
fmiSetReal of the inputs and its fmiDoStep, then for every component its fmiGetReal of the outputs --
the calls ``master.jacobi`` makes one by one through ctypes, in the same order with the same
arguments, made from C (orchestration/cosim/core/jacobi.c) through the functions' addresses (a ctypes
call costs about 4 000 instructions, each of these a few dozen). The moves between the components'
buffers, the checks of the outputs and every message stay in Python (orchestration.cosim.wiring, fmi).

Used when every component is FMI 1.0 or 2.0, steps every base step, and moves only doubles (one get
and one set of Reals each, no sums); ``Batch.of`` says None otherwise and the master steps in Python.

The call releases the GIL (ctypes does, for a CDLL; the FMUs' own code takes it back if it needs it,
as under ctypes), so that the watchdog thread (orchestration.cosim.guard) runs while an FMU computes;
before each FMI call the C writes which call it is making into ``where`` (read by the watchdog and
the exit hook), and a status outside the FMI enumeration (negative, say) fails like an error.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Callable

import numpy as np

from uvms.common import ccore

from .fmi import Component
from .guard import HERE
from .wiring import Wiring

# the columns of a batch table, one row per component (0: no such call), as in core/jacobi.h
SET, HANDLE, SET_VR, SET_N, SET_BUF, STEP, GET, GET_VR, GET_N, GET_BUF, FMI1 = range(11)
COLUMNS = 11
CALL, STATUS = range(2)  # ``where``: the call being made (4 row + which: 0 set, 1 step, 2 get), a failed status

_calls = None


def jacobi_calls(table: np.ndarray, t: float, h: float, where: np.ndarray) -> int:
    """Set and step every component, then get every component's outputs; -1 if every status was
    OK or Warning (0 or 1), else the call that returned another (4 row + which: 0 set, 1 step,
    2 get; its status in ``where[STATUS]``), the calls after it not made."""
    global _calls
    if _calls is None:
        _calls = ccore.declare("uvms_jacobi_calls", [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                                     ctypes.c_void_p])
    return _calls(ccore.address(table), table.shape[0], t, h, ccore.address(where))


@dataclass(eq=False)
class Batch:
    """A Jacobi step of a system whose components qualify: the moves of every component's inputs,
    one call of the core for the FMI calls, the checks of every component's outputs."""

    components: list[Component]
    table: np.ndarray
    moves: list[Callable[[float], None]]
    checks: list[Callable[[float], None]]
    blocks: list[tuple]  # (input block, output block) per component, for the messages of a failure
    where: np.ndarray = None  # the call being made and a failed status (written by the core's call)
    setters: dict = None  # the Python path's set_inputs and get_outputs per component (after a discard)
    getters: dict = None
    t: float = 0.0  # the base step in progress: from t to t1
    t1: float = 0.0

    @classmethod
    def of(cls, components: dict[str, Component], wiring: Wiring) -> "Batch | None":
        rows, blocks = [], []
        for name, comp in components.items():
            ins, outs = wiring.inputs[name].blocks, wiring.outputs[name].blocks
            if comp.version not in ("1.0", "2.0") or comp.rate != 1 or comp.step_address is None or \
                    len(ins) > 1 or len(outs) > 1 or wiring.sums[name][1] or \
                    any(b.c_call is None for b in ins + outs):
                return None
            row = np.zeros(COLUMNS, dtype=np.int64)
            row[HANDLE], row[STEP], row[FMI1] = comp.handle_address, comp.step_address, comp.version == "1.0"
            if ins:  # (get, set, value references, count, buffer): the addresses of a block's C call
                _, row[SET], row[SET_VR], row[SET_N], row[SET_BUF] = ins[0].c_call
            if outs:
                row[GET], _, row[GET_VR], row[GET_N], row[GET_BUF] = outs[0].c_call
            rows.append(row)
            blocks.append((ins[0] if ins else None, outs[0] if outs else None))
        return cls(list(components.values()), np.array(rows, dtype=np.int64).reshape(len(rows), COLUMNS),
                   [m for n in components for m in wiring.moves[n]], [wiring.checks[n] for n in components], blocks,
                   np.zeros(2, dtype=np.int64), wiring.setters, wiring.getters)

    def step(self, k: int, grid) -> None:
        """Base step k: the components' inputs from the outputs of t_k, every set and doStep over
        t_{k+1} - t_k, every get, then the outputs checked at t_{k+1} (the master's time grid,
        orchestration.cosim.grid)."""
        t, t1 = grid.t(k), grid.t(k + 1)
        for move in self.moves:
            move(t)
        self.t, self.t1 = t, t1
        HERE.site = self
        call = jacobi_calls(self.table, t, t1 - t, self.where)
        if call >= 0:
            self._failed(call, t, t1)
        for check in self.checks:
            check(t1)

    def _failed(self, call: int, t: float, t1: float) -> None:
        """The message the Python path would have given: the component, the call, the time, its message.
        A discarded step whose FMU has terminated at the step's end (``Component.terminate_at``) is
        no failure: the calls the compiled step did not make after it are made here."""
        status, which, i = int(self.where[STATUS]) & 0xFFFFFFFF, call % 4, call // 4
        comp, (block_in, block_out) = self.components[i], self.blocks[i]
        if which == 1:
            comp._step_failed(t, t1 - t, status)  # raises, unless the FMU ended the simulation at t1
            for later in self.components[i + 1:]:
                self.setters[later.name](t)
                later.step(t, t1 - t)
            for each in self.components:
                self.getters[each.name](t1)
            return
        comp.time = t if which == 0 else t1
        (block_in if which == 0 else block_out).failed(comp, 1 if which == 0 else 0, status)

    # -- the call in progress, as a guard.CallSite
    @property
    def function(self) -> str:
        return self.locate()[1]

    def position(self) -> int:
        return int(self.where[CALL])

    def locate(self) -> tuple[str, str, float]:
        """(component, FMI function, communication point) of the call the core's step is making."""
        call = int(self.where[CALL])
        which, comp = call % 4, self.components[call // 4]
        block_in, block_out = self.blocks[call // 4]
        function = comp._do_step_name if which == 1 else (block_in.functions[1] if which == 0 else block_out.functions[0])
        return comp.name, function, self.t if which < 2 else self.t1
