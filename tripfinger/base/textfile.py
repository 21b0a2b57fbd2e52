"""The one bounded reader of every file a user hands tripfinger: configurations, sweep files,
hand files (TOML); model manifests, summary.json, sweep.json, tune.json (JSON).

Each kind of file (`Kind`) has a size limit and a name for messages. The file must be a
regular file (a FIFO must not block, a device is refused), at most that size, UTF-8 with or
without a BOM, and parse into nested tables/lists at most MAX_DEPTH deep (deeper nesting
would recurse the parsers; no tripfinger file nests more than 5). Every error is one
ConfigError line naming the file.
"""
from __future__ import annotations

import json
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ConfigError

# The deepest nesting any tripfinger file needs is 5 (a sweep axis's list of matrices); 32
# leaves room and stays far below the parsers' recursion limits.
MAX_DEPTH = 32


@dataclass(frozen=True)
class Kind:
    """A kind of file: `what` names it in messages ("config file"), `syntax` is "toml" or
    "json", `max_bytes` its size limit and `too_large` what such a file should be."""

    what: str
    syntax: str
    max_bytes: int
    too_large: str


CONFIG = Kind("config file", "toml", 1 << 20, "a configuration is a few kB")
HAND = Kind("hand file", "toml", 1 << 20, "a hand file is a few kB")
MANIFEST = Kind("manifest", "json", 16 << 20, "a model's manifest is tens of kB")
RESULT_JSON = Kind("file", "json", 64 << 20, "not a tripfinger file")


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
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    except ValueError as exc:   # a path with a NUL byte
        raise ConfigError(f"{where}: not a usable path ({exc})") from None
    if len(data) > max_bytes:
        size = f"{max_bytes >> 20} MiB" if max_bytes % (1 << 20) == 0 else f"{max_bytes >> 10} KiB"
        raise ConfigError(f"{where}: larger than {size}; {too_large}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}: "
                          f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None


def where(path: str | Path, kind: Kind) -> str:
    """How messages name the file: "config file 'x.toml'"."""
    return f"{kind.what} {str(Path(path))!r}"


# Quoted strings of TOML and JSON (basic "..." with escapes, literal '...'), and TOML comments:
# brackets inside them do not nest.
_INERT = re.compile(r'"(?:\\.|[^"\\\n])*"|\'[^\'\n]*\'|#[^\n]*')
_BRACKET = re.compile(r"[\[\]{}]")


def bracket_depth(text: str) -> int:
    """How deeply brackets and braces nest in `text` outside strings and comments, found
    without parsing: the parsers recurse once per level (C recursion in json, which a raised
    recursion limit turns into a crash), so nesting is refused before they run."""
    depth = deepest = 0
    for m in _BRACKET.finditer(_INERT.sub("", text)):
        depth += 1 if m.group() in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def parse(text: str, kind: Kind, at: str) -> Any:
    """`text` parsed as `kind.syntax`, nesting at most MAX_DEPTH; ConfigError naming `at`."""
    if bracket_depth(text) > MAX_DEPTH:
        raise ConfigError(f"{at}: nested deeper than {MAX_DEPTH} levels; not a "
                          f"tripfinger {kind.what}")
    try:
        if kind.syntax == "toml":
            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{at}: TOML syntax error: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"{at}: not valid JSON ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{at}: nested deeper than {MAX_DEPTH} levels; not a "
                          f"tripfinger {kind.what}") from None
    if depth(data) > MAX_DEPTH:
        raise ConfigError(f"{at}: nested deeper than {MAX_DEPTH} levels; not a "
                          f"tripfinger {kind.what}")
    return data


def read(path: str | Path, kind: Kind) -> Any:
    """The parsed content of the file at `path`, of kind `kind` (see the module docstring)."""
    at = where(path, kind)
    return parse(read_text(path, kind.max_bytes, at, kind.too_large), kind, at)


def depth(value: Any, limit: int = MAX_DEPTH + 1) -> int:
    """How deeply tables and lists nest in `value` (a scalar: 0), counted up to `limit`
    without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (dict, list)):
            d += 1
            deepest = max(deepest, d)
            if d < limit:
                stack.extend((x, d) for x in (v.values() if isinstance(v, dict) else v))
    return deepest
