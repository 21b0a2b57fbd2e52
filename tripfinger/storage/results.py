"""A result folder: trajectory.h5, summary.json and the plots, written atomically; read back.
One concept over ~400 lines: the folder's format, whose writer and reader belong together.

`write(result, folder)` stores a `Result` (tripfinger.run.result); `load(folder)` returns one
again (the same class, with a real `Certificate`, plus `.folder`, `.summary` and `.attrs`),
bit-for-bit what was written; every file read is checked first.

trajectory.h5 holds one dataset per state block and per output block, named as in the
model's manifest (`index.q`, `object.x`, `E`, `f_index`, `Delta_N_thumb`, ...), each with
attributes `kind` ("state" | "output"), `offset` and `size` (its columns in x or y),
`unit` and `description` (from the manifest; tripfinger/base/units.py), plus `t` [s].
File attributes: `params` (JSON of `Params.to_dict()`), `notes`, `versions` (JSON), `manifest_hash`,
`model`, `command`, `status`, `message`, `event`, `warnings`, `certificate`, `stats` (JSON).
The folder is written as a unit (`resultdir`): under a lock, built in a sibling, renamed into
place; summary.json is its marker and lists its files.
"""
from __future__ import annotations

import json
import math
import platform
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..base.version import __version__
from ..plotting import plots as tf_plots
from ..base.errors import ConfigError
from ..base.phases import pause_point
from .outfolder import check_replaceable
from .resultdir import atomic_write, building, locked, write_bytes_fully
from ..run.result import Result
from ..config.state import R_from_quat
from ..base.units import SUMMARY_UNITS, TIME_ATTRS, dataset_attrs
from .reader import (FORMAT, READABLE_FORMATS, SUMMARY, TRAJECTORY, certificate_from_dict,  # noqa: F401
                     load, read_json)

# Lossless; level 1 is ~25 % smaller than raw for ~0.1 s on a Table I run.
_COMPRESSION = {"compression": "gzip", "compression_opts": 1, "shuffle": True}


def check_writable(out: Path) -> None:
    """Refuse an output path that cannot be created or written, before anything is written:
    its nearest existing ancestor must be a folder in which a file can be made."""
    base = out.absolute()
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"--out {str(out)!r}: cannot be created ({str(base)!r} is a file)")
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r}: cannot be written (creating a file in "
                          f"{str(base)!r} failed: {exc.strerror or exc})") from None


def check_out_files(out_dir: Path, names: tuple[str, ...], overwrite: bool) -> None:
    """Refuse `out_dir` if it is not a folder, holds one of `names` (unless `overwrite`) or
    cannot be written."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {out_dir}: exists and is not a directory")
    clash = [n for n in names if (out_dir / n).exists()]
    if clash and not overwrite:
        raise ConfigError(f"--out {out_dir}: {', '.join(clash)} exist; pass --overwrite to "
                          "replace them")
    check_writable(out_dir)


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda tmp: write_bytes_fully(tmp, text.encode()))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: write_bytes_fully(tmp, data))


def versions(manifest: dict | None = None) -> dict[str, str]:
    """Versions that reproduce a run: tripfinger, casadi, numpy, h5py at run time; sympy as
    recorded by `make derive` in the manifest (sympy is not a runtime dependency)."""
    import casadi
    import h5py
    out = {"tripfinger": __version__, "casadi": casadi.__version__, "numpy": np.__version__,
           "h5py": h5py.__version__, "python": platform.python_version()}
    if manifest is not None:
        gen = manifest.get("versions", {})
        out["sympy"] = str(gen.get("sympy", "unknown"))
        out["casadi_generated"] = str(gen.get("casadi", "unknown"))
    return out


def _jsonable(v: Any) -> Any:
    """Plain JSON data; non-finite floats become None (strict JSON has no NaN)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return x if math.isfinite(x) else None
    return v


def dumps(data: Any) -> str:
    return json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n"


def command_line(argv: list[str] | None = None) -> str:
    import shlex
    args = sys.argv if argv is None else argv
    return " ".join(shlex.quote(a) for a in args)


# ---------------------------------------------------------------------------------------------
# Summary


def final_values(res: Result) -> dict | None:
    """The last sample: object pose, contact forces, constraint forces, penetrations, contact
    coordinates on the faces and |v|. """
    if len(res.t) == 0:
        return None
    model = res.model
    fingers = model.fingers
    return {
        "t": float(res.t[-1]),
        "x": res.state("object.x")[-1],
        "R": R_from_quat(res.state("object.quat")[-1]),
        "f": {f: float(res.output(f"f_{f}")[-1]) for f in fingers},
        "lambda": {c: float(res.output(f"lambda_{c}")[-1]) for c in model.manifest["constraints"]},
        "delta_r": {f: float(res.output(f"delta_r_{f}")[-1]) for f in fingers},
        "contact_coords": {c: float(res.output(c)[-1]) for c in model.manifest["constraints"]},
        "speed": float(res.output("speed")[-1]),
    }


def final_friction_work(res: Result) -> dict[str, float] | None:
    """The work kinetic friction dissipated per finger by the end of the run [J]."""
    if len(res.t) == 0:
        return None
    return dict(zip(res.model.fingers, map(float, res.state("friction_work")[-1])))


def summary(res: Result, command: str | None = None) -> dict:
    """summary.json's content for a Result."""
    return {
        "format": FORMAT,
        "status": str(res.status),
        "message": res.message,
        "model": res.model_name,
        "model_source": res.params.model,
        "fingers": res.params.fingers,
        "t_end": res.params.t_end,
        "t_reached": float(res.t[-1]) if len(res.t) else 0.0,
        "samples": int(len(res.t)),
        "certificate": res.certificate.to_dict(),
        "final": final_values(res),
        "wall_time_s": res.wall_time,
        "stats": res.stats,
        "initial": res.initial,
        "event": res.event,
        "warnings": res.warnings,   # output checks crossed in "warn" mode (tripfinger.run.limits)
        **({} if res.contact is None else {   # Coulomb contact (docs/model.md §15)
            "contact_model": res.params.contact.model,
            "transitions": res.contact["transitions"], "mode_time": res.contact["mode_time"],
            "final_modes": res.contact["final_modes"],
            "friction_work": final_friction_work(res)}),
        "notes": list(res.params.notes),
        "manifest_hash": res.manifest_hash,
        "versions": versions(res.model.manifest),
        "command": command if command is not None else command_line(),
        "units": SUMMARY_UNITS,
    }


# ---------------------------------------------------------------------------------------------
# Writing


def trajectory_bytes(res: Result, command: str | None = None) -> bytes:
    """trajectory.h5 (see the module docstring) built in memory: writing it to disk is then
    one plain write, so a full disk is an OSError, never a crash inside the HDF5 library."""
    import io

    import h5py
    model = res.model
    attrs = {
        "format": FORMAT,
        "params": json.dumps(_jsonable(res.params.to_dict())),
        "notes": json.dumps(list(res.params.notes)),
        "versions": json.dumps(versions(model.manifest)),
        "manifest_hash": res.manifest_hash,
        "model": res.model_name,
        "command": command if command is not None else command_line(),
        "status": str(res.status),
        "message": res.message,
        "event": json.dumps(_jsonable(res.event)),
        "warnings": json.dumps(_jsonable(res.warnings)),
        **({} if res.contact is None else {"contact": json.dumps(_jsonable(res.contact))}),
        "certificate": json.dumps(_jsonable(res.certificate.to_dict())),
        "stats": json.dumps(_jsonable(res.stats)),
        "initial": res.initial,
        "wall_time_s": float(res.wall_time),
    }
    buf = io.BytesIO()
    with h5py.File(buf, "w", track_order=True) as h5:
        for k, v in attrs.items():
            h5.attrs[k] = v
        h5.create_dataset("t", data=np.asarray(res.t, dtype=float)).attrs.update(TIME_ATTRS)
        meta = dataset_attrs(model.manifest)
        for kind, slots, arr in (("state", model.state, res.x), ("output", model.outputs, res.y)):
            for name, s in slots.items():
                block = np.asarray(arr[:, s.slice], dtype=float)
                ds = h5.create_dataset(name, data=block[:, 0] if s.size == 1 else block,
                                       **(_COMPRESSION if len(res.t) else {}))
                ds.attrs["kind"] = kind
                ds.attrs["offset"] = s.offset
                ds.attrs["size"] = s.size
                ds.attrs.update(meta[name])
    return buf.getvalue()


def write_trajectory(res: Result, path: str | Path, command: str | None = None) -> Path:
    """trajectory.h5, atomically."""
    data = trajectory_bytes(res, command)
    return atomic_write(path, lambda tmp: write_bytes_fully(tmp, data))


def write_files(res: Result, folder: Path, command: str | None = None,
                plots: bool = True, figures: Any = None) -> list[str]:
    """The files of a result into an existing (staged) folder; returns their names. The
    figures of `plots.write_all` in `figures`' format (a figures.FigureOutput, default PNG at
    150 dpi). summary.json, the folder's marker listing every file, comes last."""
    names = [write_trajectory(res, folder / TRAJECTORY, command).name]
    pause_point("write.staged")
    if plots and len(res.t):
        names += [p.name for p in tf_plots.write_all(res, folder, figures)]
    names.append(SUMMARY)
    summ = summary(res, command)
    summ["files"] = names
    atomic_write_text(folder / SUMMARY, dumps(summ))
    pause_point("write.plots")
    return names


def write(res: Result, folder: str | Path, command: str | None = None, plots: bool = True,
          overwrite: bool = False, figures: Any = None) -> list[Path]:
    """Write a run's result folder as one unit: under the folder's lock, built in a sibling
    and renamed into place (see `resultdir`). An existing folder is replaced only with
    `overwrite` and only if tripfinger wrote it; `figures` as in `write_files`. Returns the paths written."""
    folder = Path(folder)
    with locked(folder):
        check_replaceable(folder, overwrite)
        with building(folder) as staged:
            names = write_files(res, staged, command, plots, figures)
    return [folder / n for n in names]


# ---------------------------------------------------------------------------------------------
# Reading


