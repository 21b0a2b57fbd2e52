"""Bounded reads of the text files a user hands tripfinger (configurations, sweep files,
summary.json, sweep.json): a regular file (a FIFO must not block, a device is refused), at
most a given size, UTF-8 with or without a BOM. Every error is one ConfigError line naming
the file."""
from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ConfigError


def read_text(path: str | Path, max_bytes: int, where: str, too_large: str) -> str:
    """The file's text. `where` names it in messages ("config file 'x.toml'"); `too_large`
    says what such a file should be ("a configuration is a few kB")."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise ConfigError(f"{where}: not a regular file (a pipe, device or folder); "
                              "give the file itself")
        with open(fd, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        size = f"{max_bytes >> 20} MiB" if max_bytes >= 1 << 21 else f"{max_bytes >> 10} KiB"
        raise ConfigError(f"{where}: larger than {size}; {too_large}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}: "
                          f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None
