"""The FMI calls of a Jacobi step in one compiled call: for every component its fmiSetReal of the
inputs and its fmiDoStep, then for every component its fmiGetReal of the outputs -- the calls
``master.jacobi`` makes one by one through ctypes, in the same order with the same arguments, made
from numba-compiled code through the functions' addresses (a ctypes call costs about 4 000
instructions, this one a few dozen). The moves between the components' buffers, the checks of the
outputs and every message stay in Python (orchestration.cosim.wiring, fmi).

Used when every component is FMI 1.0 or 2.0, steps every base step, and moves only doubles (one get
and one set of Reals each, no sums); ``Batch.of`` says None otherwise and the master steps in Python.

The compiled call releases the GIL (the FMUs' own code takes it back if it needs it, as under
ctypes), so that the watchdog thread (orchestration.cosim.guard) runs while an FMU computes; before
each FMI call it writes which call it is making into ``where`` (read by the watchdog and the exit
hook), and a status outside the FMI enumeration (negative, say) fails like an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .fmi import Component
from .guard import HERE
from .wiring import Wiring

# the columns of a batch table, one row per component (0: no such call)
SET, HANDLE, SET_VR, SET_N, SET_BUF, STEP, GET, GET_VR, GET_N, GET_BUF = range(10)
CALL, STATUS = range(2)  # ``where``: the call being made (4 row + which: 0 set, 1 step, 2 get), a failed status


@intrinsic
def _call_values(typingctx, function, handle, vr, n, buffer):
    """``int f(void* component, const unsigned vr[], size_t n, double values[])`` at the address
    ``function`` (fmi2GetReal, fmi2SetReal, fmiGetReal, fmiSetReal), every argument an int64."""
    def codegen(context, builder, signature, args):
        function, handle, vr, n, buffer = args
        pointer = ir.IntType(8).as_pointer()
        prototype = ir.FunctionType(ir.IntType(32), [pointer, pointer, ir.IntType(64), pointer])
        callee = builder.inttoptr(function, prototype.as_pointer())
        return builder.call(callee, [builder.inttoptr(handle, pointer), builder.inttoptr(vr, pointer), n,
                                     builder.inttoptr(buffer, pointer)])
    return types.int32(types.int64, types.int64, types.int64, types.int64, types.int64), codegen


@intrinsic
def _call_step(typingctx, function, handle, t, h):
    """``int doStep(void* component, double t, double h, int flag)`` at ``function`` with flag 1
    (fmi2DoStep's noSetFMUStatePriorToCurrentPoint, fmiDoStep's newStep: a char, passed widened)."""
    def codegen(context, builder, signature, args):
        function, handle, t, h = args
        pointer = ir.IntType(8).as_pointer()
        prototype = ir.FunctionType(ir.IntType(32), [pointer, ir.DoubleType(), ir.DoubleType(), ir.IntType(32)])
        callee = builder.inttoptr(function, prototype.as_pointer())
        return builder.call(callee, [builder.inttoptr(handle, pointer), t, h, ir.Constant(ir.IntType(32), 1)])
    return types.int32(types.int64, types.int64, types.float64, types.float64), codegen


@njit(cache=True, nogil=True)
def jacobi_calls(table, t, h, where):  # pragma: no cover (compiled)
    """Set and step every component, then get every component's outputs; -1 if every status was
    OK or Warning (0 or 1), else the call that returned another (4 row + which: 0 set, 1 step,
    2 get; its status in ``where[STATUS]``), the calls after it not made."""
    for i in range(table.shape[0]):
        if table[i, SET] != 0:
            where[CALL] = 4 * i + 0
            status = _call_values(table[i, SET], table[i, HANDLE], table[i, SET_VR], table[i, SET_N], table[i, SET_BUF])
            if status != 0 and status != 1:
                where[STATUS] = status
                return 4 * i + 0
        where[CALL] = 4 * i + 1
        status = _call_step(table[i, STEP], table[i, HANDLE], t, h)
        if status != 0 and status != 1:
            where[STATUS] = status
            return 4 * i + 1
    for i in range(table.shape[0]):
        if table[i, GET] != 0:
            where[CALL] = 4 * i + 2
            status = _call_values(table[i, GET], table[i, HANDLE], table[i, GET_VR], table[i, GET_N], table[i, GET_BUF])
            if status != 0 and status != 1:
                where[STATUS] = status
                return 4 * i + 2
    return -1


@dataclass(eq=False)
class Batch:
    """A Jacobi step of a system whose components qualify: the moves of every component's inputs,
    one compiled call for the FMI calls, the checks of every component's outputs."""

    components: list[Component]
    table: np.ndarray
    moves: list[Callable[[float], None]]
    checks: list[Callable[[float], None]]
    blocks: list[tuple]  # (input block, output block) per component, for the messages of a failure
    where: np.ndarray = None  # the call being made and a failed status (written by the compiled call)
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
            row = np.zeros(10, dtype=np.int64)
            row[HANDLE], row[STEP] = comp.handle_address, comp.step_address
            if ins:  # (get, set, value references, count, buffer): the addresses of a block's C call
                _, row[SET], row[SET_VR], row[SET_N], row[SET_BUF] = ins[0].c_call
            if outs:
                row[GET], _, row[GET_VR], row[GET_N], row[GET_BUF] = outs[0].c_call
            rows.append(row)
            blocks.append((ins[0] if ins else None, outs[0] if outs else None))
        jacobi_calls(np.zeros((0, 10), dtype=np.int64), 0.0, 0.0, np.zeros(2, dtype=np.int64))  # compiled now
        return cls(list(components.values()), np.array(rows, dtype=np.int64).reshape(len(rows), 10),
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
        """(component, FMI function, communication point) of the call the compiled step is making."""
        call = int(self.where[CALL])
        which, comp = call % 4, self.components[call // 4]
        block_in, block_out = self.blocks[call // 4]
        function = comp._do_step_name if which == 1 else (block_in.functions[1] if which == 0 else block_out.functions[0])
        return comp.name, function, self.t if which < 2 else self.t1
