"""File I/O shared by the stages: atomic writes (every file the tool writes is either complete or
absent), the outputs transaction of a command, and the reader of x,y,z point files.

Outputs
-------
``atomic_write(path, data)`` writes a temporary file beside the target, fsyncs it and renames
it over the target, so the target is complete or untouched.  The target is resolved first:

* a symlink is written *through*: its final target is replaced, the link itself stays;
* an existing regular file keeps its permission bits (and, for root, its owner);
* an existing character device or FIFO (``/dev/null``, ``/dev/stdout``, a named pipe) is
  written into, never replaced; a directory, block device or socket is refused;
* a file that is the same file as an input of the command (same device and inode, so
  through symlinks and hard links too) is refused, and so are two outputs naming one file.

A command runs inside an :class:`OutputsTransaction` (the CLI opens one per command and
declares the files its options name, :func:`declare_output`): there ``atomic_write`` to a
declared output only checks and *stages* it (writes elsewhere -- a library's scratch files
that a compiler reads back -- happen at once), inputs are registered as they
are read (:func:`register_input`; :func:`read_text` and the table loader do it), and
:meth:`OutputsTransaction.commit` writes everything at the end -- first every temporary
file (any failure removes them all: no output is written), then the renames.  A command
that fails writes none of its outputs.  ``-`` as an output path means standard output in
a transaction.

Point files
-----------
One point per line, three values separated by commas, semicolons or whitespace (a line with a
comma or semicolon is split on those, as CSV, else on whitespace).  Blank lines and lines
starting with ``#`` are skipped; so is the first other line when none of its fields is a
number and each looks like a column name (a header such as ``x,y,z``; ``0.0x`` is not one).
Values are numbers (metres), or integers for raw codes; NaN and infinite coordinates are
refused.  Any other line is an error naming its line number.

The kernel cache
----------------
numba keeps each compiled kernel in ``__pycache__`` beside its source (or in ``NUMBA_CACHE_DIR``):
an index per kernel and one data file per specialisation.  The files are written atomically, but an
index's read-modify-write is not, so two processes saving different specialisations of one kernel at
once (two ``sweep --workers``, two commands, two test workers) could lose an entry or point one
signature at the other's data.  :func:`lock_numba_cache` (installed when the formats stage, the first
with kernels, is imported) holds an advisory file lock beside the index while an entry is read or written.
"""
from __future__ import annotations

import contextvars
import csv
import math
import os
import re
import stat
import sys
import tempfile


class OutputError(OSError):
    """An output path the tool refuses to write (the message names it and why)."""


_TX: contextvars.ContextVar = contextvars.ContextVar("fpsom_outputs", default=None)


def _file_id(path):
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino)


def resolve_output(path) -> tuple[str, str, os.stat_result | None]:
    """(target, kind, stat) of an output path; kind is ``new``, ``regular`` or ``stream``.

    Symlinks are followed to their final target; a directory, block device or socket is an
    :class:`OutputError`, and so is a missing directory.
    """
    path = os.fspath(path)
    target = os.path.realpath(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        d = os.path.dirname(target)
        if not os.path.isdir(d):
            raise OutputError(f"{path}: directory {os.path.dirname(os.path.abspath(path))} does not exist") \
                from None
        return target, "new", None
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
    if stat.S_ISREG(st.st_mode):
        return target, "regular", st
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return target, "stream", st
    what = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
    raise OutputError(f"{path}: is {what}; refusing to replace it")


def _temp_beside(target: str, data: bytes, st) -> str:
    d = os.path.dirname(target)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=d)
    try:
        if st is not None:                       # keep the existing file's mode (and owner, if we may)
            os.fchmod(fd, stat.S_IMODE(st.st_mode))
            if os.geteuid() == 0 and (st.st_uid, st.st_gid) != (os.geteuid(), os.getegid()):
                try:
                    os.fchown(fd, st.st_uid, st.st_gid)
                except OSError:
                    pass
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)        # mkstemp's 0600 -> what open() would give
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _discard(tmp)
        raise
    return tmp


def _discard(tmp: str) -> None:
    """Remove a temporary file after a failed write (gone already: nothing to do)."""
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _sync_dir(d: str) -> None:
    try:                                         # make the rename itself durable
        dfd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def _as_bytes(data) -> bytes:
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)


def _write_stream(target: str, data: bytes) -> None:
    with open(target, "wb") as fh:               # a device or FIFO: written into, never replaced
        fh.write(data)


def atomic_write(path, data) -> None:
    """Write ``data`` (bytes or str, UTF-8) to ``path`` atomically (see the module docstring).

    Inside an :class:`OutputsTransaction` a write to a declared output is checked and
    staged, and happens at the transaction's commit; any other write (a library's scratch
    file) happens now.  An interrupted write leaves no partial file under the
    final name (a SIGKILL may leave a ``.tmp-*`` file beside it).  A new file gets the
    permissions ``open()`` would give (0666 less the umask); an existing one keeps its own.
    """
    tx = _TX.get()
    if tx is not None and tx.claims(path):
        tx.stage(path, data)
        return
    target, kind, st = resolve_output(path)
    data = _as_bytes(data)
    if kind == "stream":
        _write_stream(target, data)
        return
    tmp = _temp_beside(target, data, st)
    try:
        os.replace(tmp, target)
    except BaseException:
        _discard(tmp)
        raise
    _sync_dir(os.path.dirname(target))


def write_stdout(data) -> None:
    """``data`` to standard output: staged in a running :class:`OutputsTransaction`, else written now."""
    tx = _TX.get()
    if tx is not None:
        tx.stage("-", data)
        return
    if isinstance(data, str):
        sys.stdout.write(data)
        sys.stdout.flush()
    else:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()


def declare_output(path) -> None:
    """Declare ``path`` an output of the running command (no-op outside a transaction):
    writes to it are then staged until the commit.  Raises :class:`OutputError` for a path
    that can never be written (missing directory, a directory, a block device)."""
    tx = _TX.get()
    if tx is not None:
        tx.declare(path)
    elif path is not None and os.fspath(path) != "-":
        resolve_output(path)


def register_input(path) -> None:
    """Record ``path`` as an input of the running command (no-op outside a transaction)."""
    tx = _TX.get()
    if tx is not None and path is not None and os.fspath(path) != "-":
        tx.add_input(path)


class OutputsTransaction:
    """Every output of one command, checked when staged and written together at :meth:`commit`.

    Use ``with tx.active(): ...`` to route :func:`atomic_write` and :func:`register_input`
    of the running code to this transaction; call :meth:`commit` when the command has
    succeeded.  Outputs never committed are simply dropped (nothing was written).
    """

    def __init__(self, stdout=None):
        self.inputs: dict = {}       # (dev, ino) -> the path as given
        self.staged: list = []       # (path, target, kind, data)
        self.declared: set = set()   # resolved targets of the command's own outputs
        self.stdout = stdout

    def declare(self, path) -> None:
        """Make ``path`` one of the command's outputs (checked now: :func:`resolve_output`)."""
        path = os.fspath(path)
        if path != "-":
            target = resolve_output(path)[0]
            if target in self.declared:
                raise OutputError(f"{path}: two outputs of this command name the same file")
            self.declared.add(target)

    def claims(self, path) -> bool:
        """Whether a write to ``path`` is one of the declared outputs (or standard output)."""
        path = os.fspath(path)
        return path == "-" or os.path.realpath(path) in self.declared

    def add_input(self, path) -> None:
        path = os.fspath(path)
        fid = _file_id(path)
        if fid is not None:
            self.inputs.setdefault(fid, path)
        else:
            self.inputs.setdefault(("path", os.path.realpath(path)), path)

    def _check(self, path: str, target: str, kind: str, st) -> None:
        fid = (st.st_dev, st.st_ino) if st is not None else ("path", target)
        if kind != "stream" and fid in self.inputs:
            raise OutputError(f"{path}: is the same file as the input {self.inputs[fid]}; refusing to "
                              f"overwrite an input (write to another file)")
        for other, t2, k2, _ in self.staged:
            if t2 == target and other != "-":
                raise OutputError(f"{path}: two outputs of this command name the same file ({other})")

    def stage(self, path, data) -> None:
        """Check an output now (it raises :class:`OutputError`) and keep its data for the commit."""
        path = os.fspath(path)
        data = _as_bytes(data)
        if path == "-":
            self.staged.append(("-", "-", "stdout", data))
            return
        target, kind, st = resolve_output(path)
        self._check(path, target, kind, st)
        self.staged.append((path, target, kind, data))

    def active(self):
        """Context manager: route this context's output writes to the transaction."""
        tx = self

        class _Active:
            def __enter__(self_):
                self_.token = _TX.set(tx)
                return tx

            def __exit__(self_, *exc):
                _TX.reset(self_.token)
                return False
        return _Active()

    def commit(self) -> None:
        """Write every staged output: all temporary files first (any failure: none is written), then
        the renames, the device and FIFO writes and standard output, in staging order."""
        staged, self.staged = self.staged, []
        temps = {}
        try:
            for i, (path, target, kind, data) in enumerate(staged):
                if kind in ("new", "regular"):
                    target2, kind2, st = resolve_output(path)       # re-checked: it may have changed
                    self._check(path, target2, kind2, st)
                    if kind2 == "stream":
                        staged[i] = (path, target2, kind2, data)
                        continue
                    temps[i] = (_temp_beside(target2, data, st), target2)
        except BaseException:
            for tmp, _ in temps.values():
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
            raise
        out = self.stdout
        for i, (path, target, kind, data) in enumerate(staged):
            if i in temps:
                tmp, tgt = temps[i]
                os.replace(tmp, tgt)
                _sync_dir(os.path.dirname(tgt))
            elif kind == "stream":
                _write_stream(target, data)
            elif kind == "stdout":
                stream = out or sys.stdout
                stream.flush()
                if hasattr(stream, "buffer"):
                    stream.buffer.write(data)
                    stream.buffer.flush()
                else:
                    stream.write(data.decode("utf-8", "replace"))
                    stream.flush()


class PointsError(ValueError):
    """A point file that cannot be used; ``line`` is its 1-based line number (None: the whole file)."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message if line is None else f"line {line}: {message}")
        self.line = line
        self.reason = message


class NoPoints(PointsError):
    """A point file without a single point."""


def read_text(path) -> str:
    """The UTF-8 text of ``path`` (registered as an input); an unreadable file is a :class:`PointsError`."""
    from fixedpoint_som.resources import require_memory
    register_input(path)
    try:
        with open(path, encoding="utf-8") as fh:
            if os.path.isfile(path):
                require_memory(os.fstat(fh.fileno()).st_size * BYTES_PER_TEXT_BYTE, f"reading {path}")
            return fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise PointsError(f"{path}: cannot read ({exc.__class__.__name__}: {exc})") from None


BYTES_PER_TEXT_BYTE = 24   # a point line of >= 6 characters becomes 3 Python floats in a list (160 B)
_HEADER_FIELD = re.compile(r"[A-Za-z_][A-Za-z0-9_ ()\[\]/.-]*")


def _quote(line: str, limit: int = 60) -> str:
    """``line`` quoted for an error message, shortened to about ``limit`` characters."""
    return repr(line) if len(line) <= limit else repr(line[:limit]) + f"... ({len(line)} characters)"


def _fields(line: str) -> list[str]:
    if "," in line or ";" in line:
        return [p.strip() for p in next(csv.reader([line.replace(";", ",")]))]
    return line.split()


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _is_header(parts) -> bool:
    return bool(parts) and all(_HEADER_FIELD.fullmatch(p) and not _is_number(p) for p in parts)


def read_points(source, integers: bool = False, columns: int = 3):
    """(m, columns) points from a point file (see the module docstring): float64 metres, or int64 codes.

    ``columns`` is the number of values per line (3: x,y,z; a robot log has 6: q1,q2,q3,x,y,z).

    ``source`` is a path or an open text stream (e.g. ``sys.stdin``).  Raises
    :class:`PointsError` (one line, with the line number) or :class:`NoPoints`.
    """
    import numpy as np
    from fixedpoint_som.resources import require_memory
    text = source.read() if hasattr(source, "read") else read_text(source)
    require_memory(len(text) * BYTES_PER_TEXT_BYTE, "parsing the input points")
    kind = "integers" if integers else "numbers"
    rows = []
    first = True
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        try:
            parts = _fields(line)
        except csv.Error:
            raise PointsError(f"not {kind}: {_quote(line)}", lineno) from None
        if first and _is_header(parts):
            first = False
            continue  # header: column names such as x,y,z
        first = False
        if len(parts) != columns:
            raise PointsError(f"expected {columns} values, got {len(parts)}", lineno)
        try:
            vals = [int(p) for p in parts] if integers else [float(p) for p in parts]
        except ValueError:
            raise PointsError(f"not {kind}: {_quote(line)}", lineno) from None
        if not integers and not all(math.isfinite(v) for v in vals):
            raise PointsError(f"NaN or infinite coordinate: {_quote(line)}", lineno)
        rows.append(vals)
    if not rows:
        raise NoPoints("no input points")
    try:
        return np.array(rows, dtype=np.int64 if integers else np.float64)
    except OverflowError:
        raise PointsError("an integer code does not fit 64 bits") from None


def lock_numba_cache() -> None:
    """Hold an exclusive ``flock`` on ``<index>.lock`` while numba loads or saves one cache entry
    (``numba.core.caching.IndexDataCacheFile``: index and data then always change together, across
    processes).  Idempotent; without ``fcntl`` (not POSIX) nothing is installed."""
    try:
        import fcntl
    except ImportError:      # pragma: no cover - POSIX only
        return
    import functools
    from numba.core import caching
    cls = caching.IndexDataCacheFile
    if getattr(cls, "_fpsom_locked", False):
        return

    def locked(method):
        @functools.wraps(method)
        def wrapper(self, *args, **kw):
            os.makedirs(self._cache_path, exist_ok=True)
            with open(self._index_path + ".lock", "a+b") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                try:
                    return method(self, *args, **kw)
                finally:
                    fcntl.flock(lock, fcntl.LOCK_UN)
        return wrapper
    cls.save, cls.load, cls._fpsom_locked = locked(cls.save), locked(cls.load), True
