"""The table file: an uncompressed .npz with the integer arrays and checksummed JSON metadata."""
from __future__ import annotations

import hashlib
import io
import json
import math
import os
import stat
import zipfile

import numpy as np

from fixedpoint_som.fileio import atomic_write, register_input
from fixedpoint_som.robot import Workspace, WorkspaceError
from .core import BLOCKED_KEYS, FixedTable, TableFormat, blocked_flags, parse_shape

FILE_MAGIC = "fixedpoint_som.table"
FILE_VERSION = 1


class TableFileError(ValueError):
    """A table file that is missing, corrupt, truncated, foreign or of another version."""


# -- file format --------------------------------------------------------------------
#
# A table file is an uncompressed .npz (zip) holding int arrays ``w`` (N,3),
# ``theta`` (N,k), ``A`` (N,k,3) and ``meta``: UTF-8 JSON as a uint8 array with
#   format   "fixedpoint_som.table"      version  1
#   robot, workspace, shape, formats, source (converged | learned), seed,
#   kind (absent: llm; trilinear | blend: see fixedpoint_som.table.kinds -- then theta and A
#   hold the vertex codes and gradients and w is empty),
#   arm (any arm but the PUMA 560's closed form: the complete ArmModel record; the
#   workspace carries the same), package version, and checksum: SHA-256 over the canonical JSON of the
#   other metadata and each array's dtype, shape and bytes.
# k, the number of joints the table answers, is the arm record's: its ``table_joints`` (the joint indices,
# 0-based) when the table answers k > 3 joints, absent for the paper's k = 3 (so a three-joint table's file
# is what it always was); ``formats`` then holds k joint formats and k gain shifts, and a k > 3 table's
# joint formats are its entries' own (core.entry_ranges), not the workspace's.

def _checksum(meta: dict, arrays: dict) -> str:
    h = hashlib.sha256()
    body = {k: v for k, v in meta.items() if k != "checksum"}
    h.update(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())
    for name in ("w", "theta", "A"):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


NO_ROBOT = {"model": "none"}
"""The ``robot`` record of a table whose cube has no arm (learned from a robot log without --arm)."""


# -- the certificate travels with the table -----------------------------------------------------
#
# ``certificate`` (optional): the certified error bounds of exactly this table's contents
# (fixedpoint_som.certify.stored writes it): e_bound_mm, e_joint_bound_deg (null: no finite joint
# bound), e_found_mm (the largest error the certifier's search found), method, protocol_version,
# gap and table_sha256 = :func:`table_digest` of the contents it was computed on.  A table whose
# contents differ from that digest has no certificate: :func:`certificate_of` returns None and
# :func:`table_metadata` does not write it.

CERTIFICATE_KEYS = ("e_bound_mm", "e_joint_bound_deg", "e_found_mm", "method", "protocol_version", "gap",
                    "table_sha256")


def table_digest(table) -> str:
    """SHA-256 of a table's contents: kind, workspace, lattice, formats and the code arrays (not its provenance)."""
    h = hashlib.sha256()
    body = {"kind": table.kind, "workspace": table.workspace.to_dict(),
            "shape": [int(v) for v in table.shape], "formats": table.fmt.to_dict()}
    h.update(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())
    for name in ("w", "theta", "A"):
        a = np.ascontiguousarray(getattr(table, name))
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def certificate_of(table) -> dict | None:
    """The certificate stored with ``table`` if it was computed on these very contents, else None."""
    c = table.meta.get("certificate") if isinstance(getattr(table, "meta", None), dict) else None
    if not isinstance(c, dict) or c.get("table_sha256") != table_digest(table):
        return None
    return dict(c)


def validate_certificate(v, meta) -> None:
    _keys(v, "certificate", CERTIFICATE_KEYS)
    _num(v["e_bound_mm"], "certificate.e_bound_mm", 0.0, 1e9)
    _num(v["e_found_mm"], "certificate.e_found_mm", 0.0, 1e9)
    if v["e_found_mm"] > v["e_bound_mm"]:
        raise MetadataError("certificate.e_found_mm exceeds its e_bound_mm")
    if v["e_joint_bound_deg"] is not None:
        _num(v["e_joint_bound_deg"], "certificate.e_joint_bound_deg", 0.0, 1e9)
    if not isinstance(v["method"], str) or not 0 < len(v["method"]) <= 200:
        raise MetadataError("certificate.method must be a short text")
    _int(v["protocol_version"], "certificate.protocol_version", 1, 10 ** 6)
    _num(v["gap"], "certificate.gap", 0.0, 10.0)
    d = v["table_sha256"]
    if not (isinstance(d, str) and len(d) == 64 and all(ch in "0123456789abcdef" for ch in d)):
        raise MetadataError("certificate.table_sha256 must be 64 hex digits")


def table_metadata(table: FixedTable, certificate: dict | None = None) -> dict:
    """The metadata of ``table``'s file; ``certificate`` (a record of :data:`CERTIFICATE_KEYS`) is stored
    when it is for these contents (ValueError otherwise); a stale certificate in ``table.meta`` is dropped."""
    from fixedpoint_som import __version__
    armless = table.workspace.arm is None          # learned from a log without an arm (issue 16)
    meta = {"format": FILE_MAGIC, "version": FILE_VERSION, "package_version": __version__,
            "robot": NO_ROBOT if armless else table.workspace.robot_record(), "workspace": table.workspace.to_dict(),
            "shape": list(table.shape), "formats": table.fmt.to_dict()}
    if not table.workspace.fast and not armless:
        # the arm model, complete (absent: the PUMA 560 of "robot", as in every older file)
        meta["arm"] = table.workspace.arm.to_dict()
    meta.update({k: v for k, v in table.meta.items() if k not in meta and k != "certificate"})
    meta.setdefault("seed", None)
    if certificate is not None:
        if certificate.get("table_sha256") != table_digest(table):
            raise ValueError("the certificate was computed on other table contents")
        validate_certificate(certificate, meta)
        meta["certificate"] = dict(certificate)
    else:
        kept = certificate_of(table)
        if kept is not None:
            meta["certificate"] = kept
    return meta


def table_bytes(table: FixedTable, certificate: dict | None = None) -> bytes:
    """The table file's bytes (deterministic: same table, same bytes); see :func:`table_metadata`."""
    meta = table_metadata(table, certificate)
    arrays = {"w": table.w, "theta": table.theta, "A": table.A}
    meta["checksum"] = _checksum(meta, arrays)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, arr in [("meta", np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8)),
                          *arrays.items()]:
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            ab = io.BytesIO()
            np.lib.format.write_array(ab, np.ascontiguousarray(arr), allow_pickle=False)
            zf.writestr(info, ab.getvalue())
    return buf.getvalue()


def save_table(table: FixedTable, path, certificate: dict | None = None) -> None:
    """Write the table atomically to ``path`` (.npz), with ``certificate`` if given; see the file-format comment."""
    atomic_write(path, table_bytes(table, certificate))


# -- reading: the zip directory, then the checksum, then every field against its format -------

MEMBERS = ("meta", "w", "theta", "A")
MAX_META_BYTES = 1 << 20          # the metadata JSON of any table is a few kB
ARRAY_NDIM = {"w": 2, "theta": 2, "A": 3}


def _refuse(path, msg):
    raise TableFileError(f"{path}: {msg}")


def _read_members(path: str) -> tuple[bytes, dict]:
    """The raw metadata bytes and the three arrays, each member checked in the zip directory first.

    Every member must be stored (not deflated: the format writes ZIP_STORED), no larger than
    the file, and its .npy header must declare a native integer dtype and a C-order shape
    whose byte count is exactly what the member holds -- so nothing is decompressed or
    allocated beyond the file's own size, and a declared size is never believed unread.
    """
    from fixedpoint_som.resources import BYTES_PER_LOADED_NEURON, MemoryRefused, require_memory
    try:
        st = os.stat(path)
    except OSError as exc:
        _refuse(path, f"cannot read ({exc.strerror or exc})")
    if not stat.S_ISREG(st.st_mode):
        _refuse(path, "not a regular file")
    try:
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            infos = zf.infolist()
            names = [i.filename for i in infos]
            if len(set(names)) != len(names):
                _refuse(path, "duplicate members in the table file")
            members = {n[:-4]: i for n, i in zip(names, infos) if n.endswith(".npy")}
            missing = [m for m in MEMBERS if m not in members]
            if missing:
                _refuse(path, f"not a fixedpoint_som table (missing {missing})")
            extra = sorted(set(names) - {m + ".npy" for m in MEMBERS})
            if extra:
                _refuse(path, f"not a fixedpoint_som table (unexpected member {extra[0]!r})")
            for name in MEMBERS:
                i = members[name]
                if i.compress_type != zipfile.ZIP_STORED:
                    _refuse(path, f"member {name} is compressed; a table file stores its arrays "
                                  f"uncompressed (refused without decompressing)")
                if i.compress_size != i.file_size or i.file_size > st.st_size:
                    _refuse(path, f"member {name} declares {i.file_size} bytes, more than the file holds")
            if members["meta"].file_size > MAX_META_BYTES:
                _refuse(path, f"metadata of {members['meta'].file_size} bytes (a table's is a few kB)")
            array_bytes = sum(members[m].file_size for m in MEMBERS[1:])
            headers = {m: _npy_header(path, zf, members[m], m) for m in MEMBERS}
            rows = max((headers[m][0][0] if headers[m][0] else 0) for m in ("w", "theta"))   # neurons or vertices
            require_memory(2 * array_bytes + rows * BYTES_PER_LOADED_NEURON, f"loading table {path}")
            data = {m: _npy_data(path, zf, members[m], m, *headers[m]) for m in MEMBERS}
    except (TableFileError, MemoryRefused):
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, OSError, KeyError,
            NotImplementedError, RuntimeError) as exc:
        _refuse(path, f"not a readable table file ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})")
    return data.pop("meta").tobytes(), data


def _npy_header(path, zf, info, name):
    """(shape, dtype, header bytes) of one member, refused unless it is a plain C-order integer array."""
    with zf.open(info) as f:
        major, minor = np.lib.format.read_magic(f)
        if (major, minor) == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif (major, minor) == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            _refuse(path, f"member {name}: .npy format version {major}.{minor} is not read")
        hlen = f.tell() if hasattr(f, "tell") else None
    want_ndim = 1 if name == "meta" else ARRAY_NDIM[name]
    if dtype.hasobject or dtype.kind not in "iu" or not dtype.isnative or dtype.fields is not None:
        _refuse(path, f"array {name} has dtype {dtype.str}, not a native integer type")
    if name == "meta" and dtype != np.uint8:
        _refuse(path, f"metadata has dtype {dtype.str}, expected uint8")
    if fortran or len(shape) != want_ndim or any((not isinstance(v, int)) or v < 0 for v in shape):
        _refuse(path, f"array {name} has shape {shape}{' in Fortran order' if fortran else ''}, expected "
                      f"a {want_ndim}-d C-order array")
    nbytes = math.prod(shape) * dtype.itemsize
    if hlen is None or hlen + nbytes != info.file_size:
        _refuse(path, f"array {name} declares shape {shape} ({nbytes} bytes) but its member holds "
                      f"{info.file_size - (hlen or 0)} bytes")
    return shape, dtype, hlen


def _npy_data(path, zf, info, name, shape, dtype, hlen):
    with zf.open(info) as f:
        f.read(hlen)
        nbytes = math.prod(shape) * dtype.itemsize
        buf = f.read(nbytes)
    if len(buf) != nbytes:
        _refuse(path, f"array {name} is truncated")
    return np.frombuffer(buf, dtype=dtype).reshape(shape)


def _no_constant(name):
    raise ValueError(f"{name} is not a number JSON allows")


class MetadataError(ValueError):
    """One metadata field that fails its format (the validators raise it; load_table names the file)."""


def _int(v, what, lo=None, hi=None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise MetadataError(f"{what} must be an integer, got {_short(v)}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise MetadataError(f"{what} = {v} is outside [{lo}, {hi}]")
    return v


def _num(v, what, lo=None, hi=None, positive=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MetadataError(f"{what} must be a finite number, got {_short(v)}")
    if (lo is not None and v < lo) or (hi is not None and v > hi) or (positive and not v > 0):
        raise MetadataError(f"{what} = {v!r} is outside {'(0' if positive else '[' + str(lo)}, {hi}]")
    return float(v)


def _list(v, what, n=None) -> list:
    if not isinstance(v, list) or (n is not None and len(v) != n):
        raise MetadataError(f"{what} must be a list of {n} entries, got {_short(v)}")
    return v


def _keys(d, what, required, optional=()) -> dict:
    if not isinstance(d, dict):
        raise MetadataError(f"{what} must be an object, got {_short(d)}")
    missing = [k for k in required if k not in d]
    if missing:
        raise MetadataError(f"{what} lacks {missing[0]!r}")
    extra = sorted(set(d) - set(required) - set(optional))
    if extra:
        raise MetadataError(f"{what} has an unknown field {extra[0]!r}")
    return d


def _short(v) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


MAX_LENGTH_M = 10.0            # every length of the arm and the cube, metres
MAX_ANGLE = 4 * math.pi        # every joint limit and joint-format end, radians
MAX_CHECK_GRID = 65            # the limit check walks check_grid^3 points (default 41)


def validate_arm(v, meta) -> None:
    """``arm`` (any arm but the PUMA's closed form): a complete, valid ArmModel record, the workspace's arm."""
    from fixedpoint_som.robot import ArmError, ArmModel
    if not isinstance(v, dict):
        raise MetadataError(f"arm must be an object, got {_short(v)}")
    try:
        ArmModel.from_dict(v)
    except ArmError as exc:
        raise MetadataError(f"arm: {exc}") from None
    if not isinstance(meta.get("workspace"), dict) or meta["workspace"].get("arm") != v:
        raise MetadataError("the arm record does not match the workspace's arm")


def validate_robot(v, meta) -> None:
    """``robot``: the PUMA 560 geometry (finite lengths up to 10 m) and three joint limits lo < hi,
    or (any other arm) the arm's record."""
    if isinstance(v, dict) and v.get("model") == "arm":
        validate_arm(v, meta)
        return
    if v == NO_ROBOT:
        ws = meta.get("workspace")
        if not (isinstance(ws, dict) and ws.get("armless") is True) or "arm" in meta:
            raise MetadataError("robot 'none' belongs to a cube without an arm (workspace.armless)")
        return
    _keys(v, "robot", ("model", "d1", "a2", "d3", "a3", "d4", "qlim"))
    if v["model"] != "puma560":
        raise MetadataError(f"unknown robot model {_short(v['model'])}")
    for k in ("d1", "a2", "d3", "a3", "d4"):
        _num(v[k], f"robot.{k}", -MAX_LENGTH_M, MAX_LENGTH_M)
    if not v["a2"] > 0 or not math.hypot(v["a3"], v["d4"]) > 0:
        raise MetadataError("robot: the upper arm a2 and the forearm |(a3, d4)| must be positive")
    for i, q in enumerate(_list(v["qlim"], "robot.qlim", 3)):
        lo, hi = (_num(x, f"robot.qlim[{i}]", -MAX_ANGLE, MAX_ANGLE) for x in _list(q, f"robot.qlim[{i}]", 2))
        if not lo < hi:
            raise MetadataError(f"robot.qlim[{i}] = [{lo}, {hi}] is empty")


def validate_workspace(v, meta) -> None:
    """``workspace``: a finite cube within 10 m, a known configuration, finite margins, a small check grid."""
    from fixedpoint_som.robot.kinematics import CONFIGS
    if isinstance(v, dict) and v.get("armless") is not None:      # a cube without an arm (issue 16)
        _keys(v, "workspace", ("centre", "edge", "config", "arm", "armless"))
        for i, c in enumerate(_list(v["centre"], "workspace.centre", 3)):
            _num(c, f"workspace.centre[{i}]", -MAX_LENGTH_M, MAX_LENGTH_M)
        _num(v["edge"], "workspace.edge", hi=MAX_LENGTH_M, positive=True)
        if v["armless"] is not True or v["config"] is not None or v["arm"] is not None:
            raise MetadataError("a cube without an arm has armless true, no config and no arm")
        if meta.get("robot") != NO_ROBOT or "arm" in meta:
            raise MetadataError("a cube without an arm needs robot 'none' and no arm record")
        return
    if isinstance(v, dict) and v.get("arm") is not None:     # any arm but the PUMA's closed form
        _keys(v, "workspace", ("centre", "edge", "config", "arm", "limit_margin", "check_grid", "posture",
                               "kappa_max", "prismatic_margin"))
        for i, c in enumerate(_list(v["centre"], "workspace.centre", 3)):
            _num(c, f"workspace.centre[{i}]", -MAX_LENGTH_M, MAX_LENGTH_M)
        _num(v["edge"], "workspace.edge", hi=MAX_LENGTH_M, positive=True)
        if v["config"] is not None:
            raise MetadataError("workspace.config is the PUMA's; an arm's workspace has a posture")
        for i, q in enumerate(_list(v["posture"], "workspace.posture", 3)):
            _num(q, f"workspace.posture[{i}]", -MAX_LENGTH_M, MAX_LENGTH_M)
        _num(v["limit_margin"], "workspace.limit_margin", 0.0, math.pi)
        _num(v["prismatic_margin"], "workspace.prismatic_margin", 0.0, MAX_LENGTH_M)
        _num(v["kappa_max"], "workspace.kappa_max", 1.0, 1e12)
        _int(v["check_grid"], "workspace.check_grid", 2, MAX_CHECK_GRID)
        if meta.get("arm") != v["arm"] or meta.get("robot") != v["arm"]:
            raise MetadataError("the arm record does not match the workspace's arm")
        return
    _keys(v, "workspace", ("centre", "edge", "config", "robot", "shoulder_margin", "elbow_margin",
                           "limit_margin", "check_grid"))
    for i, c in enumerate(_list(v["centre"], "workspace.centre", 3)):
        _num(c, f"workspace.centre[{i}]", -MAX_LENGTH_M, MAX_LENGTH_M)
    _num(v["edge"], "workspace.edge", hi=MAX_LENGTH_M, positive=True)
    if v["config"] not in CONFIGS:
        raise MetadataError(f"workspace.config {_short(v['config'])} is none of {', '.join(CONFIGS)}")
    for k in ("shoulder_margin", "elbow_margin"):
        _num(v[k], f"workspace.{k}", 0.0, MAX_LENGTH_M)
    _num(v["limit_margin"], "workspace.limit_margin", 0.0, math.pi)
    _int(v["check_grid"], "workspace.check_grid", 2, MAX_CHECK_GRID)
    validate_robot(v["robot"], meta)
    if v["robot"] != meta.get("robot"):
        raise MetadataError("workspace.robot differs from robot")


def validate_shape(v, meta) -> None:
    """``shape``: three integers >= 2 with N <= 2^31."""
    for i, n in enumerate(_list(v, "shape", 3)):
        _int(n, f"shape[{i}]", 2, 2 ** 31)
    if math.prod(v) > 2 ** 31:
        raise MetadataError(f"shape {v} has more than 2^31 neurons")


def _validate_fixed(d, what, bits, signed=False) -> None:
    _keys(d, what, ("bits", "signed", "scale", "offset"))
    if _int(d["bits"], f"{what}.bits") != bits:
        raise MetadataError(f"{what}.bits = {d['bits']} differs from the table's {bits}")
    if d["signed"] is not signed:
        raise MetadataError(f"{what} must be {'signed' if signed else 'unsigned'}")
    _num(d["scale"], f"{what}.scale", positive=True)
    _num(d["offset"], f"{what}.offset")


def table_joints_of(meta) -> int:
    """k of a table file's metadata: the number of the arm record's ``table_joints`` (absent: 3)."""
    ws = meta.get("workspace")
    arm = ws.get("arm") if isinstance(ws, dict) else None
    tj = arm.get("table_joints") if isinstance(arm, dict) else None
    return len(tj) if isinstance(tj, list) else 3


def validate_formats(v, meta) -> None:
    """``formats``: r_w, r_theta, r_A in 2..32; three unsigned r_w-bit position formats that tile the
    cube of ``workspace`` end to end; k (:func:`table_joints_of`) unsigned r_theta-bit joint formats within
    +-4 pi; k gain fraction-bit counts in [-62, 62] (2^s must be an int64)."""
    from fixedpoint_som.formats.fixedpoint import MAX_BITS
    _keys(v, "formats", ("r_w", "r_theta", "r_A", "positions", "joints", "gain_shift"))
    rw, rth, _ = (_int(v[k], f"formats.{k}", 2, MAX_BITS) for k in ("r_w", "r_theta", "r_A"))
    pos = _list(v["positions"], "formats.positions", 3)
    for a, f in enumerate(pos):
        _validate_fixed(f, f"formats.positions[{a}]", rw)
    ws = meta.get("workspace")
    if isinstance(ws, dict):
        scale = ws["edge"] / ((1 << rw) - 1)
        for a, f in enumerate(pos):
            origin = ws["centre"][a] - ws["edge"] / 2.0
            if not (math.isclose(f["scale"], scale, rel_tol=1e-9) and
                    math.isclose(f["offset"], origin, rel_tol=1e-9, abs_tol=1e-12)):
                raise MetadataError(f"formats.positions[{a}] does not span the workspace cube "
                                    f"(offset {f['offset']!r}, scale {f['scale']!r}; the cube needs "
                                    f"{origin!r}, {scale!r})")
    k = table_joints_of(meta)
    for i, f in enumerate(_list(v["joints"], "formats.joints", k)):
        _validate_fixed(f, f"formats.joints[{i}]", rth)
        top = f["offset"] + f["scale"] * ((1 << rth) - 1)
        if not (abs(f["offset"]) <= MAX_ANGLE and math.isfinite(top) and abs(top) <= MAX_ANGLE):
            raise MetadataError(f"formats.joints[{i}] spans [{f['offset']!r}, {top!r}] rad, beyond +-4 pi")
    for i, s in enumerate(_list(v["gain_shift"], "formats.gain_shift", k)):
        _int(s, f"formats.gain_shift[{i}]", -62, 62)


def validate_source(v, meta) -> None:
    """``source``: how the table was made, converged (section 4) or learned (issue 3)."""
    if v not in ("converged", "learned"):
        raise MetadataError(f"source {_short(v)} is neither converged nor learned")


def validate_seed(v, meta) -> None:
    """``seed``: None or a non-negative integer."""
    if v is not None:
        _int(v, "seed", 0, 2 ** 64)


def validate_package_version(v, meta) -> None:
    """``package_version``: the writer's version text (provenance only)."""
    if not isinstance(v, str) or len(v) > 64:
        raise MetadataError(f"package_version must be a short text, got {_short(v)}")


def validate_learning(v, meta) -> None:
    """``learning``, ``schedule``, ``density``: a learned table's training record (provenance only,
    never read back): an object."""
    if not isinstance(v, dict):
        raise MetadataError(f"a training record must be an object, got {_short(v)}")


REDUNDANCY_KEYS = ("criterion", "gain", "joints", "seed", "unconverged", "neighbour_step_rad")
LEARNED_REDUNDANCY_KEYS = ("criterion", "learned", "joints")     # fixedpoint_som.learning's record (Learner.table)
LEARNED_RULES = ("changed (2.4)",)


def validate_redundancy(v, meta) -> None:
    """``redundancy``: how a redundant arm's k-joint table chose its postures (fixedpoint_som.redundancy): the
    criterion's name, the gain rule, the table's joints (as the arm record's ``table_joints``), the seed posture
    (k values), the neurons whose criterion was still descending, the largest joint step between neighbours.  A
    learned table's record (``learned``: the rule, the changed (2.4)) has the criterion and the joints alone."""
    learned = isinstance(v, dict) and "learned" in v
    _keys(v, "redundancy", LEARNED_REDUNDANCY_KEYS if learned else REDUNDANCY_KEYS)
    if learned and v["learned"] not in LEARNED_RULES:
        raise MetadataError(f"redundancy.learned must be one of {', '.join(LEARNED_RULES)}, got {_short(v['learned'])}")
    for k in ("criterion",) if learned else ("criterion", "gain"):
        if not isinstance(v[k], str) or not 0 < len(v[k]) <= 64:
            raise MetadataError(f"redundancy.{k} must be a short text")
    k = table_joints_of(meta)
    ws = meta.get("workspace")
    arm = ws.get("arm") if isinstance(ws, dict) else None
    if k == 3 or not isinstance(arm, dict) or v["joints"] != arm.get("table_joints"):
        raise MetadataError("redundancy.joints differ from the arm's table joints")
    if learned:
        return
    for i, q in enumerate(_list(v["seed"], "redundancy.seed", k)):
        _num(q, f"redundancy.seed[{i}]", -MAX_LENGTH_M - MAX_ANGLE, MAX_LENGTH_M + MAX_ANGLE)
    _int(v["unconverged"], "redundancy.unconverged", 0, 2 ** 31)
    _num(v["neighbour_step_rad"], "redundancy.neighbour_step_rad", 0.0, 1e6)


MAX_OBSTACLE_FIELDS = 1000


def validate_blocked(v, meta) -> None:
    """``blocked``: the neurons of a table built with obstacles whose cell lets a link meet one (the lookup's
    STATUS_BLOCKED; core.blocked_record): the bitmap (N bits of hex, zero padding) and its count, the obstacles
    (objects with a ``kind``) and the link capsules' radii (m).  Only a k-joint table built with obstacles has it."""
    _keys(v, "blocked", BLOCKED_KEYS)
    if not isinstance(meta.get("redundancy"), dict):
        raise MetadataError("blocked neurons belong to a redundant arm's table (its redundancy record)")
    N = math.prod(parse_shape(meta["shape"]))
    try:
        blocked_flags(v, N)
    except ValueError as exc:
        raise MetadataError(str(exc)) from None
    obs = _list(v["obstacles"], "blocked.obstacles")
    if not 0 < len(obs) <= MAX_OBSTACLE_FIELDS or not all(isinstance(o, dict) and isinstance(o.get("kind"), str)
                                                          for o in obs):
        raise MetadataError(f"blocked.obstacles must be 1 to {MAX_OBSTACLE_FIELDS} objects with a kind")
    radii = _list(v["radii"], "blocked.radii")
    if not radii:
        raise MetadataError("blocked.radii must list the link capsules' radii")
    for i, r in enumerate(radii):
        _num(r, f"blocked.radii[{i}]", 0.0, MAX_LENGTH_M)


def _fixed_field(expected):
    def check(v, meta):
        if v != expected or type(v) is not type(expected):
            raise MetadataError(f"unexpected value {_short(v)}")
    return check


# One entry per metadata field: name -> (required, validator(value, meta)).  Validators run in
# this order (robot before workspace before formats) on a checksum-valid file and raise
# MetadataError; a field without an entry is refused.  A new field is one new entry here.
FIELD_VALIDATORS = {
    "format": (True, _fixed_field(FILE_MAGIC)),
    "version": (True, _fixed_field(FILE_VERSION)),
    "checksum": (True, lambda v, meta: None),          # verified before the validators run
    "robot": (True, validate_robot),
    "workspace": (True, validate_workspace),
    "shape": (True, validate_shape),
    "formats": (True, validate_formats),
    "source": (False, validate_source),
    "seed": (False, validate_seed),
    "package_version": (False, validate_package_version),
    "kind": (False, _fixed_field("llm")),   # the llm path; vertex kinds branch off before (table.kinds)
    "learning": (False, validate_learning),
    "schedule": (False, validate_learning),
    "density": (False, validate_learning),
    "steps_done": (False, lambda v, meta: _int(v, "steps_done", 0)),
    "arm": (False, validate_arm),
    "log": (False, validate_learning),       # a table learned from a robot log: its record (issue 16)
    "headroom": (False, lambda v, meta: _num(v, "headroom", 0.0, 2 * math.pi)),   # relearning's joint margin, rad
    "certificate": (False, validate_certificate),   # the certified bounds of these contents (see above)
    "redundancy": (False, validate_redundancy),     # a redundant arm's table: how its postures were chosen
    "blocked": (False, validate_blocked),           # its neurons whose cell lets a link meet an obstacle
}


def validate_metadata(meta: dict, fields: dict | None = None) -> None:
    """Every field of a table file's metadata against its format (:data:`FIELD_VALIDATORS`, or ``fields``:
    a table kind's variant of it, see :func:`fixedpoint_som.table.kinds.vertex_from_file`)."""
    fields = FIELD_VALIDATORS if fields is None else fields
    unknown = sorted(set(meta) - set(fields))
    if unknown:
        raise MetadataError(f"unknown metadata field {unknown[0]!r}")
    for name, (required, check) in fields.items():
        if name not in meta:
            if required:
                raise MetadataError(f"metadata lacks {name!r}")
            continue
        check(meta[name], meta)


def _check_codes(path, name, a, lo, hi) -> None:
    if a.size and (int(a.min()) < lo or int(a.max()) > hi):
        bad = int(a.min()) if int(a.min()) < lo else int(a.max())
        _refuse(path, f"array {name} holds code {bad}, outside its declared format [{lo}, {hi}]")


def validate_arrays(path, fmt: TableFormat, shape, arrays: dict) -> None:
    """Shapes and dtypes of the declared lattice and formats, and every code inside its format.

    With the codes proven inside the declared formats, the accumulator bound that
    :func:`fixedpoint_som.table.accumulator_bits` derives from the formats holds for
    every lookup of the table.
    """
    N, k = math.prod(shape), fmt.k
    w, th, A = arrays["w"], arrays["theta"], arrays["A"]
    if w.shape != (N, 3) or th.shape != (N, k) or A.shape != (N, k, 3):
        _refuse(path, f"array shapes do not match the lattice {tuple(shape)}")
    for name, a, dt in (("w", w, fmt.w_dtype), ("theta", th, fmt.theta_dtype), ("A", A, fmt.A_dtype)):
        if a.dtype != dt:
            _refuse(path, f"array {name} has dtype {a.dtype}, expected {np.dtype(dt)}")
    _check_codes(path, "w", w, 0, (1 << fmt.r_w) - 1)
    _check_codes(path, "theta", th, 0, (1 << fmt.r_theta) - 1)
    _check_codes(path, "A", A, -(1 << (fmt.r_A - 1)), (1 << (fmt.r_A - 1)) - 1)


def load_table(path) -> FixedTable:
    """Read, verify and validate a table file; raises :class:`TableFileError` with a one-line reason.

    In order: the zip directory (members stored, sizes within the file), each .npy header
    (a native integer array whose declared size is what the member holds), the memory
    needed, the metadata JSON, magic and version, the checksum (integrity), then every
    metadata field against its format (:data:`FIELD_VALIDATORS`) and every array against
    the declared lattice and formats (:func:`validate_arrays`): a checksum proves the
    file is intact, not that it is valid -- anyone can compute one.
    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        raise TableFileError(f"{path}: no such file")
    register_input(path)
    try:
        with open(path, "rb") as fh:
            if os.path.isfile(path) and fh.read(4) != b"PK\x03\x04":
                raise TableFileError(f"{path}: not a table file (a table is an .npz archive written by fpsom "
                                     f"build, train or optimize --write-table)")
    except OSError as exc:
        raise TableFileError(f"{path}: cannot read ({exc.strerror})") from None
    raw_meta, arrays = _read_members(path)
    try:
        meta = json.loads(raw_meta.decode("utf-8"), parse_constant=_no_constant)
    except (ValueError, RecursionError):
        raise TableFileError(f"{path}: corrupt metadata") from None
    if not isinstance(meta, dict) or meta.get("format") != FILE_MAGIC:
        raise TableFileError(f"{path}: not a fixedpoint_som table file")
    if meta.get("version") != FILE_VERSION or type(meta.get("version")) is not int:
        raise TableFileError(f"{path}: table file version {_short(meta.get('version'))}, this tool reads "
                             f"version {FILE_VERSION}")
    try:
        ok = meta.get("checksum") == _checksum(meta, arrays)
    except (TypeError, ValueError, RecursionError):
        ok = False
    if not ok:
        raise TableFileError(f"{path}: checksum mismatch (the file is corrupt or was edited)")
    kind = meta["kind"] if "kind" in meta else FixedTable.kind   # no kind field: the paper's table
    reader = TABLE_TYPES.get(kind) if isinstance(kind, str) else None
    if reader is None:
        raise TableFileError(f"{path}: unknown table kind {_short(kind)} (this tool reads "
                             f"{', '.join(TABLE_TYPES)})")
    return reader(path, meta, arrays)


def llm_from_file(path, meta: dict, arrays: dict) -> FixedTable:
    """The FixedTable of a verified table file's metadata and arrays (TableFileError on bad metadata)."""
    try:
        validate_metadata(meta)
        ws = Workspace.from_dict(meta["workspace"])
        if meta.get("arm") != (None if ws.fast or ws.arm is None else ws.arm.to_dict()):
            raise ValueError("the arm record does not match the workspace's arm")
        fmt = TableFormat.from_dict(meta["formats"])
        shape = parse_shape(meta["shape"])
    except (MetadataError, KeyError, TypeError, ValueError, WorkspaceError) as exc:
        raise TableFileError(f"{path}: invalid metadata ({exc})") from None
    if fmt.k == 3 and not FORMATS_NOT_FROM_WORKSPACE & set(meta):   # k > 3: the entries' own (see above)
        validate_formats_for_workspace(path, fmt, ws)
    validate_arrays(path, fmt, shape, arrays)
    extra = {k: v for k, v in meta.items() if k not in ("format", "version", "robot", "workspace",
                                                         "shape", "formats", "checksum", "kind", "arm")}
    try:
        tb = FixedTable(ws, shape, fmt, arrays["w"], arrays["theta"], arrays["A"], extra)
    except ValueError as exc:
        raise TableFileError(f"{path}: {exc}") from None
    if extra.get("source") == "converged" and not tb.grid:
        _refuse(path, "a converged table's prototypes must form its lattice (strictly increasing codes "
                      "along each axis); these do not")
    return tb


def _vertex_from_file(path, meta, arrays):
    from .kinds import vertex_from_file      # the vertex kinds validate their own layout
    return vertex_from_file(path, meta, arrays)


def _table_types() -> dict:
    from .kinds import VERTEX_KINDS
    return {FixedTable.kind: llm_from_file, **{k: _vertex_from_file for k in VERTEX_KINDS}}


TABLE_TYPES = _table_types()
"""The reader of each table kind's file (the ``kind`` field; absent: the paper's table): kind -> reader."""


# Tables whose joint formats and gain shifts are not the workspace's own: learned from a robot log
# (the logged joint ranges, learning.log_format) or widened for relearning (learning.relearn's
# headroom).  Their formats still pass validate_formats (finite spans within +-4 pi, shifts within
# +-62) and every stored code is checked inside them, so the kernels' bounds hold.
FORMATS_NOT_FROM_WORKSPACE = frozenset({"log", "headroom"})


def validate_formats_for_workspace(path, fmt: TableFormat, ws: Workspace) -> None:
    """The joint formats and gain shifts are the ones the workspace determines (core.TableFormat).

    Every format depends only on the workspace and (r_w, r_theta, r_A), for built and learned
    tables alike, so the declared ones must be those :meth:`TableFormat.for_workspace` derives
    (scales and offsets to a relative 1e-9, for other platforms' last bits of libm).
    """
    want = TableFormat.for_workspace(ws, fmt.r_w, fmt.r_theta, fmt.r_A)
    for i, (f, g) in enumerate(zip(fmt.joints, want.joints)):
        if not (math.isclose(f.scale, g.scale, rel_tol=1e-9) and
                math.isclose(f.offset, g.offset, rel_tol=1e-9, abs_tol=1e-12)):
            _refuse(path, f"invalid metadata (formats.joints[{i}] is not the joint format of the workspace: "
                          f"offset {f.offset!r}, scale {f.scale!r}; the workspace gives {g.offset!r}, "
                          f"{g.scale!r})")
    if tuple(fmt.gain_shift) != tuple(want.gain_shift):
        _refuse(path, f"invalid metadata (formats.gain_shift {list(fmt.gain_shift)} is not the workspace's "
                      f"{list(want.gain_shift)})")


def table_info(path) -> dict:
    """What a table file holds, without using it: kind, arm, workspace, formats, sizes, provenance, checksum.

    Loads and verifies the file (:func:`load_table`).  ``formats`` has one row per stored
    quantity (w per axis, Theta per joint, A per joint row): bits, signed, the code's
    meaning ``offset + scale * q`` with its unit, and the numpy dtype.  Arm and kind come from
    the metadata when present; absent, ``puma560`` and ``llm`` (the linear local map of (4.1)).
    """
    path = os.fspath(path)
    tb = load_table(path)
    with np.load(path, allow_pickle=False) as z:
        checksum = json.loads(bytes(z["meta"].astype(np.uint8)).decode("utf-8")).get("checksum")
    f = tb.fmt
    rows = f.format_rows()
    meta = dict(tb.meta)
    meta.pop("certificate", None)
    blk = meta.pop("blocked", None)
    return {"certificate": certificate_of(tb), "file": path, "file_bytes": os.path.getsize(path), "checksum_sha256": checksum,
            "kind": tb.kind, "arm": "none" if tb.workspace.arm is None else tb.workspace.arm.name,
            "source": meta.get("source"), "seed": meta.get("seed"), "package_version": meta.get("package_version"),
            "workspace": tb.workspace.to_dict(), "shape": list(tb.shape), "N": tb.N,
            "r_w": f.r_w, "r_theta": f.r_theta, "r_A": f.r_A if f.stores_A else None,
            "bits_per_neuron": f.bits_per_neuron,
            "storage_bits": tb.storage_bits, "storage_bytes": (tb.storage_bits + 7) // 8,
            "array_bytes": int(tb.w.nbytes + tb.theta.nbytes + tb.A.nbytes), "formats": rows,
            "metadata": {k: v for k, v in meta.items() if k not in ("kind", "arm", "source", "seed", "package_version")}} \
        | ({} if blk is None else {"blocked": {"neurons": blk["neurons"], "of": tb.N, "obstacles": blk["obstacles"],
                                               "radii_m": blk["radii"]}})
