"""The FMI calls of a Jacobi step in one compiled call: for every component its fmiSetReal of the
inputs and its fmiDoStep, then for every component its fmiGetReal of the outputs -- the calls
``master.jacobi`` makes one by one through ctypes, in the same order with the same arguments, made
from numba-compiled code through the functions' addresses (a ctypes call costs about 4 000
instructions, this one a few dozen). The moves between the components' buffers, the checks of the
outputs and every message stay in Python (orchestration.cosim.wiring, fmi).

Used when every component is FMI 1.0 or 2.0, steps every base step, and moves only doubles (one get
and one set of Reals each, no sums); ``Batch.of`` says None otherwise and the master steps in Python.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .fmi import Component
from .wiring import Wiring

# the columns of a batch table, one row per component (0: no such call)
SET, HANDLE, SET_VR, SET_N, SET_BUF, STEP, GET, GET_VR, GET_N, GET_BUF = range(10)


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


@njit(cache=True)
def jacobi_calls(table, t, h):  # pragma: no cover (compiled)
    """Set and step every component, then get every component's outputs; -1 if every status was
    OK or Warning, else 16 (4 row + which) + status of the first that was not (which: 0 set, 1
    step, 2 get), the calls after it not made."""
    for i in range(table.shape[0]):
        if table[i, SET] != 0:
            status = _call_values(table[i, SET], table[i, HANDLE], table[i, SET_VR], table[i, SET_N], table[i, SET_BUF])
            if status > 1:
                return 16 * (4 * i + 0) + status
        status = _call_step(table[i, STEP], table[i, HANDLE], t, h)
        if status > 1:
            return 16 * (4 * i + 1) + status
    for i in range(table.shape[0]):
        if table[i, GET] != 0:
            status = _call_values(table[i, GET], table[i, HANDLE], table[i, GET_VR], table[i, GET_N], table[i, GET_BUF])
            if status > 1:
                return 16 * (4 * i + 2) + status
    return -1


@dataclass
class Batch:
    """A Jacobi step of a system whose components qualify: the moves of every component's inputs,
    one compiled call for the FMI calls, the checks of every component's outputs."""

    components: list[Component]
    table: np.ndarray
    moves: list[Callable[[float], None]]
    checks: list[Callable[[float], None]]
    blocks: list[tuple]  # (input block, output block) per component, for the messages of a failure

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
        jacobi_calls(np.zeros((0, 10), dtype=np.int64), 0.0, 0.0)  # compiled (or loaded from the cache) now
        return cls(list(components.values()), np.array(rows, dtype=np.int64).reshape(len(rows), 10),
                   [m for n in components for m in wiring.moves[n]], [wiring.checks[n] for n in components], blocks)

    def step(self, k: int, h: float) -> None:
        """Base step k: the components' inputs from the outputs of t_k, every set and doStep, every get,
        then the outputs checked at t_{k+1} (the time grid by multiplication, as the master's)."""
        t = k * h
        for move in self.moves:
            move(t)
        code = jacobi_calls(self.table, t, h)
        if code >= 0:
            self._failed(code, k, h)
        t = (k + 1) * h
        for check in self.checks:
            check(t)

    def _failed(self, code: int, k: int, h: float) -> None:
        """The message the Python path would have given: the component, the call, the time, its message."""
        status, which, i = code % 16, (code // 16) % 4, code // 64
        comp, (block_in, block_out) = self.components[i], self.blocks[i]
        if which == 1:
            comp._step_failed(k * h, h, status)
        comp.time = k * h if which == 0 else (k + 1) * h
        (block_in if which == 0 else block_out).failed(comp, 1 if which == 0 else 0, status)
