"""A polyhedral configuration as a polyhedral model's values: which face each finger touches
(object.contacts over the hand file's defaults), the faces moved to the centre of mass, and
each finger's face_* parameters (normal, tangents, offset and the face's half-planes, padded
to the model's edge count), with object.I of the uniform solid unless given."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.errors import ConfigError
from ..base.values import _number
from .polyhedron import Face, MassProperties, _vec, check_closed, faces_of, mass_properties


@dataclass(frozen=True)
class Resolved:
    """A polyhedral configuration turned into model values."""

    faces: list[Face]              # in the object frame (origin at the centre of mass)
    contacts: dict[str, str]       # finger -> face name
    mass: MassProperties
    values: dict[str, Any]         # <finger>.face_* and (unless given) object.I
    notes: list[str]


def contacts_of(value: Any, fingers: list[str], defaults: dict[str, str],
                names: list[str]) -> dict[str, str]:
    """object.contacts over the hand file's defaults, every face checked to exist."""
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise ConfigError(f"object.contacts = {value!r}: expected a table finger = \"face\"")
    extra = set(value) - set(fingers)
    if extra:
        raise ConfigError(f"object.contacts: unknown finger {sorted(extra)[0]!r} (fingers: "
                          f"{', '.join(fingers)})")
    out = {**defaults, **value}
    for f in fingers:
        if out[f] not in names:
            raise ConfigError(f"object.contacts.{f} = {out[f]!r}: the object has no such face "
                              f"(faces: {', '.join(names)})")
    return out


def resolve(values: dict[str, Any], manifest: dict, given: set[str]) -> Resolved | None:
    """The face parameters of a polyhedral model from the configuration's object, or None if
    the configuration gives no polyhedron (the model's defaults then stand). `values` are the
    configuration over the model's defaults, `given` the keys the user set (an object.I of
    the defaults is Table I's box's, not this solid's)."""
    faces = faces_of(values)
    if faces is None:
        return None
    check_closed(faces)
    fingers = [f["name"] for f in manifest["fingers"]]
    defaults = {f["name"]: f["face"]["default"] for f in manifest["fingers"]}
    contacts = contacts_of(values.get("object.contacts"), fingers, defaults,
                           [f.name for f in faces])
    m = _number("object.m", values["object.m"])
    mass = mass_properties(faces, m)
    notes = []
    if "object.com" in given:
        com = _vec("object.com", values["object.com"], 3)
    else:
        com = mass.com
        notes.append("object: centre of mass of the uniform solid "
                     f"{np.round(com * 1e3, 4).tolist()} mm (frame of the faces)")
    moved = [f.moved(com) for f in faces]
    out: dict[str, Any] = {}
    if "object.I" not in given:
        out["object.I"] = tuple(tuple(float(x) for x in row) for row in mass.inertia)
        notes.append("object.I of the uniform solid (no inertia given)")
    by_name = {f.name: f for f in moved}
    for rec in manifest["fingers"]:
        name, n_edges = rec["name"], rec["face"]["max_edges"]
        face = by_name[contacts[name]]
        rows = face.half_planes()
        if len(rows) > n_edges:
            raise ConfigError(f"object.contacts.{name} = {face.name!r}: the face has "
                              f"{len(rows)} edges, the model {manifest['model']!r} at most "
                              f"{n_edges}")
        rows = np.vstack([rows, np.tile([0.0, 0.0, 1.0], (n_edges - len(rows), 1))])
        out.update({f"{name}.face_normal": tuple(face.normal), f"{name}.face_u":
                    tuple(face.tangents[0]), f"{name}.face_v": tuple(face.tangents[1]),
                    f"{name}.face_offset": face.offset, f"{name}.face_a": tuple(rows[:, 0]),
                    f"{name}.face_b": tuple(rows[:, 1]), f"{name}.face_c": tuple(rows[:, 2])})
    return Resolved(moved, contacts, mass, {k: _plain(v) for k, v in out.items()}, notes)


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return tuple(_plain(x) for x in v)
    return float(v)
