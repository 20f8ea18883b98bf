"""One numba type per kernel argument: every table's kernel view and every public input has the same type
whatever the bit widths and array flags, so each kernel compiles one signature (benchmarks/specialisations.py)."""
import numpy as np
from numba import typeof

from fixedpoint_som.formats import kernel_input
from fixedpoint_som.lookup import raw_codes
from fixedpoint_som.table import record_dtype

WIDTHS = [(6, 6, 6), (8, 12, 9), (12, 16, 12), (16, 16, 16), (20, 24, 18), (32, 31, 32)]


def test_every_table_of_ordinary_widths_has_one_kernel_view_type(fixed_table):
    types = {str(typeof(fixed_table(3, *b).kernel_view)) for b in WIDTHS}
    assert len(types) == 1, types
    wide = fixed_table(3, 16, 32, 16).kernel_view      # 32-bit joint codes need int64 records (one more type)
    assert wide.rec.dtype == np.int64 and wide.w.dtype == np.int64


def test_record_type_holds_every_code_and_gain(fixed_table):
    for b in WIDTHS + [(16, 32, 16)]:
        tb = fixed_table(3, *b)
        assert np.array_equal(tb.records[:, 0:3], tb.theta) and np.array_equal(tb.records[:, 3:12], tb.A.reshape(-1, 9))
        assert tb.records.dtype == record_dtype(tb.fmt) == (np.int32 if b[1] <= 31 else np.int64)


def test_inputs_have_one_type_whatever_the_callers_flags():
    a = np.arange(12, dtype=np.int64).reshape(4, 3)
    ro = a.copy()
    ro.flags.writeable = False
    assert typeof(raw_codes(a)) == typeof(raw_codes(ro)) == typeof(raw_codes(a.astype(np.uint16)))
    assert typeof(raw_codes(a)) == typeof(raw_codes(np.asfortranarray(a)))
    x = a * 0.01
    fro = x.copy()
    fro.flags.writeable = False
    assert typeof(kernel_input(x, np.float64)) == typeof(kernel_input(fro, np.float64)) == \
        typeof(kernel_input(x.tolist(), np.float64)) == typeof(kernel_input(x.T.copy().T, np.float64))
    assert a.flags.writeable and np.shares_memory(kernel_input(a, np.int64), a)   # a view: no copy, flags kept

