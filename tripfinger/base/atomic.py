"""Single files written whole or not at all: atomic replacement and fsync'd writes."""
from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def atomic_write(path: str | Path, writer: Callable[[Path], Any]) -> Path:
    """Write `path` by calling `writer(tmp)` on a temporary path in the same folder, then
    renaming it over `path`. If `writer` raises (KeyboardInterrupt included) the temporary
    file is removed, `path` is left as it was, and the exception propagates."""
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_bytes_fully(path: Path, data: bytes) -> None:
    """Write `data` to `path`, fsync'd; a short write or a full disk raises OSError."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            if n <= 0:
                raise OSError(errno.EIO, os.strerror(errno.EIO), str(path))
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)
