"""A software prefetch for numba kernels: LLVM's ``llvm.prefetch`` on one row of an array.

A prefetch is only a hint to the cache: it never changes a result, cannot
fault (even for an address outside the array) and retires at once, so a
kernel can ask for the table records of a whole block of queries before it
needs the first one.  numba has no prefetch of its own; these intrinsics emit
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


def _row_start(context, builder, aryty, ary, row, rowty):
    """Byte pointer (i8*) to ``arr[row, 0, ...]`` and the row's stride in bytes (intp)."""
    row_i = context.cast(builder, row, rowty, types.intp)
    zero = context.get_constant(types.intp, 0)
    strides = cgutils.unpack_tuple(builder, ary.strides)
    ptr = cgutils.get_item_pointer2(context, builder, data=ary.data, shape=cgutils.unpack_tuple(builder, ary.shape),
                                    strides=strides, layout=aryty.layout, inds=[row_i] + [zero] * (aryty.ndim - 1),
                                    wraparound=False, boundscheck=False)
    return builder.bitcast(ptr, ir.IntType(8).as_pointer()), strides[0]


def _prefetch(builder, ptr):
    i32 = ir.IntType(32)
    fn = cgutils.get_or_insert_function(builder.module,
                                        ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer(), i32, i32, i32]),
                                        _NAME)
    builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])


def _is_row_of(arr, row):
    return isinstance(arr, types.Array) and arr.ndim >= 2 and isinstance(row, types.Integer)


@intrinsic
def prefetch_row(typingctx, arr, row):
    """Prefetch the cache line holding ``arr[row, 0]`` for reading (a 2-D C-contiguous array)."""
    if not (_is_row_of(arr, row) and arr.ndim == 2):
        return None

    def codegen(context, builder, sig, args):
        ptr, _ = _row_start(context, builder, sig.args[0], context.make_array(sig.args[0])(context, builder, args[0]),
                            args[1], sig.args[1])
        _prefetch(builder, ptr)
        return context.get_dummy_value()

    return types.void(arr, row), codegen


@intrinsic
def prefetch_rows(typingctx, arr, row):
    """Prefetch every cache line of ``arr[row]`` (C-contiguous, ndim >= 2) for reading: the lines of its first and
    its last byte, which are all of them for a row of at most 72 bytes of 8-byte items (at most two lines)."""
    if not (_is_row_of(arr, row) and arr.layout == "C"):     # the row's bytes are stride 0
        return None

    def codegen(context, builder, sig, args):
        first, stride = _row_start(context, builder, sig.args[0],
                                   context.make_array(sig.args[0])(context, builder, args[0]), args[1], sig.args[1])
        _prefetch(builder, first)
        _prefetch(builder, builder.gep(first, [builder.sub(stride, context.get_constant(types.intp, 1))]))
        return context.get_dummy_value()

    return types.void(arr, row), codegen
