"""What an --out path may be, before anything is written: a path that can work
(check_out_path), the kind of folder tripfinger wrote there (its marker file: summary.json,
sweep.json or tune.json with tripfinger's format, any version) and whether --overwrite may
replace it (check_replaceable: a folder whose marker lists every entry in it, or a folder of
known names only). resultdir.py then writes the folder as a unit.
"""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..base import textfile
from ..base.errors import ConfigError
from ..plotting.figures import FORMATS, all_names


RESULT_FORMAT = "tripfinger-result/2"  # results.FORMAT; `marker` accepts any version


SWEEP_FORMAT = "tripfinger-sweep/1"


TUNE_FORMAT = "tripfinger-tune/1"


MARKERS = {"summary.json": RESULT_FORMAT, "sweep.json": SWEEP_FORMAT, "tune.json": TUNE_FORMAT}


# Names each kind of folder held before the marker listed its files (older tripfinger),
# figures in any of their formats (--fig-format).
KNOWN = {
    RESULT_FORMAT: {"trajectory.h5", "summary.json", "fig5_animation.gif", "fig5_animation.mp4",
                    "stability.json"}
                   | {n for stem in ("fig6_delta_D", "fig7_velocity", "energy", "contact_forces",
                                     "fig5_poses", "eigenvalues") for n in all_names(stem)},
    SWEEP_FORMAT: {"sweep.json", "parts", "runs.parquet", "summary.json", *all_names("map")},
    TUNE_FORMAT: {"tune.json", "tuned.toml", *all_names("tune")},
}


def sibling(out: Path, what: str) -> Path:
    out = out.absolute()
    return out.parent / f".{out.name}.{what}"


def check_out_path(out: str | Path) -> None:
    """Refuse, before anything is written, an output path that cannot work: not UTF-8, a
    symbolic link (dangling or not: the folder is built beside it and renamed into place,
    which would replace the link), the current folder or one of its parents (it is renamed
    aside while replaced), or a name whose lock or staging sibling is too long."""
    text = str(out)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise ConfigError(f"--out {text!r}: not a UTF-8 path; choose a name in UTF-8") from None
    path = Path(out)
    if path.is_symlink():
        raise ConfigError(f"--out {text!r}: is a symbolic link (to {os.readlink(path)!r}); "
                          "give the folder itself")
    full = path.absolute()
    try:
        here = Path.cwd().resolve()
    except OSError:
        here = None
    resolved = full.resolve() if full.exists() else None
    if resolved is not None and here is not None and (here == resolved
                                                      or resolved in here.parents):
        raise ConfigError(f"--out {text!r}: is the current folder or contains it; the result "
                          "is replaced as a whole: run from another folder")
    if not full.name or full.name in (".", ".."):
        raise ConfigError(f"--out {text!r}: names no folder; give a folder name")
    longest = len(sibling(full, "tripfinger-lock").name.encode())
    try:
        limit = os.pathconf(_existing(full.parent), "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    if longest > limit:
        raise ConfigError(f"--out {text!r}: the name is too long for its lock "
                          f"'.NAME.tripfinger-lock' ({longest} bytes, at most {limit}); "
                          "choose a shorter name")


def _existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def marker(folder: Path) -> tuple[str, dict] | None:
    """(format, marker data) of a folder tripfinger wrote, or None."""
    for name, fmt in MARKERS.items():
        p = Path(folder) / name
        if p.is_file():
            try:
                data = textfile.read(p, textfile.RESULT_JSON)
            except ConfigError:    # unreadable, too large, not JSON: not tripfinger's marker
                continue
            family = fmt.rsplit("/", 1)[0] + "/"   # any version of tripfinger's format
            if isinstance(data, dict) and (str(data.get("format", "")).startswith(family) or (
                    fmt == SWEEP_FORMAT and {"digest", "points", "runs"} <= set(data))):
                return fmt, data
    return None


def foreign_entries(folder: Path, known: Iterable[str] = ()) -> list[str]:
    """Entries of `folder` that tripfinger did not write (by its marker, or `known`)."""
    folder = Path(folder)
    owned = set(known)
    m = marker(folder)
    if m is not None:
        fmt, data = m
        owned |= KNOWN[fmt] | {str(n) for n in data.get("files", []) if isinstance(n, str)}
        if fmt == SWEEP_FORMAT:
            owned |= {p.name for f in FORMATS for p in folder.glob(f"map-*.{f}")}
    return sorted(p.name for p in folder.iterdir() if p.name not in owned)


def check_replaceable(out: str | Path, overwrite: bool, known: Iterable[str] = ()) -> None:
    """Refuse (ConfigError, before anything is written) an --out that is a file, an existing
    non-empty folder without `overwrite`, or a folder holding anything tripfinger did not
    write (named in the message): --overwrite deletes only tripfinger's own results."""
    out = Path(out)
    check_out_path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a file, not a folder")
    if not out.is_dir() or not any(out.iterdir()):
        return
    if not overwrite:
        raise ConfigError(f"--out {str(out)!r}: the result folder exists; use --overwrite to "
                          "replace it or --out to choose another")
    foreign = foreign_entries(out, known)
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5
                                          else "")
        raise ConfigError(f"--out {str(out)!r}: holds files tripfinger did not write ({shown}); "
                          "--overwrite replaces only tripfinger's results: move them or choose "
                          "another --out")
