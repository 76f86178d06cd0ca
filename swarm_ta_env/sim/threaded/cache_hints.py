"""A cache hint for the compiled kernels: :func:`prefetch` asks the CPU to start loading an
array element that a kernel will read soon (LLVM's ``llvm.prefetch``). It changes no value,
only when memory arrives; the parallel measurement of one large swarm
(:mod:`swarm_ta_env.sim.threaded.parallel`) uses it for the robots it will visit next, whose data lie
scattered in memory.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def prefetch(typingctx: Any, arr: Any, idx: Any) -> Any:
    """``prefetch(arr, i)`` in compiled code: a read hint for arr[i] (the first element of
    row i of an array of any rank), kept in every cache level. Compiled only; an
    out-of-range i is harmless (a hint never faults)."""
    if not isinstance(arr, types.Array) or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, idx)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        first = context.cast(builder, args[1], signature.args[1], types.intp)
        zero = context.get_constant(types.intp, 0)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary,
                                       [first] + [zero] * (aryty.ndim - 1), wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        # read (0), high temporal locality (3), data cache (1)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3),
                          ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen
