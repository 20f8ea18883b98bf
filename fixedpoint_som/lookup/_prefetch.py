"""A software prefetch for numba kernels: LLVM's ``llvm.prefetch`` on one row of a 2-D array.

A prefetch is only a hint to the cache: it never changes a result, cannot
fault (even for an address outside the array) and retires at once, so a
kernel can ask for the table records of a whole block of queries before it
needs the first one.  numba has no prefetch of its own; this intrinsic emits
``llvm.prefetch(ptr, rw=0 read, locality=3 keep in all levels, cache=1 data)``.
"""
from __future__ import annotations

import llvmlite.binding as llvm
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# LLVM >= 17 has only opaque pointers ("p0"); older LLVMs, fed typed pointers by llvmlite, mangle "p0i8".
_NAME = "llvm.prefetch.p0" if llvm.llvm_version_info >= (17,) else "llvm.prefetch.p0i8"


@intrinsic
def prefetch_row(typingctx, arr, row):
    """Prefetch the cache line holding ``arr[row, 0]`` for reading (a 2-D C-contiguous array)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 2 and isinstance(row, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        aryty = sig.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        row_i = context.cast(builder, args[1], sig.args[1], types.intp)
        ptr = cgutils.get_item_pointer2(context, builder, data=ary.data,
                                        shape=cgutils.unpack_tuple(builder, ary.shape),
                                        strides=cgutils.unpack_tuple(builder, ary.strides),
                                        layout=aryty.layout, inds=[row_i, context.get_constant(types.intp, 0)],
                                        wraparound=False, boundscheck=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            _NAME)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(arr, row), codegen
