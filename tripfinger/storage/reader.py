"""A result folder read back: trajectory.h5 and summary.json, bounded and checked, as a
`Result` (the file names and formats are declared here; tripfinger/storage/results.py writes
them)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..run.certificate import Certificate
from ..base.errors import ConfigError
from ..compiled.model import MODELS
from ..compiled.model import load as load_model
from ..config.params import from_dict
from ..run.result import Result
from ..run.simulate import MAX_SAMPLES
from ..run.statuses import STATUSES, Status
from ..base import textfile


TRAJECTORY = "trajectory.h5"


SUMMARY = "summary.json"


FORMAT = "tripfinger-result/2"


# Formats `load` reads: 1 (before hand files: `fingers` in params, no model.name) reads as 2.
READABLE_FORMATS = (FORMAT, "tripfinger-result/1")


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
    """Read a result folder written by `write` back into a `Result` (the same class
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
