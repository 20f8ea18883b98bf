"""Atomic file writes: every file the tool writes is either complete or absent."""
from __future__ import annotations

import os
import tempfile


def atomic_write(path, data) -> None:
    """Write ``data`` (bytes or str, UTF-8) to a temporary file beside ``path``, fsync, rename.

    An interrupted write leaves no partial file under the final name.
    """
    path = os.fspath(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise OSError(f"{path}: directory {d} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=d)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
