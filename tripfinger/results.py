"""A result folder: trajectory.h5, summary.json and the plots, written atomically; read back.
One concept over ~400 lines: the folder's format, whose writer and reader belong together.

`write(result, folder)` stores a `simulate.Result`; `load(folder)` returns a `simulate.Result`
again (the same class, with a real `Certificate`, plus `.folder`, `.summary` and `.attrs`),
bit-for-bit what was written; every file read is checked first.

trajectory.h5 holds one dataset per state block and per output block, named as in the
model's manifest (`index.q`, `object.x`, `E`, `f_index`, `Delta_N_thumb`, ...), each with
attributes `kind` ("state" | "output"), `offset` and `size` (its columns in x or y),
`unit` and `description` (from the manifest; tripfinger/units.py), plus `t` [s].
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

from . import __version__
from . import plots as tf_plots
from .certificate import Certificate
from .errors import ConfigError
from .model import MODELS
from .model import load as load_model
from .params import from_dict
from .phases import pause_point
from .resultdir import (atomic_write, building, check_replaceable, locked, write_bytes_fully)
from .simulate import MAX_SAMPLES, STATUSES, Result, Status
from .state import R_from_quat
from . import textfile
from .units import SUMMARY_UNITS, TIME_ATTRS, dataset_attrs

TRAJECTORY = "trajectory.h5"
SUMMARY = "summary.json"
FORMAT = "tripfinger-result/2"
# Formats `load` reads: 1 (before hand files: `fingers` in params, no model.name) reads as 2.
READABLE_FORMATS = (FORMAT, "tripfinger-result/1")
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
        "warnings": res.warnings,   # output checks crossed in "warn" mode (tripfinger.limits)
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

MAX_SUMMARY_BYTES = 64 << 20
MAX_TRAJECTORY_BYTES = 4 << 30
_CERT_FIELDS = ("max_dE_dt", "balance_residual", "max_energy_increase",
                "max_constraint_residual", "balance_tolerance", "drift_tolerance", "passed", "E0")


class _Bad(Exception):
    """A problem with one input file (turned into a ConfigError naming the file)."""


def read_json(path: Path, max_bytes: int = MAX_SUMMARY_BYTES) -> Any:
    """A JSON file tripfinger wrote (textfile.read's rules: bounded in size and nesting,
    UTF-8, a BOM allowed); ConfigError naming the file."""
    kind = textfile.RESULT_JSON
    if max_bytes != kind.max_bytes:
        kind = textfile.Kind(kind.what, kind.syntax, max_bytes, kind.too_large)
    return textfile.read(path, kind)


def certificate_from_dict(d: Any) -> Certificate:
    """A Certificate from its stored JSON (non-finite numbers were stored as null)."""
    if not isinstance(d, dict) or set(d) != set(_CERT_FIELDS):
        raise _Bad(f"certificate: expected the fields {', '.join(_CERT_FIELDS)}")
    vals: dict[str, Any] = {}
    for k in _CERT_FIELDS:
        v = d[k]
        if k == "passed":
            if not isinstance(v, bool):
                raise _Bad(f"certificate.passed = {v!r}: expected true or false")
            vals[k] = v
        elif v is None:
            vals[k] = math.nan
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            vals[k] = float(v)
        else:
            raise _Bad(f"certificate.{k} = {v!r}: expected a number")
    return Certificate(**vals)


def _json_attr(attrs: dict, key: str, types: tuple) -> Any:
    if key not in attrs:
        raise _Bad(f"attribute {key!r} missing")
    try:
        v = json.loads(attrs[key])
    except (TypeError, ValueError) as exc:
        raise _Bad(f"attribute {key!r} is not JSON ({exc})") from None
    if not isinstance(v, types):
        raise _Bad(f"attribute {key!r}: expected {' or '.join(t.__name__ for t in types)}")
    return v


def _str_attr(attrs: dict, key: str) -> str:
    v = attrs.get(key)
    if not isinstance(v, str):
        raise _Bad(f"attribute {key!r} missing or not a string")
    return v


def _read_h5(path: Path) -> tuple[dict, np.ndarray, dict[str, np.ndarray], dict]:
    import h5py
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise _Bad(f"cannot be read ({exc.strerror})") from None
    if size > MAX_TRAJECTORY_BYTES:
        raise _Bad(f"larger than {MAX_TRAJECTORY_BYTES >> 30} GiB")
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise _Bad(f"not an HDF5 file ({' '.join(str(exc).split())})") from None
    with h5:
        attrs = {k: (v.decode("utf-8", "replace") if isinstance(v, bytes) else v)
                 for k, v in h5.attrs.items()}
        fmt = attrs.get("format")
        if not (isinstance(fmt, str) and fmt.startswith("tripfinger-result/")):
            raise _Bad(f"not written by tripfinger (no attribute format = {FORMAT!r})")
        if fmt not in READABLE_FORMATS:
            raise _Bad(f"result format {fmt!r}; this tripfinger reads "
                       f"{', '.join(READABLE_FORMATS)}")
        if "t" not in h5 or not isinstance(h5["t"], h5py.Dataset) or h5["t"].ndim != 1:
            raise _Bad("no 1-D dataset 't'")
        n = h5["t"].shape[0]
        if n > MAX_SAMPLES:
            raise _Bad(f"{n} samples, more than {MAX_SAMPLES}")
        arrays, meta = {}, {}
        for name, ds in h5.items():
            if not isinstance(ds, h5py.Dataset) or ds.dtype.kind != "f":
                raise _Bad(f"{name!r} is not a dataset of floats")
            if ds.shape[:1] != (n,) or ds.ndim > 2:
                raise _Bad(f"dataset {name!r} has shape {ds.shape}; expected ({n},) or ({n}, k)")
            meta[name] = {k: ds.attrs.get(k) for k in ("kind", "offset", "size")}
            arrays[name] = np.asarray(ds[()], dtype=float)
    return attrs, arrays.pop("t"), arrays, meta


def _matrix(model: Any, kind: str, n: int, arrays: dict, meta: dict) -> np.ndarray:
    slots, width = (model.state, model.nx) if kind == "state" else (model.outputs, model.ny)
    out = np.empty((n, width))
    for name, s in slots.items():
        if name not in arrays:
            raise _Bad(f"dataset {name!r} missing (written by another model version?)")
        m = meta[name]
        if (str(m["kind"]), m["offset"], m["size"]) != (kind, s.offset, s.size):
            raise _Bad(f"dataset {name!r}: kind/offset/size {m['kind']}/{m['offset']}/"
                       f"{m['size']} differ from the model's {kind}/{s.offset}/{s.size}")
        a = arrays[name]
        cols = 1 if a.ndim == 1 else a.shape[1]
        if cols != s.size:
            raise _Bad(f"dataset {name!r} has {cols} columns; the model's has {s.size}")
        out[:, s.slice] = a[:, None] if a.ndim == 1 else a
    return out


def _check_model_there(section: Any) -> None:
    """The run's model folder (recorded by its absolute path) must still be there."""
    ref = section.get("name") if isinstance(section, dict) else None
    if (isinstance(ref, str) and ref not in MODELS and Path(ref).is_absolute()
            and not (Path(ref) / "manifest.json").is_file()):
        raise _Bad(f"the run's model folder {ref!r} is gone (moved or removed): put it back "
                   "there, or re-run the simulation with --model where it is now")


def load(folder: str | Path) -> Result:
    """Read a result folder written by `write` back into a `simulate.Result` (the same class
    as a fresh run, with its Certificate), with `.folder`, `.summary` and `.attrs` set.
    Every file is checked: a malformed one is a ConfigError naming it and the problem."""
    from dataclasses import replace

    folder = Path(folder)
    path = folder / TRAJECTORY
    if not path.is_file():
        raise ConfigError(f"{str(folder)!r}: not a result folder (no {TRAJECTORY})")
    try:
        attrs, t, arrays, meta = _read_h5(path)
        name = _str_attr(attrs, "model")
        raw = _json_attr(attrs, "params", (dict,))
        _check_model_there(raw.get("model"))
        try:
            params = from_dict(raw)
        except ConfigError as exc:
            raise _Bad(f"attribute 'params': {exc}") from None
        params = replace(params, notes=tuple(str(n) for n in _json_attr(attrs, "notes", (list,))))
        try:  # a shipped model's name, or the absolute folder of a derived model (params.model)
            model = load_model(params.model, params.contact.model)
        except ConfigError as exc:
            raise _Bad(f"model {params.model!r} (moved or removed?): {exc}") from None
        if model.name != name:
            raise _Bad(f"the datasets are for model {name!r}, the params for model "
                       f"{model.name!r}")
        recorded = _str_attr(attrs, "manifest_hash")
        if model.hash != recorded:
            raise _Bad(f"model {params.model!r} has changed since this run (manifest hash "
                       f"{model.hash[:12]}…, the run's {recorded[:12]}…); re-run it with "
                       "`tripfinger simulate`")
        x = _matrix(model, "state", len(t), arrays, meta)
        y = _matrix(model, "output", len(t), arrays, meta)
        status = _str_attr(attrs, "status")
        if status not in STATUSES:
            raise _Bad(f"status {status!r} is not one of {', '.join(STATUSES)}")
        res = Result(model_name=name, params=params, t=t, x=x, y=y,
                     status=Status(status), message=_str_attr(attrs, "message"),
                     certificate=certificate_from_dict(_json_attr(attrs, "certificate",
                                                                  (dict,))),
                     wall_time=float(attrs.get("wall_time_s", math.nan)),
                     stats=_json_attr(attrs, "stats", (dict,)),
                     initial=str(attrs.get("initial", "")),
                     event=_json_attr(attrs, "event", (dict, type(None))),
                     warnings=(_json_attr(attrs, "warnings", (list,)) if "warnings" in attrs
                               else []),   # written since the rim and friction checks
                     manifest_hash=_str_attr(attrs, "manifest_hash"), _model=model,
                     contact=(_json_attr(attrs, "contact", (dict,)) if "contact" in attrs
                              else None),
                     folder=folder, attrs=attrs)
    except _Bad as exc:
        raise ConfigError(f"{str(path)!r}: {exc}") from None
    if (folder / SUMMARY).is_file():
        summ = read_json(folder / SUMMARY)
        if not isinstance(summ, dict) or summ.get("format") not in READABLE_FORMATS:
            raise ConfigError(f"{str(folder / SUMMARY)!r}: not a tripfinger summary (no "
                              f"\"format\" of {', '.join(READABLE_FORMATS)})")
        res.summary = summ
    return res
