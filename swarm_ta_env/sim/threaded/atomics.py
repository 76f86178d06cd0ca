"""An atomic counter for the compiled kernels: :func:`fetch_add` adds to an int64 array element
in one indivisible step (LLVM's ``atomicrmw add``) and returns the value it held before, so
the threads of a parallel loop can hand out chunks of work among themselves (work sharing):
a thread that is done, or was descheduled by a busy host, takes the next chunk, and none
waits for a fixed share. Which thread does a chunk never changes a value when the chunks'
work is independent (:func:`swarm_ta_env.sim.threaded.pipeline.claim_motion_steps`).
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def fetch_add(typingctx: Any, arr: Any, idx: Any, value: Any) -> Any:
    """``fetch_add(arr, i, v)`` in compiled code: atomically ``arr[i] += v`` for an int64
    array, returning arr[i]'s value before the addition (sequentially consistent). Compiled
    only; ``i`` is not bounds-checked."""
    if (not isinstance(arr, types.Array) or arr.dtype != types.int64 or arr.ndim != 1
            or not isinstance(idx, types.Integer) or not isinstance(value, types.Integer)):
        return None
    sig = types.int64(arr, idx, value)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        i = context.cast(builder, args[1], signature.args[1], types.intp)
        v = context.cast(builder, args[2], signature.args[2], types.int64)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [i], wraparound=False)
        return builder.atomic_rmw("add", ptr, v, "seq_cst")

    return sig, codegen
