"""A monotonic clock callable from numba's nopython code, the one ``time.perf_counter``
reads on Linux (``clock_gettime(CLOCK_MONOTONIC)``): compiled calls time their parts on
the caller's clock (the compiled cycle's solver time, :mod:`dynstack.compiled_cycle`).

The call is declared by name in the compiled code and resolved from the C library when it
is loaded, so the functions that use it stay cacheable (a ctypes function pointer would
make them uncacheable).
"""

import time

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

CLOCK_ID = time.CLOCK_MONOTONIC
"""The POSIX clock of ``time.perf_counter`` on Linux."""


@intrinsic
def _clock_nanoseconds(typingctx, clock_id):
    """clock_gettime(clock_id) in integer nanoseconds."""

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])  # tv_sec, tv_nsec (64-bit Linux)
        function_type = ir.FunctionType(ir.IntType(32), [ir.IntType(32), timespec.as_pointer()])
        function = cgutils.get_or_insert_function(builder.module, function_type,
                                                  "clock_gettime")
        value = cgutils.alloca_once(builder, timespec)
        builder.call(function, [builder.trunc(args[0], ir.IntType(32)), value])
        seconds = builder.load(cgutils.gep_inbounds(builder, value, 0, 0))
        nanoseconds = builder.load(cgutils.gep_inbounds(builder, value, 0, 1))
        return builder.add(builder.mul(seconds, ir.Constant(i64, 1_000_000_000)), nanoseconds)

    return types.int64(clock_id), codegen


@njit(cache=True)
def monotonic_seconds():
    """The time of ``time.perf_counter`` (Linux), in seconds, from compiled code."""
    return _clock_nanoseconds(CLOCK_ID) * 1e-9
