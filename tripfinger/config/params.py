"""A run's parameters and initial state from configuration data (Table I by default).

The model's manifest is the schema: its fingers, and every parameter block with shape, unit
and constraint. Defaults come from the model folder's `table1.toml` (the hand file's values);
a user's TOML or `--set KEY=VALUE` overrides any subset with dotted keys (`object.m`,
`index.C`, `integrator.rtol`, `t_end`, `model.name`). `model.name` selects the model (a
shipped model's name or a folder `tripfinger derive` wrote); `fingers = 2|3` is an alias of
`model.name = "two_finger"|"three_finger"`. Values are checked against the manifest's
constraints; every error names the key, the value and what is allowed. Matrices may be given
in full or, where diagonal, as their diagonal. Units: SI throughout (m, kg, kg·m², s, rad, N).

Below this module: the checked values (values.py), the dataclasses and packing (paramtypes.py),
the schema (schema.py) and the grasp's inverse kinematics (ik.py); their names used by
callers are re-exported here.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from . import contact_options, face_params, polyhedron, surface
from ..base.errors import ConfigError
from .ik import resolve_grasp
from ..compiled.model import MODELS, model_dir
from .paramtypes import (_CHECK_KEYS, _OBJECT_FIELDS, MAX_C_LONG, MAX_CONFIG_BYTES, METHODS,  # noqa: F401
                         STEPS_PER_SECOND, CheckOptions, FingerParams, GraspFinger, GraspParams, IntegratorOptions, ObjectParams,
                         ParamValues, block_value, pack)
from ..base import textfile
from .schema import (_INTEGRATOR_KEYS, DEFAULT_MODEL, FINGERS_ALIAS, Schema,  # noqa: F401
                     _unknown, all_keys, schema, shipped_keys, shipped_keys_sections,
                     table1_data)
from ..base.values import (Mat, Vec, _fingers_word, _fmt, _inertia, _matrix,  # noqa: F401
                     _nonnegative, _number, _positive, _spd, _unit_vector, _vector)
from .shapes import BOX_KEYS, SURFACE_KEYS, Box, Polyhedron, Superellipsoid, TouchedFaces


@dataclass(frozen=True)
class Params(ParamValues):
    """A whole run (tripfinger/config/paramtypes.py's ParamValues), built from configuration data."""

    def with_values(self, **overrides: Any) -> "Params":
        """A copy with dotted-key overrides, e.g. with_values(**{"object.m": 0.06})."""
        return from_dict(self.to_dict(), overrides)


# ---------------------------------------------------------------------------------------------
# From configuration data: the model's manifest is the schema

def _raw_flatten(data: dict, sections: set[str]) -> dict[str, Any]:
    """{"object": {"m": 1}} → {"object.m": 1}, without checking the keys."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        elif k in sections:
            raise ConfigError(f"{k} = {_fmt(v)}: expected a table [{k}]")
        else:
            out[k] = v
    return out


def _model_of(layer: dict[str, Any]) -> str | None:
    """The model a configuration layer selects: model.name, or the `fingers` alias."""
    name = layer.get("model.name")
    if name is not None and (not isinstance(name, str) or not name):
        raise ConfigError(f"model.name = {_fmt(name)}: expected a model name or folder")
    alias = None
    if "fingers" in layer:
        n = layer["fingers"]
        if isinstance(n, bool) or not isinstance(n, int) or n not in FINGERS_ALIAS:
            raise ConfigError(f"fingers = {_fmt(n)}: must be 2 or 3 (an alias of model.name "
                              f"{FINGERS_ALIAS[2]!r} or {FINGERS_ALIAS[3]!r}; another hand is "
                              "selected by model.name)")
        alias = FINGERS_ALIAS[n]
    if name is not None and alias is not None and model_dir(name) != model_dir(alias):
        raise ConfigError(f"fingers = {layer['fingers']!r} and model.name = {name!r} disagree: "
                          "give one")
    return name if name is not None else alias


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    """{"object": {"m": 1}} → {"object.m": 1}; keys are checked against the model's schema
    (the model that `data` selects, or any shipped model's keys)."""
    flat = _raw_flatten(data, set(shipped_keys_sections()))
    ref = _model_of(flat)
    keys = set(schema(ref).keys) | set(shipped_keys()) if ref else set(shipped_keys())
    for k in flat:
        if k not in keys:
            raise _unknown(k)
    return flat



def box_inertia(m: float, depth: float, width: float, h: float) -> Mat:
    """The uniform box's inertia diag(m/12·(w² + h²), m/12·(d² + h²), m/12·(d² + w²))."""
    return ((m / 12 * (width**2 + h**2), 0.0, 0.0), (0.0, m / 12 * (depth**2 + h**2), 0.0),
            (0.0, 0.0, m / 12 * (depth**2 + width**2)))


def _parse(key: str, v: Any, shape: list[int]) -> Any:
    """A configuration value of a manifest block's shape (a matrix may be its diagonal)."""
    if not shape:
        return _number(key, v)
    if len(shape) == 1:
        return _vector(key, v, shape[0])
    return _matrix(key, v, shape[0])


def _entries(key: str, value: Any) -> list[tuple[str, float]]:
    if isinstance(value, tuple):
        return [(f"{key}[{i}]", float(x)) for i, x in enumerate(value)]
    return [(key, value)]


def check_constraint(key: str, value: Any, constraint: str, finger: dict[str, Any]) -> None:
    """Check one parameter block against its manifest constraint (derive/parameters.py)."""
    if constraint == "finite":
        return
    if constraint in ("positive", "mass_centre"):
        for k, x in _entries(key, value):
            _positive(k, x)
        if constraint == "mass_centre":
            sec = key.rsplit(".", 1)[0]
            for i, (lg, l) in enumerate(zip(value, finger[f"{sec}.l"])):
                if lg > l:
                    raise ConfigError(f"{key}[{i}] = {lg!r}: the mass centre must lie on the "
                                      f"link (<= l[{i}] = {l!r})")
    elif constraint == "nonnegative":
        for k, x in _entries(key, value):
            _nonnegative(k, x)
    elif constraint in ("spd", "psd"):
        _spd(key, value, semi=constraint == "psd")
    elif constraint == "inertia":
        _inertia(key, value)
    elif constraint == "superellipsoid_exponent":
        surface.check_exponents(key, value)
    elif constraint in ("unit", "tangent"):
        sec = key.rsplit(".", 1)[0]
        if constraint == "unit":
            _unit_vector(key, value)
        elif key.endswith("face_v"):
            polyhedron.check_frame(f"{sec}.face_normal, face_u, face_v", finger[f"{sec}.face_normal"],
                        finger[f"{sec}.face_u"], value)
    else:
        raise ConfigError(f"{key}: the model's manifest names an unknown constraint "
                          f"{constraint!r}; update tripfinger")


def _surface_only(key: str) -> bool:
    """A key only the smooth-object model has (tripfinger/config/surface.py's, the shape blocks)."""
    sec, _, name = key.partition(".")
    return sec == "object" and name in surface.KEYS + ["semi_axes", "exponents"]


def _polyhedral_only(key: str) -> bool:
    """A key only a polyhedral model has (tripfinger/config/polyhedron.py's object keys, face_*)."""
    sec, _, name = key.partition(".")
    return (sec == "object" and name in polyhedron.KEYS) or name.startswith("face_")



def from_dict(data: dict | None = None, overrides: dict[str, Any] | None = None) -> Params:
    """Params from the model's defaults, updated by nested `data` (a TOML table) and dotted
    `overrides`. The model is selected by `model.name` (or `fingers`), overrides first."""
    sections = set(shipped_keys_sections())
    user_data = _raw_flatten(data or {}, sections)
    user_over = dict(overrides or {})
    ref = _model_of(user_over) or _model_of(user_data) or DEFAULT_MODEL
    sch = schema(ref)
    user = {k: v for k, v in {**user_data, **user_over}.items()
            if k not in ("fingers", "model.name")}
    known, other = set(sch.keys), set(shipped_keys())
    ignored = []
    for k in list(user):
        if k in known:
            continue
        if k in other and _surface_only(k) and sch.manifest.get("object") != "surface":
            raise ConfigError(f"{k}: the model {sch.ref!r} has no smooth object; a sphere, "
                              "ellipsoid or superellipsoid needs model.name = "
                              "\"three_finger_surface\"")
        if k in other and _polyhedral_only(k):
            shapes = [n for n in MODELS if schema(n).manifest.get("object") == "polyhedron"]
            raise ConfigError(f"{k}: the model {sch.ref!r} grasps the box; a polyhedral object "
                              f"needs a polyhedral model (model.name = {shapes[0]!r})")
        if k in other:
            ignored.append(k)
            del user[k]
        else:
            raise _unknown(k, sch.keys)
    notes: list[str] = []
    if ignored:
        notes.append(f"{_fingers_word(len(sch.fingers))} fingers: ignored "
                     + ", ".join(sorted(ignored)))
    values = {**_raw_flatten(sch.defaults(), sections), **user}
    obj_geometry = {"object.D_i", "object.d", "object.W_m", "object.W_t", "object.h", "object.m"}
    polyhedral = sch.manifest.get("object") == "polyhedron"
    shape = None
    if polyhedral:
        shape = face_params.resolve(values, sch.manifest, set(user))
        if shape is not None:
            values.update(shape.values)
            notes += shape.notes
    elif sch.manifest.get("object") == "surface":
        smooth = surface.resolve(values, set(user))
        if smooth is not None:
            values.update(smooth.values)
            notes += smooth.notes
    elif obj_geometry & set(user) and "object.I" not in user:
        values["object.I"] = box_inertia(
            _number("object.m", values["object.m"]),
            _number("object.D_i", values["object.D_i"]) + _number("object.d", values["object.d"]),
            _number("object.W_m", values["object.W_m"]) + _number("object.W_t", values["object.W_t"]),
            _number("object.h", values["object.h"]))
        notes.append("object.I from the uniform-box formula (size or mass changed, no inertia "
                     "given)")

    blocks: dict[str, Any] = {}
    for b in sch.manifest["parameters"]["layout"]:
        key = b["name"]
        blocks[key] = _parse(key, values[key], b["shape"])
        check_constraint(key, blocks[key], b["constraint"], blocks)

    def finger(name: str) -> FingerParams:
        n = sch.dof[name]
        own = {k.split(".", 1)[1]: v for k, v in blocks.items() if k.split(".", 1)[0] == name}
        n_hat = _vector(f"{name}.N_hat0", values[f"{name}.N_hat0"], 3) \
            if f"{name}.N_hat0" in known else None
        return FingerParams(name=name, blocks=own,
                            q0=_vector(f"{name}.q0", values[f"{name}.q0"], n),
                            qd0=_vector(f"{name}.qd0", values[f"{name}.qd0"], n), N_hat0=n_hat)

    own_sections = {*sch.fingers, "object"}   # the rest are the model's own blocks
    o = {k.split(".", 1)[1]: v for k, v in blocks.items() if k.startswith("object.")}
    box = {k: o.pop(k) for k in BOX_KEYS if k in o}
    smooth_shape = {k: o.pop(k) for k in SURFACE_KEYS if k in o}
    obj = ObjectParams(**o, x0=_vector("object.x0", values["object.x0"], 3),
                       R0=_matrix("object.R0", values["object.R0"], 3),
                       xd0=_vector("object.xd0", values["object.xd0"], 3),
                       w0=_vector("object.w0", values["object.w0"], 3),
                       shape=Box(**box) if box else
                       Superellipsoid(**smooth_shape) if smooth_shape else
                       TouchedFaces() if shape is None else
                       Polyhedron(faces=tuple(f.to_dict() for f in shape.faces),
                                  contacts=dict(shape.contacts)))
    integ = {}
    for k in _INTEGRATOR_KEYS:
        key = f"integrator.{k}"
        if key in values:
            if k == "max_steps":
                v = values[key]
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ConfigError(f"{key} = {_fmt(v)}: expected an integer")
                integ[k] = v
            elif k == "method":
                integ[k] = values[key]
            else:
                integ[k] = _number(key, values[key])
    checks = {}
    for k in _CHECK_KEYS:
        key = f"checks.{k}"
        if key in values:
            checks[k] = _number(key, values[key]) if k == "mu_max" else values[key]
    contact = contact_options.from_values(values, list(sch.fingers))
    if not contact.coulomb and contact.given():
        notes.append("contact.model = \"rolling\": the friction coefficients are not used "
                     "(the rolling contacts never slip)")
    params = Params(
        model=sch.ref, hand=tuple(finger(n) for n in sch.fingers), object=obj, contact=contact,
        blocks={k: v for k, v in blocks.items() if k.split(".", 1)[0] not in own_sections},
        t_end=_number("t_end", values.get("t_end", 5.0)),
        integrator=IntegratorOptions(**integ), notes=tuple(notes), checks=CheckOptions(**checks))
    # --- initial grasp: joint angles by inverse kinematics when grasp.* is given ---
    grasp_user = {k: v for k, v in user.items() if k.startswith("grasp.")}
    if grasp_user:
        params = resolve_grasp(params, grasp_user)
    return params


def on_model(params: Params, model: str, obj: dict[str, Any]) -> Params:
    """The same run on another model with the object geometry `obj` (what an [object] table
    gives: a polyhedron's faces, prism or wedge and contacts, or a box's distances): every
    other value carries over, the geometry of the model it leaves does not. E.g. a box run on
    the polyhedral model with the box as faces."""
    d = params.to_dict()
    d["object"] = {**{k: d["object"][k] for k in _OBJECT_FIELDS}, **obj}
    d["model"]["name"] = model
    return from_dict(d)


def load_toml(path: str | Path) -> dict:
    """Read a configuration (TOML; textfile.read's rules: a regular file of at most 1 MiB,
    UTF-8 with or without a BOM, bounded nesting); errors name the file: syntax errors with
    line and column."""
    return textfile.read(path, textfile.CONFIG)


def table1() -> Params:
    """Table I (three fingers), the default run."""
    return from_dict()

__all__ = ["Params", "FingerParams", "ObjectParams", "IntegratorOptions", "GraspParams",
           "GraspFinger", "from_dict",
           "load_toml", "table1", "pack", "replace", "box_inertia", "on_model"]
