"""One contract over every registered kind (firmware_model.kinds.FIRMWARE_KINDS), as scikit-learn's check_estimator.

For each kind, a small table through the one export path (:class:`firmware_model.codegen.Export`):
the same C API (raw, µm, float, double), the cube-bound macros, the arm's real name, the status
bits (NaN, +-inf, 1e30 and every point outside a face never answered as success), every layout
honoured or refused in one line, image bytes = the one rule = what the object holds, gcc -Wall
-Werror with UBSan/ASan bit-exact against the emulation, M0 with NAME_NO_FLOAT calling no float
or 64-bit helper, and the golden vectors in qemu.
"""
import functools
import os
import shutil

import numpy as np
import pytest

from firmware_model import targets
from firmware_model import toolchain as tc
from firmware_model.codegen import Export
from firmware_model.convert import STATUS_CLAMPED, STATUS_OUTSIDE
from firmware_model.errors import ParameterError
from firmware_model.kinds import FIRMWARE_KINDS, firmware_kind, image_bytes
from firmware_model.memory import LAYOUTS
from fixedpoint_som.kinds import KINDS, build_kind_table

KIND_NAMES = sorted(FIRMWARE_KINDS)
N = {"llm": 4, "trilinear": 5, "blend": 4, "curvature": 4}
RES = (12, 12, 9)


@functools.cache
def _table(kind, arm="puma560"):
    from fixedpoint_som.robot import Workspace
    from fixedpoint_som.robot.models import builtin
    ws = Workspace() if arm == "puma560" else Workspace.for_arm(builtin(arm))
    return build_kind_table(ws, kind, N[kind], *RES)


@functools.cache
def _export(kind, layout, tmp):
    name = f"k{kind[:3]}_{layout[:3]}"
    ex = Export(_table(kind), name, layout=layout, golden=200)
    d = os.path.join(tmp, name)
    ex.write(d)
    return ex, d, name


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("export_kinds"))


def _need(*tools):
    missing = [t for t in tools if not shutil.which(t)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed")


def test_every_kind_is_registered():
    assert set(FIRMWARE_KINDS) == set(KINDS)
    for k in KIND_NAMES:
        assert firmware_kind(k).name == k == firmware_kind(_table(k)).name


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_layouts_honoured_or_refused(kind, tmp):
    fk = firmware_kind(kind)
    tb = _table(kind)
    for layout in LAYOUTS:
        if layout not in fk.layouts:
            with pytest.raises(ParameterError, match=f"a {kind} table has the layouts") as exc:
                Export(tb, "x", layout=layout, golden=4)
            assert "\n" not in str(exc.value)
            continue
        ex = Export(tb, "x", layout=layout, golden=4)
        assert ex.part.layout == layout
        # the one image-bytes rule: the export's image = the registry's count without building
        assert ex.image_bytes == image_bytes(kind, N[kind], *RES, layout, 32)
        assert f"layout {layout}" in ex.files["x.h"]
    assert Export(tb, "x", golden=4).image_bytes == image_bytes(kind, N[kind], *RES, "bitpacked", 32)
    # bitpacked/32 is (5.1) or its counterpart rounded up to a word (the optimiser's count)
    bits = KINDS[kind].storage_bits(N[kind], *RES)
    assert image_bytes(kind, N[kind], *RES, "bitpacked", 32) == -(-int(bits) // 32) * 4


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_header_api_arm_and_cube(kind):
    ex = Export(_table(kind), "arm", golden=4)
    h = ex.files["arm.h"]
    for sym in ("int arm_lookup(", "int arm_lookup_um(", "int arm_lookup_f(", "int arm_lookup_d(",
                "#define ARM_X_MIN_M ", "#define ARM_Z_MAX_M ", "#define ARM_STATUS_OUTSIDE 4",
                "#define ARM_STATUS_CLAMPED 1", "#define ARM_STATUS_SATURATED 2", f'#define ARM_KIND "{kind}"',
                "#define ARM_IMAGE_BYTES ", "ARM_E_BOUND_M"):
        assert sym in h, sym
    assert "PUMA 560" in h.split("\n")[2]
    other = Export(_table(kind, "irb140"), "arm", golden=4).files["arm.h"]
    assert "PUMA" not in other and "irb140" in other.split("\n")[2]


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_targets_outside_are_never_success(kind):
    ex = Export(_table(kind), "arm", golden=4)
    f = ex.table.fmt
    lo = np.array([p.offset for p in f.positions])
    hi = lo + f.positions[0].scale * ((1 << f.r_w) - 1)
    mid = (lo + hi) / 2
    bad = []
    for a in range(3):
        for v in (np.nan, np.inf, -np.inf, 1e30, -1e30, lo[a] - 0.01, hi[a] + 0.01):
            x = mid.copy()
            x[a] = v
            bad.append(x)
    bad = np.array(bad)
    for prec in ("float", "double"):
        _, st = ex.lookup_metres(bad, prec)
        assert np.all(st & STATUS_OUTSIDE) and np.all(st & STATUS_CLAMPED), (prec, st)
    um = np.clip(np.round(bad[np.isfinite(bad).all(axis=1)] * 1e6), -(1 << 31), (1 << 31) - 1).astype(np.int64)
    _, st = ex.lookup_um(um)
    assert np.all(st & STATUS_OUTSIDE)
    _, st = ex.lookup(np.array([[-1, 0, 0], [0, 1 << f.r_w, 0], [0, 0, -(1 << 31)]]))
    assert np.all(st & STATUS_CLAMPED)


@pytest.mark.toolchain
@pytest.mark.parametrize("kind", KIND_NAMES)
@pytest.mark.parametrize("layout", ["bitpacked", "native"])
def test_host_gcc_werror_sanitizers_bit_exact(kind, layout, tmp):
    _need("gcc")
    ex, d, name = _export(kind, layout, tmp)
    exe = tc.host_build(d, name, sanitize=True, opt="-O1")           # HOST_FLAGS: -Wall -Wextra -Werror ...
    assert tc.host_run_golden(exe).strip().endswith(f"{ex.golden_total_with(double_entry=True)} passed, 0 failed")
    X = (1 << ex.table.fmt.r_w) - 1
    q = np.random.default_rng(3).integers(-5, X + 6, size=(2000, 3))
    got, st, err = tc.host_lookup(exe, q)
    want, wst = ex.lookup(q)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st, wst)
    assert "runtime error" not in err
    got, st = tc.host_lookup_units(exe, "f", ex.golden_f_in)
    np.testing.assert_array_equal(got.view(np.uint32), ex.golden_f_out.view(np.uint32))
    np.testing.assert_array_equal(st, ex.golden_f_status)


@pytest.mark.toolchain
@pytest.mark.parametrize("kind", KIND_NAMES)
def test_m0_no_float_has_no_float_or_64bit_helper(kind, tmp):
    _need("arm-none-eabi-gcc", "arm-none-eabi-nm")
    ex, d, name = _export(kind, "bitpacked", tmp)
    m0 = targets.get("cortex-m0").object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
    helpers = [u for u in m0.undefined if u.startswith("__aeabi_")]
    assert helpers == [], m0.undefined          # not even the 32-bit unsigned divide ARMv6-M lacks
    m3 = targets.get(targets.DEFAULT).object(d, name, (f"-D{name.upper()}_NO_FLOAT",))
    for sym, nbytes in ex.table_symbols.items():
        assert m3.symbols[sym] == nbytes, sym
    assert sum(ex.table_symbols.values()) == ex.flash_bytes == m3.rodata


@pytest.mark.toolchain
@pytest.mark.parametrize("kind", KIND_NAMES)
def test_qemu_golden(kind, tmp):
    _need("arm-none-eabi-gcc", "qemu-system-arm")
    ex, d, name = _export(kind, "bitpacked", tmp)
    out = targets.get(targets.DEFAULT).run(targets.get(targets.DEFAULT).golden_elf(d, name, main_template=ex.GOLDEN_MAIN), timeout=60)
    assert out.strip().endswith(f"{ex.golden_total} passed, 0 failed")
    got, st = tc.parse_outputs(out)
    np.testing.assert_array_equal(got, ex.golden_out)
    np.testing.assert_array_equal(st, ex.golden_status)
