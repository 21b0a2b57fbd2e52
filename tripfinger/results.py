"""A result folder: trajectory.h5, summary.json and the plots, written atomically; read back.

`write(result, folder)` stores a `simulate.Result`; `load(folder)` returns a `Loaded` with
the same accessors (`.t`, `r["f_index"]`, `.state(...)`, `.output(...)`, `.names()`, `.x`,
`.y`, `.params`) and the summary, bit-for-bit what was written.

trajectory.h5 holds one dataset per state block and per output block, named as in the
model's manifest (`index.q`, `object.x`, `E`, `f_index`, `Delta_N_thumb`, ...), each with
attributes `kind` ("state" | "output"), `offset` and `size` (its columns in x or y),
`unit` and `description` (from the manifest; tripfinger/units.py), plus `t` [s].
File attributes: `params` (JSON of `Params.to_dict()`), `notes`, `versions` (JSON), `manifest_hash`,
`model`, `command`, `status`, `message`, `event`, `warnings`, `certificate`, `stats` (JSON).
Every file lands by `atomic_write`: a temporary file in the same folder, then `os.replace`,
so an interrupted write never leaves a truncated file behind.
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .errors import ConfigError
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


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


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


def final_values(res: Any) -> dict | None:
    """The last sample: object pose, contact forces, constraint forces, penetrations, contact
    coordinates on the faces and |v|. `res` is a Result or a Loaded result."""
    if len(res.t) == 0:
        return None
    model = res.model
    fingers = model.fingers
    from .state import R_from_quat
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


def summary(res: Any, command: str | None = None) -> dict:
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
        "warnings": list(getattr(res, "warnings", [])),   # tripfinger.limits crossings
        "notes": list(res.params.notes),
        "manifest_hash": res.manifest_hash,
        "versions": versions(res.model.manifest),
        "command": command if command is not None else command_line(),
        "units": SUMMARY_UNITS,
    }


# ---------------------------------------------------------------------------------------------
# Writing


def write_trajectory(res: Any, path: str | Path, command: str | None = None) -> Path:
    """trajectory.h5 (see the module docstring), atomically."""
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
        "warnings": json.dumps(_jsonable(list(getattr(res, "warnings", [])))),
        "certificate": json.dumps(_jsonable(res.certificate.to_dict())),
        "stats": json.dumps(_jsonable(res.stats)),
        "initial": res.initial,
        "wall_time_s": float(res.wall_time),
    }

    def writer(tmp: Path) -> None:
        with h5py.File(tmp, "w", track_order=True) as h5:
            for k, v in attrs.items():
                h5.attrs[k] = v
            h5.create_dataset("t", data=np.asarray(res.t, dtype=float)).attrs.update(TIME_ATTRS)
            meta = dataset_attrs(model.manifest)
            for kind, slots, arr in (("state", model.state, res.x), ("output", model.outputs,
                                                                     res.y)):
                for name, s in slots.items():
                    block = np.asarray(arr[:, s.slice], dtype=float)
                    ds = h5.create_dataset(name, data=block[:, 0] if s.size == 1 else block,
                                           **(_COMPRESSION if len(res.t) else {}))
                    ds.attrs["kind"] = kind
                    ds.attrs["offset"] = s.offset
                    ds.attrs["size"] = s.size
                    ds.attrs.update(meta[name])

    return atomic_write(path, writer)


def write(res: Any, folder: str | Path, command: str | None = None, plots: bool = True,
          figures: Any = None) -> list[Path]:
    """Write a run's result folder (created if needed): trajectory.h5, summary.json and, if
    `plots`, the figures of `plots.write_all` (`figures`: a figures.FigureOutput, default PNG
    at 150 dpi). Returns the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [write_trajectory(res, folder / TRAJECTORY, command),
               atomic_write_text(folder / SUMMARY, dumps(summary(res, command)))]
    if plots and len(res.t):
        from . import plots as tf_plots
        written += tf_plots.write_all(res, folder, figures)
    return written


# ---------------------------------------------------------------------------------------------
# Reading


@dataclass
class Loaded:
    """A result folder read back: the same accessors as `simulate.Result`."""

    folder: Path
    t: np.ndarray
    arrays: dict[str, np.ndarray]
    kinds: dict[str, tuple[str, int, int]]
    attrs: dict[str, Any]
    summary: dict | None
    params_dict: dict
    _params: Any = field(default=None, repr=False)
    _model: Any = field(default=None, repr=False)

    @property
    def model_name(self) -> str:
        return str(self.attrs["model"])

    @property
    def status(self) -> str:
        return str(self.attrs["status"])

    @property
    def message(self) -> str:
        return str(self.attrs["message"])

    @property
    def manifest_hash(self) -> str:
        return str(self.attrs["manifest_hash"])

    @property
    def event(self) -> dict | None:
        return json.loads(self.attrs["event"])

    @property
    def warnings(self) -> list[dict]:
        """The output checks crossed in "warn" mode (tripfinger.limits), as written."""
        return json.loads(self.attrs.get("warnings", "[]"))

    @property
    def certificate(self) -> dict:
        return json.loads(self.attrs["certificate"])

    @property
    def params(self) -> Any:
        """The Params that were run (rebuilt from the stored JSON)."""
        if self._params is None:
            from dataclasses import replace

            from .params import from_dict
            notes = tuple(json.loads(self.attrs.get("notes", "[]")))
            self._params = replace(from_dict(self.params_dict), notes=notes)
        return self._params

    @property
    def model(self) -> Any:
        if self._model is None:
            from .model import load as load_model
            stored = self.params_dict.get("model", {}).get("name")  # format 2: name or folder
            self._model = load_model(stored or self.model_name)
        return self._model

    def names(self) -> list[str]:
        return list(self.arrays)

    def _matrix(self, kind: str) -> np.ndarray:
        blocks = [(off, size, name) for name, (k, off, size) in self.kinds.items() if k == kind]
        n = max((off + size for off, size, _ in blocks), default=0)
        out = np.empty((len(self.t), n))
        for off, size, name in blocks:
            a = self.arrays[name]
            out[:, off:off + size] = a[:, None] if a.ndim == 1 else a
        return out

    @property
    def x(self) -> np.ndarray:
        return self._matrix("state")

    @property
    def y(self) -> np.ndarray:
        return self._matrix("output")

    def state(self, name: str) -> np.ndarray:
        a = self.arrays[name]
        return a[:, None] if a.ndim == 1 else a

    def output(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.arrays:
            raise KeyError(f"{name!r} is not in {self.folder / TRAJECTORY}")
        if self.kinds[name][0] == "state":
            return self.state(name)
        return self.arrays[name]

    @property
    def speed(self) -> np.ndarray:
        return self.arrays["speed"]

    @property
    def velocity(self) -> np.ndarray:
        from .state import velocity_indices
        return self.x[:, velocity_indices(self.model)]

    def rotation(self) -> np.ndarray:
        from .state import R_from_quat
        return np.array([R_from_quat(q) for q in self.state("object.quat")])


def load(folder: str | Path) -> Loaded:
    """Read a result folder written by `write` (trajectory.h5, and summary.json if present)."""
    import h5py
    folder = Path(folder)
    path = folder / TRAJECTORY
    if not path.is_file():
        raise ConfigError(f"{str(folder)!r}: not a result folder (no {TRAJECTORY})")
    try:
        with h5py.File(path, "r") as h5:
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in h5.attrs.items()}
            t = h5["t"][()]
            arrays, kinds = {}, {}
            for name, ds in h5.items():
                if name == "t":
                    continue
                arrays[name] = ds[()]
                kinds[name] = (str(ds.attrs["kind"]), int(ds.attrs["offset"]),
                               int(ds.attrs["size"]))
    except (OSError, KeyError) as exc:
        raise ConfigError(f"{str(path)!r}: not a readable tripfinger trajectory ({exc})") from None
    if attrs.get("format") not in READABLE_FORMATS:
        raise ConfigError(f"{str(path)!r}: result format {attrs.get('format')!r}; this tripfinger "
                          f"reads {', '.join(READABLE_FORMATS)}")
    summ = None
    if (folder / SUMMARY).is_file():
        summ = json.loads((folder / SUMMARY).read_text())
    return Loaded(folder=folder, t=t, arrays=arrays, kinds=kinds, attrs=attrs, summary=summ,
                  params_dict=json.loads(attrs["params"]))
