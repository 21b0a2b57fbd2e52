"""A result folder as a unit: one writer at a time, built aside and renamed into place.

Every command that writes an output folder OUT does it under `locked(OUT)`: an `fcntl` lock
on `.OUT.tripfinger-lock` beside it, taken without waiting (a second writer is refused at
once). A new folder is built in the sibling `.OUT.tripfinger-new` (`stage`) and renamed into
place by `commit`; an old folder is first renamed to `.OUT.tripfinger-old`, the new one
renamed in, then the old one removed. The next writer (`recover`, run when the lock is taken)
finishes or undoes whatever a killed process left: the old folder without OUT is renamed back
(intact), the old folder beside OUT is removed, a half-built stage is removed, and so are the
temporary files of `atomic_write` inside OUT. `add_files` writes more files into an existing
folder (animate's figures, a stability report), each atomically, under the same lock.

Whether an --out may be written or replaced at all is outfolder.py's (check_replaceable).
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..base.errors import ConfigError, EnvironmentFailure, Interrupted
from ..base.atomic import atomic_write, write_bytes_fully  # noqa: F401 (re-exported)
from ..compiled.modelfiles import is_derived
from ..base.phases import pause_point
from .outfolder import MARKERS, marker, sibling

_TEMP = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")   # atomic_write's temporaries
_held: dict[Path, list[Any]] = {}                   # lock path -> [file, depth] (re-entrant)


STAGE_MARK = ".tripfinger-stage"   # inside a stage while it is built (recover's proof)


def lock_path(out: Path) -> Path:
    return sibling(Path(out), "tripfinger-lock")


def stage_path(out: Path) -> Path:
    return sibling(Path(out), "tripfinger-new")


def aside_path(out: Path) -> Path:
    return sibling(Path(out), "tripfinger-old")


# ---------------------------------------------------------------------------------------------
# Lock


@contextmanager
def locked(out: str | Path) -> Iterator[Path]:
    """Hold the writer's lock of `out` (re-entrant within a process); refuse at once with a
    ConfigError when another process holds it. Recovers a crashed writer's leftovers."""
    out = Path(out)
    path = lock_path(out)
    if path in _held:
        _held[path][1] += 1
        try:
            yield out
        finally:
            _held[path][1] -= 1
        return
    made = _make_parents(out, path.parent)
    try:
        f = _acquire(out, path)
    except BaseException:
        _remove_if_empty(made)
        raise
    _held[path] = [f, 1]
    try:
        recover(out)
        yield out
    finally:
        del _held[path]
        try:
            path.unlink(missing_ok=True)   # while still holding it: see _acquire
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
            _remove_if_empty(made)


def _make_parents(out: Path, parent: Path) -> list[Path]:
    """Create the missing parent folders of `out`; the ones made, deepest first (removed
    again if the command leaves them empty: a refused command creates nothing)."""
    made: list[Path] = []
    p = parent
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _remove_if_empty(made)
        raise ConfigError(f"--out {str(out)!r}: its folder {str(parent)!r} cannot be created "
                          f"({exc.strerror or exc})") from None
    return made


def _remove_if_empty(folders: list[Path]) -> None:
    for d in folders:
        try:
            d.rmdir()
        except OSError:
            return


def _acquire(out: Path, path: Path) -> Any:
    """Open and lock `path`; retry if it was unlinked by its previous holder meanwhile."""
    while True:
        try:
            f = open(path, "a+")
        except OSError as exc:
            raise ConfigError(f"--out {str(out)!r}: cannot create its lock {str(path)!r} "
                              f"({exc.strerror or exc})") from None
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise ConfigError(f"--out {str(out)!r}: another tripfinger process is writing it "
                              f"(lock {str(path)!r}); wait for it to finish or choose another "
                              "--out") from None
        try:
            same = os.stat(path).st_ino == os.fstat(f.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return f
        fcntl.flock(f, fcntl.LOCK_UN)
        f.close()


def recover(out: Path) -> None:
    """Finish or undo what a killed writer left (call with the lock held)."""
    out = Path(out)
    aside, stage = aside_path(out), stage_path(out)
    if aside.exists() or aside.is_symlink():
        if out.exists():
            _remove_own(aside)          # killed after the new folder was renamed in
        else:
            os.rename(aside, out)       # killed between the renames: the old folder is back
    if stage.exists() or stage.is_symlink():
        _remove_own(stage)              # killed while building: the new folder never was
    if out.is_dir():
        for d in (out, out / "parts"):
            if d.is_dir():
                for p in d.iterdir():
                    if _TEMP.match(p.name) and p.is_file():
                        p.unlink()


def own_leftover(folder: Path) -> bool:
    """Whether a folder named like a stage or an old folder is tripfinger's: a real folder
    (not a link) carrying a stage mark, a result marker or derive's manifest, or empty."""
    if folder.is_symlink() or not folder.is_dir():
        return False
    return ((folder / STAGE_MARK).is_file() or marker(folder) is not None or is_derived(folder)
            or not any(folder.iterdir()))


def _remove_own(folder: Path) -> None:
    """Remove a leftover of a killed writer; refuse (one line) a user's folder so named."""
    if not own_leftover(folder):
        raise ConfigError(f"{str(folder)!r} is named like tripfinger's leftovers but is not "
                          "one (no marker of tripfinger in it); move or rename it")
    shutil.rmtree(folder)


# ---------------------------------------------------------------------------------------------
# What may be replaced


# ---------------------------------------------------------------------------------------------
# Build aside, rename into place


def stage(out: str | Path) -> Path:
    """A fresh, empty folder beside `out` to build the new one in (lock held)."""
    path = stage_path(Path(out))
    if path.exists() or path.is_symlink():
        _remove_own(path)
    path.mkdir(parents=True)
    (path / STAGE_MARK).touch()
    return path


def discard(staged: Path) -> None:
    shutil.rmtree(staged, ignore_errors=True)


def commit(staged: Path, out: str | Path) -> None:
    """Rename `staged` into place as `out` (the old folder aside, then removed). Ctrl-C is
    held back during the renames; a kill between them is undone by `recover`."""
    out = Path(out)
    aside = aside_path(out)
    blocked = {signal.SIGINT, signal.SIGTERM}
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
    try:
        (staged / STAGE_MARK).unlink(missing_ok=True)
        had_old = out.exists()
        if had_old:
            os.rename(out, aside)
            pause_point("commit.between")
        os.rename(staged, out)
        if had_old:
            shutil.rmtree(aside)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)


@contextmanager
def building(out: str | Path) -> Iterator[Path]:
    """Stage a new folder for `out` (lock held by the caller), yield it, and commit it when
    the block ends normally; on any exception the stage is removed, `out` is left as it was,
    and the error says so (disk errors: EnvironmentFailure; Ctrl-C: Interrupted)."""
    out = Path(out)
    staged = stage(out)
    try:
        yield staged
    except KeyboardInterrupt:
        discard(staged)
        raise Interrupted(f"interrupted while writing {out}/; nothing written, "
                          f"{_left(out)}") from None
    except OSError as exc:
        discard(staged)
        raise EnvironmentFailure(f"writing {out}/ failed ({describe_oserror(exc)}); nothing "
                                 f"written, {_left(out)}") from exc
    except BaseException:
        discard(staged)
        raise
    commit(staged, out)


def _left(out: Path) -> str:
    return "the old folder is unchanged" if out.exists() else "no folder made"


def describe_oserror(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    what = exc.strerror or (os.strerror(exc.errno) if exc.errno else str(exc))
    return f"{where}{what}"


# ---------------------------------------------------------------------------------------------
# Single files


def add_files(folder: str | Path, writers: dict[str, Callable[[Path], Any]]) -> list[Path]:
    """Add files to an existing result folder, under its lock, each written atomically
    (`writers[name](tmp_path)` writes one); the folder's marker lists them, so --overwrite
    may later replace them. Returns the paths written. A failure leaves every file either
    as it was or complete (disk errors: EnvironmentFailure; Ctrl-C: Interrupted)."""
    folder = Path(folder)
    written: list[Path] = []
    with locked(folder):
        if marker(folder) is None and not (folder / "trajectory.h5").is_file():
            raise ConfigError(f"{str(folder)!r}: not a tripfinger result folder (no "
                              f"trajectory.h5, and no {' or '.join(MARKERS)} with its format "
                              "marker)")
        try:
            for name, writer in writers.items():
                written.append(atomic_write(folder / name, writer))
                pause_point("add.written")
        except KeyboardInterrupt:
            raise Interrupted(f"interrupted while adding files to {folder}/; complete: "
                              f"{', '.join(p.name for p in written) or 'none'}") from None
        except OSError as exc:
            raise EnvironmentFailure(
                f"adding files to {folder}/ failed ({describe_oserror(exc)}); complete: "
                f"{', '.join(p.name for p in written) or 'none'}, the others unchanged") from exc
        finally:
            if written:
                _record(folder, [p.name for p in written])
    return written


def _record(folder: Path, names: list[str]) -> None:
    m = marker(folder)
    if m is None:
        return
    fmt, data = m
    name = next(k for k, v in MARKERS.items() if v == fmt)
    files = [n for n in data.get("files", []) if isinstance(n, str)]
    data["files"] = files + [n for n in names if n not in files]
    text = json.dumps(data, indent=2) + "\n"
    atomic_write(folder / name, lambda tmp: write_bytes_fully(tmp, text.encode()))


def add_file(path: str | Path, writer: Callable[[Path], Any]) -> Path:
    """`add_files` for one file: `path` inside an existing result folder."""
    path = Path(path)
    return add_files(path.parent, {path.name: writer})[0]
