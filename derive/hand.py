"""The hand as data: read a hand file (TOML) into fingers, faces and default parameters.

A hand file (hands/three_finger.toml, hands/two_finger.toml, or a user's) names each finger,
its root, joint-axis sequence, link axis and the object face it touches, the controller
("tahara" or "pair") and the default value of every run-time parameter (docs/model.md §1–§2).
Nothing here is symbolic: the derivation (kinematics, contact, equations) reads these
descriptions, so every hand is the same code run with another `Hand`.
"""
from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

AXES = "xyz"
FORMAT = 1
CONTROLLERS = ("tahara", "pair")
# hands/ beside derive/ (a source checkout), or tripfinger/hands beside tripfinger/_derive.
HANDS_DIR = Path(__file__).resolve().parent.parent / "hands"


class HandError(ValueError):
    """A hand file that cannot describe a hand (one line: file, key, what is allowed)."""


@dataclass(frozen=True)
class Face:
    """The object face a fingertip touches.

    `normal` is the object axis ("X" or "Y") of the face's outward normal, `sign` its
    direction (+1: +r_normal), `distance` the object parameter naming the face's distance from
    the object's centre, and `tangents` the two object axes of the contact coordinates (11).
    """

    normal: str
    sign: int
    distance: str
    tangents: tuple[str, str]


# The box's four side faces (docs/model.md §1), by the name a hand file uses.
BOX_FACES = {
    "+X": Face(normal="X", sign=+1, distance="D_i", tangents=("Y", "Z")),
    "-X": Face(normal="X", sign=-1, distance="d", tangents=("Y", "Z")),
    "+Y": Face(normal="Y", sign=+1, distance="W_m", tangents=("X", "Z")),
    "-Y": Face(normal="Y", sign=-1, distance="W_t", tangents=("X", "Z")),
}


@dataclass(frozen=True)
class Finger:
    """One serial finger.

    `joints[k]` lists the elementary rotation axes (of the moving frame) that come before
    link k+1; link k's frame is the product of every rotation up to and including group k.
    Links point along `link_axis` of their own frame. The tip hemisphere's centre x_0j is
    at the end of the last link. `defaults` holds the finger's default parameter values
    (keys of parameters.finger_blocks) and its initial joint angles q0.
    """

    name: str
    joints: tuple[tuple[str, ...], ...]
    link_axis: str
    face: Face
    root: tuple[float, float, float]
    q0: tuple[float, ...]
    defaults: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def dof(self) -> int:
        return sum(len(g) for g in self.joints)

    @property
    def n_links(self) -> int:
        return len(self.joints)


@dataclass(frozen=True)
class Hand:
    """A set of fingers, the controller family that drives them and the box's defaults.

    `controller` is "tahara" (the paper's (1), (32)–(34) with the adaptive N̂_j, for any
    number of fingers) or "pair" (two opposed fingers, docs/model.md §9, no adaptive term).
    `source` is the hand file's bytes (hashed into the manifest).
    """

    name: str
    fingers: tuple[Finger, ...]
    controller: str
    defaults: dict[str, dict[str, Any]] = field(default_factory=dict, compare=False)
    source: bytes = field(default=b"", compare=False, repr=False)

    @property
    def adaptive(self) -> bool:
        """Whether the controller carries the adaptive estimates N̂_j (33)."""
        return self.controller == "tahara"

    @property
    def source_sha256(self) -> str:
        return hashlib.sha256(self.source).hexdigest()


def _need(where: str, table: dict, key: str, kind: type | tuple[type, ...]) -> Any:
    if key not in table:
        raise HandError(f"{where}: missing key {key!r}")
    v = table[key]
    if not isinstance(v, kind) or isinstance(v, bool):
        raise HandError(f"{where}.{key} = {v!r}: wrong type")
    return v


def _numbers(where: str, v: Any, n: int | None = None) -> tuple[float, ...]:
    if not isinstance(v, list) or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                      for x in v):
        raise HandError(f"{where} = {v!r}: expected a list of numbers")
    if n is not None and len(v) != n:
        raise HandError(f"{where} = {v!r}: expected {n} numbers")
    return tuple(float(x) for x in v)


def _finger(where: str, t: dict, shared: dict) -> Finger:
    name = _need(where, t, "name", str)
    if not name.isidentifier():
        raise HandError(f"{where}.name = {name!r}: must be an identifier (letters, digits, _)")
    where = f"finger {name!r}"
    joints = _need(where, t, "joints", list)
    if not joints or any(not isinstance(g, list) or not g or any(a not in AXES for a in g)
                         for g in joints):
        raise HandError(f"{where}.joints = {joints!r}: expected one non-empty list of axes "
                        f"({', '.join(AXES)}) per link")
    link_axis = _need(where, t, "link_axis", str)
    if link_axis not in AXES:
        raise HandError(f"{where}.link_axis = {link_axis!r}: must be one of x, y, z")
    face = _need(where, t, "face", str)
    if face not in BOX_FACES:
        raise HandError(f"{where}.face = {face!r}: must be one of {', '.join(BOX_FACES)}")
    dof = sum(len(g) for g in joints)
    q0 = _numbers(f"{where}.q0", _need(where, t, "q0", list), dof)
    defaults = {**shared, **{k: v for k, v in t.items()
                             if k not in ("name", "joints", "link_axis", "face", "root", "q0")}}
    root = _numbers(f"{where}.root", _need(where, t, "root", list), 3)
    return Finger(name=name, joints=tuple(tuple(g) for g in joints), link_axis=link_axis,
                  face=BOX_FACES[face], root=root, q0=q0, defaults=defaults)  # type: ignore[arg-type]


def parse_hand(text: str, where: str = "hand") -> Hand:
    """A Hand from a hand file's text; every problem is one HandError line."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HandError(f"{where}: TOML syntax error: {exc}") from None
    fmt = data.get("format")
    if fmt != FORMAT:
        raise HandError(f"{where}: format = {fmt!r}; this derive reads hand files of format "
                        f"{FORMAT}")
    name = _need(where, data, "name", str)
    if not name.isidentifier():
        raise HandError(f"{where}: name = {name!r}: must be an identifier (letters, digits, _)")
    controller = _need(where, data, "controller", str)
    if controller not in CONTROLLERS:
        raise HandError(f"{where}: controller = {controller!r}: must be one of "
                        f"{', '.join(CONTROLLERS)}")
    shared = data.get("finger_defaults", {})
    tables = _need(where, data, "finger", list)
    fingers = tuple(_finger(f"{where}: finger[{i}]", t, shared) for i, t in enumerate(tables))
    names = [f.name for f in fingers]
    if len(set(names)) != len(names):
        raise HandError(f"{where}: finger names {names} repeat")
    if controller == "pair" and len(fingers) != 2:
        raise HandError(f"{where}: controller \"pair\" needs exactly 2 fingers, got {len(fingers)}")
    if len(fingers) < 2:
        raise HandError(f"{where}: a grasp needs at least 2 fingers, got {len(fingers)}")
    defaults = {sec: dict(data.get(sec, {})) for sec in ("object", "control", "model")}
    return Hand(name=name, fingers=fingers, controller=controller, defaults=defaults,
                source=text.encode())


def load_hand(path: str | Path) -> Hand:
    """Read a hand file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise HandError(f"hand file {str(p)!r}: cannot be read ({exc.strerror})") from None
    return parse_hand(text, f"hand file {p.name!r}")


def shipped_hands() -> dict[str, Path]:
    """The hands `make derive` derives: every hands/*.toml of the project, by name."""
    return {p.stem: p for p in sorted(HANDS_DIR.glob("*.toml"))}


def shipped(name: str) -> Hand:
    return load_hand(shipped_hands()[name])
