"""Atomic file writes: every file the tool writes is either complete or absent."""
from __future__ import annotations

import os
import tempfile


def atomic_write(path, data) -> None:
    """Write ``data`` (bytes or str, UTF-8) to a temporary file beside ``path``, fsync, rename.

    An interrupted write leaves no partial file under the final name (a SIGKILL may leave
    a ``.tmp-*`` file beside it, never the final name half-written).  The file gets the
    permissions ``open()`` would give (0666 less the umask).
    """
    path = os.fspath(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise OSError(f"{path}: directory {d} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=d)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)          # mkstemp's 0600 -> what open() would give
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        try:                                     # make the rename itself durable
            dfd = os.open(d, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError:
            pass
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
