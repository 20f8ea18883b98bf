"""Tables of k >= 3 joint outputs: the arm's table joints, (5.1) over k, the records, every lookup kernel against
the slow reference, the file round trip, and k = 3 unchanged."""
import os

import numpy as np
import pytest

from fixedpoint_som.lookup import (evaluate_points, linear_float_batch, lookup, lookup_codes, lookup_given_winners,
                                   winner_codes, winners)
from fixedpoint_som.robot import ArmError, ArmModel, KChain, Workspace, load_arm
from fixedpoint_som.table import (FixedTable, TableFormat, bits_per_neuron, build_table, entry_ranges, fixed_view,
                                  load_table, quantise_table, record_width, save_table,
                                  storage_bits, table_bytes)
from fixedpoint_som.table.fileformat import TableFileError

from naive.firmware_tables import k_float_table as k_table, px150_arm
from naive.reference import ref_lookup_one

HERE = os.path.dirname(__file__)
PX150 = load_arm(os.path.join(HERE, "..", "redundancy", "px150.dh"))


def five_joint_arm():
    """The PincherX 150 with a wrist roll after the wrist pitch (a fifth joint, held at 0.3 rad by the held arm)."""
    return px150_arm(5)


@pytest.fixture(scope="module")
def k4():
    arm = PX150.with_table_joints((0, 1, 2, 3))
    ws, ft = k_table(arm)
    return arm, ws, ft, quantise_table(ft, 12, 12, 12)


@pytest.fixture(scope="module")
def k4sat(k4):
    """The k4 table in joint formats a third narrower than its entries' range: outputs saturate."""
    arm, ws, ft, _ = k4
    th, gain = entry_ranges(ft)
    mid, half = th.mean(axis=1), (th[:, 1] - th[:, 0]) / 3
    fmt = TableFormat.for_workspace(ws, 12, 12, 12, ranges=(np.stack([mid - half, mid + half], axis=1), gain))
    return arm, ws, ft, quantise_table(ft, 12, 12, 12, fmt=fmt)


@pytest.fixture(scope="module")
def k5():
    arm = five_joint_arm().with_table_joints((0, 1, 2, 3, 4))
    ws, ft = k_table(arm, (3, 4, 3), seed=1)
    return arm, ws, ft, quantise_table(ft, 11, 10, 9)


def test_arm_table_joints():
    a4 = PX150.with_table_joints((0, 1, 2, 3))
    assert a4.k == 4 and a4.table_joint_indices == (0, 1, 2, 3) and a4.held == PX150 and PX150.k == 3
    assert PX150.with_table_joints((0, 1, 2)) is PX150 and "table_joints" not in PX150.to_dict()
    assert ArmModel.from_dict(a4.to_dict()) == a4 and a4.to_dict()["table_joints"] == [0, 1, 2, 3]
    for bad in ((0, 1, 3), (0, 1, 2, 4), (0, 1, 2, 3, 3), (1, 0, 2, 3)):
        with pytest.raises(ArmError):
            PX150.with_table_joints(bad)
    # the same cube and branch as the held arm: one workspace for the held and the k-joint table
    ws3, ws4 = Workspace.for_arm(PX150), Workspace.for_arm(a4)
    assert ws4.centre == ws3.centre and ws4.edge == ws3.edge and np.array_equal(ws4.solution().q, ws3.solution().q)
    # FK and Jacobian of the k joints: the chain's, and the held arm's with the wrist at its hold
    q = np.random.default_rng(3).uniform(-1, 1, (20, 4))
    chain = KChain(PX150)
    assert np.allclose(a4.table_fk(q), chain.fk(q), atol=1e-15, rtol=0)
    assert np.array_equal(a4.table_jacobian(q), chain.jacobian(q))
    held = a4.table_posture(q[:, :3])
    assert np.allclose(a4.table_fk(held), PX150.fk(q[:, :3]), rtol=0, atol=1e-15)


def test_storage_counts_k():
    assert bits_per_neuron(12, 12, 12) == bits_per_neuron(12, 12, 12, 3) == 3 * 12 + 3 * 12 + 9 * 12
    assert bits_per_neuron(10, 11, 12, 4) == 30 + 44 + 144
    assert storage_bits((2, 3, 4), 10, 11, 12, 5) == 24 * (30 + 55 + 180)
    assert [record_width(k) for k in (3, 4, 5, 8, 9)] == [16, 16, 32, 32, 48]


def test_k_table_layout(k4, k5):
    for arm, ws, ft, tb in (k4, k5):
        k = arm.k
        assert tb.theta.shape == (tb.N, k) and tb.A.shape == (tb.N, k, 3) and tb.fmt.k == k
        assert len(tb.fmt.gain_shift) == k
        assert tb.storage_bits == storage_bits(tb.shape, tb.fmt.r_w, tb.fmt.r_theta, tb.fmt.r_A, k)
        rec = tb.records
        assert rec.shape == (tb.N, record_width(k))
        assert np.array_equal(rec[:, :k], tb.theta) and np.array_equal(rec[:, k:4 * k], tb.A.reshape(tb.N, 3 * k))
        assert not rec[:, 4 * k:].any()
        # the formats span the float lookup over every cell: no output of the float table saturates
        lo, hi = entry_ranges(ft)[0].T
        for i, f in enumerate(tb.fmt.joints):
            assert f.offset <= lo[i] and f.offset + f.scale * f.code_max >= hi[i]


def test_k3_records_unchanged():
    tb = build_table(Workspace(), 3, 10, 11, 12)
    rec = tb.records
    assert rec.shape == (27, 16) and np.array_equal(rec[:, :3], tb.theta)
    assert np.array_equal(rec[:, 3:12], tb.A.reshape(27, 9)) and not rec[:, 12:].any()
    assert tb.fmt.k == 3 and tb.storage_bits == 27 * (30 + 33 + 108)


def codes_for(tb, rng, m):
    top = (1 << tb.fmt.r_w) - 1
    q = rng.integers(-3, top + 4, (m, 3))
    q[:8] = [[-1, 5, top], [top + 1, 0, 3], [-(2 ** 31), top // 2, 0], [2 ** 31 - 1] * 3, [0, 0, 0],
             [top, top, top], [-5, top + 9, 7], [top // 3, -2, top + 2]]
    for a, W in enumerate(tb.axes):
        mids = (W[:-1].astype(np.int64) + W[1:]) // 2
        extra = rng.integers(0, top + 1, (3 * len(mids), 3))
        extra[:, a] = np.concatenate([mids, mids + 1, mids - 1])
        q = np.concatenate([q, extra])
    return q


@pytest.mark.parametrize("which", ["k4", "k4sat", "k5"])
def test_every_kernel_matches_the_reference(which, request):
    arm, ws, ft, tb = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    xq = codes_for(tb, rng, 300)
    want = [ref_lookup_one(tb, q) for q in xq]
    ref_codes = np.array([w[0] for w in want])
    ref_status = np.array([w[1] for w in want])
    ref_win = np.array([w[2] for w in want])
    assert (ref_status & 1).any() and ((ref_status & 2).any() or which != "k4sat")
    walk = fixed_view(tb.fmt, tb.w, tb.theta, tb.A, tb.axes, buckets=False)    # the grid's walk, no bucket tables
    for table, search in ((tb, "grid"), (tb, "brute"), (tb, "exact"), (walk, "grid"), (tb, "auto")):
        codes, status = lookup_codes(table, xq, search)
        assert np.array_equal(codes, ref_codes) and np.array_equal(status, ref_status), search
        assert np.array_equal(winner_codes(table, xq, search), ref_win), search
    x = ws.origin + ws.edge * rng.random((200, 3))
    th, st = lookup(tb, x)
    assert th.shape == (200, arm.k)
    win = winners(tb, x)
    c2, s2 = lookup_given_winners(tb, x, win)
    assert np.array_equal(tb.fmt.joints[0].dequantise(c2[:, 0]), th[:, 0])
    # the float lookup (4.1) over k joints
    fl = linear_float_batch(ft, np.zeros(len(x), dtype=np.int64), x)
    assert np.allclose(fl, ft.theta[0] + (x - ft.w[0]) @ ft.A[0].T, rtol=0, atol=1e-12)


def test_evaluate_points_k(k4):
    arm, ws, ft, tb = k4
    x = ws.origin + ws.edge * np.random.default_rng(2).random((500, 3))
    th, _ = lookup(tb, x)
    true = ft.theta[winners(tb, x)]
    cart, joint = evaluate_points(tb, x, true)
    assert np.allclose(cart, np.linalg.norm(arm.table_fk(th) - x, axis=1), rtol=0, atol=1e-15)
    assert np.allclose(joint, np.abs(th - true).max(axis=1), rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        evaluate_points(tb, x, true[:, :3])


def test_file_round_trip_k(k4, k5, tmp_path):
    for arm, ws, ft, tb in (k4, k5):
        p = tmp_path / f"k{arm.k}.npz"
        save_table(tb, p)
        back = load_table(p)
        assert back.k == arm.k and back.workspace.arm == arm and table_bytes(back) == table_bytes(tb)
        assert np.array_equal(back.theta, tb.theta) and np.array_equal(back.A, tb.A)


def test_k_table_refusals(k4):
    arm, ws, ft, tb = k4
    fmt3 = TableFormat.for_workspace(Workspace.for_arm(PX150), 12, 12, 12)
    with pytest.raises(ValueError):          # three joint formats for four joints of entries
        FixedTable(ws, tb.shape, fmt3, tb.w, tb.theta, tb.A)
    with pytest.raises(ValueError):          # a four-joint table on the held (three-joint) arm
        FixedTable(Workspace.for_arm(PX150), tb.shape, tb.fmt, tb.w, tb.theta, tb.A)
    with pytest.raises(ValueError):          # four joint formats, three joints of entries
        FixedTable(ws, tb.shape, tb.fmt, tb.w, tb.theta[:, :3], tb.A[:, :3])


def test_file_with_wrong_k_is_refused(k4, tmp_path):
    """A file whose arrays hold three joints under an arm record of four is refused (one line)."""
    import io, json, zipfile
    arm, ws, ft, tb = k4
    p = tmp_path / "k4.npz"
    save_table(tb, p)
    with zipfile.ZipFile(p) as z:
        members = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(np.load(io.BytesIO(members["meta.npy"])).tobytes())
    for rec in (meta["workspace"]["arm"], meta["arm"], meta["robot"]):
        rec.pop("table_joints")
    from fixedpoint_som.table import fileformat as FF
    arrays = {n: np.load(io.BytesIO(members[f"{n}.npy"])) for n in ("w", "theta", "A")}
    meta["checksum"] = FF._checksum(meta, arrays)
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8))
    members["meta.npy"] = buf.getvalue()
    q = tmp_path / "bad.npz"
    with zipfile.ZipFile(q, "w", compression=zipfile.ZIP_STORED) as z:
        for n, b in members.items():
            z.writestr(n, b)
    with pytest.raises(TableFileError, match="formats.joints"):
        load_table(q)


def _rewrite_meta(p, q, edit):
    """Copy the table file p to q with its metadata changed by ``edit`` and the checksum recomputed."""
    import io, json, zipfile
    from fixedpoint_som.table import fileformat as FF
    with zipfile.ZipFile(p) as z:
        members = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(np.load(io.BytesIO(members["meta.npy"])).tobytes())
    edit(meta)
    arrays = {n: np.load(io.BytesIO(members[f"{n}.npy"])) for n in ("w", "theta", "A")}
    meta["checksum"] = FF._checksum(meta, arrays)
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8))
    members["meta.npy"] = buf.getvalue()
    with zipfile.ZipFile(q, "w", compression=zipfile.ZIP_STORED) as z:
        for n, b in members.items():
            z.writestr(n, b)


def test_file_records_the_held_arm(tmp_path):
    """A k-joint table whose held arm is joints 1, 2, 4 (the Panda's) records them in its arm record's held_joints,
    reads back the same arm and bytes, and a file whose held_joints are not three of its table joints is refused."""
    import os
    from fixedpoint_som.redundancy import build_resolved_table, criterion
    panda = load_arm(os.path.join(os.path.dirname(__file__), "..", "..", "fixedpoint_som", "robot", "arms", "panda4.dh"))
    arm = panda.with_table_joints((0, 1, 2, 3), held=(0, 1, 3))
    ws = Workspace.for_arm(arm, centre=(0.45, 0.0, 0.45), edge=0.3)
    tb = build_resolved_table(ws, 3, 12, 12, 12, criterion("limits", arm.table_chain))
    p = tmp_path / "panda.npz"
    save_table(tb, p)
    back = load_table(p)
    assert back.workspace.arm == arm and back.workspace.arm.held_joint_indices == (0, 1, 3)
    assert table_bytes(back) == table_bytes(tb)
    assert back.workspace.to_dict()["arm"]["held_joints"] == [0, 1, 3]

    def bad(meta):
        for rec in (meta["workspace"]["arm"], meta["arm"], meta["robot"]):
            rec["held_joints"] = [0, 1, 4]
    q = tmp_path / "bad.npz"
    _rewrite_meta(p, q, bad)
    with pytest.raises(TableFileError, match="held arm answers three of the table's joints"):
        load_table(q)
