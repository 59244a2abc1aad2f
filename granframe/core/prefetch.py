"""A hint to the processor: bring a row of a table into its caches before it is read.

The event loop knows, when it takes an event from the queue, which sphere the next event will
almost always belong to (:func:`granframe.engine.queue.runner_up`). In a large system that
sphere's rows are in main memory, and reading them when its event comes is the loop's longest wait.
:func:`prefetch` asks the processor to start loading them while the current event is handled, and
:func:`prefetch_entry` does the same for one entry of a vector (a cell's list head).
It changes no value: a prefetch of a row that is not used only costs a little memory traffic.
"""

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic


def _emit(context, builder, aryty, array, indices):
    """LLVM's ``llvm.prefetch`` (read, keep in all cache levels) of the address of ``array[indices]``."""
    ary = context.make_array(aryty)(context, builder, array)
    ptr = cgutils.get_item_pointer2(context, builder, ary.data, cgutils.unpack_tuple(builder, ary.shape),
                                    cgutils.unpack_tuple(builder, ary.strides), aryty.layout, indices,
                                    wraparound=False, boundscheck=False)
    i8p = ir.IntType(8).as_pointer()
    i32 = ir.IntType(32)
    fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                        "llvm.prefetch.p0")
    builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])  # read, high locality, data
    return context.get_dummy_value()


@intrinsic
def prefetch(typingctx, table, row, col):
    """Prefetch the cache line that holds ``table[row, col]`` (a 2-D array; ``row``, ``col`` integers in range).

    Compiles to LLVM's ``llvm.prefetch`` (read, keep in all cache levels); no value is read or written.
    """
    if not (isinstance(table, types.Array) and table.ndim == 2 and isinstance(row, types.Integer)
            and isinstance(col, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        aryty, rowty, colty = signature.args
        index = [context.cast(builder, args[1], rowty, types.intp), context.cast(builder, args[2], colty, types.intp)]
        return _emit(context, builder, aryty, args[0], index)

    return types.void(table, row, col), codegen


@intrinsic
def prefetch_entry(typingctx, vector, index):
    """Prefetch the cache line that holds ``vector[index]`` (a 1-D array; ``index`` an integer in range)."""
    if not (isinstance(vector, types.Array) and vector.ndim == 1 and isinstance(index, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        aryty, indexty = signature.args
        return _emit(context, builder, aryty, args[0], [context.cast(builder, args[1], indexty, types.intp)])

    return types.void(vector, index), codegen
