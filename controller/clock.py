"""The monotonic clock, read from compiled code.

A controller update is one compiled call; to report how long its stages (hierarchy, law, allocation)
took without returning to Python between them, the update reads clock_gettime(CLOCK_MONOTONIC) at
the stage boundaries. The call is emitted directly (a libc symbol), so the kernels stay cacheable.
Where there is no clock_gettime (Windows) or it is not 64-bit, the clock reads 0 and the stages are
not split.
"""

from __future__ import annotations

import sys
import time

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_LP64 = sys.maxsize > 2**32  # struct timespec as two 64-bit integers
_CLOCK_ID = time.CLOCK_MONOTONIC if hasattr(time, "clock_gettime") and _LP64 else None


@intrinsic
def monotonic_ns(typingctx):
    """Nanoseconds of the monotonic clock (0 where there is none)."""

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        if _CLOCK_ID is None:
            return ir.Constant(i64, 0)
        timespec = ir.LiteralStructType([i64, i64])  # struct timespec {time_t tv_sec; long tv_nsec} (LP64)
        fnty = ir.FunctionType(ir.IntType(32), [ir.IntType(32), timespec.as_pointer()])
        clock_gettime = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(clock_gettime, [ir.Constant(ir.IntType(32), _CLOCK_ID), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return types.int64(), codegen
