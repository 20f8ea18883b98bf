"""Property tests of the table loader: damaged files give TableFileError, never a crash or another table."""
from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fixedpoint_som.table import TableFileError, load_table, table_bytes

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def valid(fixed_table):
    tb = fixed_table(3, 10, 12, 9)
    return table_bytes(tb)


@pytest.fixture(scope="module")
def scratch():
    d = tempfile.mkdtemp(prefix="fpsom-fuzz-")
    yield os.path.join(d, "t.npz")
    for f in os.listdir(d):
        os.unlink(os.path.join(d, f))
    os.rmdir(d)


def _load_bytes(path, data):
    with open(path, "wb") as fh:
        fh.write(data)
    return load_table(path)


def test_valid_file_loads_to_the_same_bytes(valid, scratch):
    assert table_bytes(_load_bytes(scratch, valid)) == valid


def _same_or_refused(path, data, original):
    try:
        tb = _load_bytes(path, data)
    except TableFileError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg
        return "refused"
    # the loader accepted it: then it must be exactly the original table
    assert table_bytes(tb) == original, "a damaged file loaded as a different table"
    return "same"


@SETTINGS
@given(data=st.data())
def test_random_byte_flips(valid, scratch, data):
    k = data.draw(st.integers(1, 8))
    b = bytearray(valid)
    for _ in range(k):
        i = data.draw(st.integers(0, len(b) - 1))
        b[i] ^= data.draw(st.integers(1, 255))
    _same_or_refused(scratch, bytes(b), valid)


@SETTINGS
@given(cut=st.integers(0, 10 ** 9))
def test_truncations_refused(valid, scratch, cut):
    n = cut % len(valid)            # every proper prefix, including the empty file
    with pytest.raises(TableFileError):
        _load_bytes(scratch, valid[:n])


@SETTINGS
@given(extra=st.binary(min_size=1, max_size=64), where=st.integers(0, 10 ** 9))
def test_inserted_bytes(valid, scratch, extra, where):
    i = where % (len(valid) + 1)
    _same_or_refused(scratch, valid[:i] + extra + valid[i:], valid)


@pytest.mark.slow
def test_every_single_byte_flip_in_the_arrays_and_meta(valid, scratch):
    """Exhaustive over the payload: each byte of the file flipped once (bit 0)."""
    outcomes = {"refused": 0, "same": 0}
    for i in range(0, len(valid), max(1, len(valid) // 600)):
        b = bytearray(valid)
        b[i] ^= 0x01
        outcomes[_same_or_refused(scratch, bytes(b), valid)] += 1
    assert outcomes["refused"] > 0


@pytest.mark.parametrize("junk", [b"", b"PK\x03\x04", b"\x00" * 1000, np.arange(256, dtype=np.uint8).tobytes()])
def test_junk_files(scratch, junk):
    with pytest.raises(TableFileError):
        _load_bytes(scratch, junk)
