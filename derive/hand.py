"""The hand as data: read a hand file (TOML) into fingers, faces and default parameters.

A hand file (hands/three_finger.toml, hands/two_finger.toml, or a user's) names each finger,
its root, joint-axis sequence, link axis and the object face it touches, the controller
("tahara" or "pair") and the default value of every run-time parameter (docs/model.md §1–§2).
`object_shape = "polyhedron"` with `max_edges` makes each finger's face a run-time parameter
(PolyFace; docs/README-objects.md); `extends = "other.toml"` starts from another hand file
beside this one (tables merged key by key, fingers by name).
Nothing here is symbolic: the derivation (kinematics, contact, equations) reads these
descriptions, so every hand is the same code run with another `Hand`.
"""
from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tripfinger.base import textfile
from tripfinger.base.errors import ConfigError

from .chain import CHAIN_KEYS, Chain, ChainError, parse_chain

AXES = "xyz"
FORMAT = 2      # the newest hand-file format this derive reads
FORMATS = (1, 2)
CONTROLLERS = ("tahara", "pair")
# hands/ beside derive/ (a source checkout), or tripfinger/hands beside tripfinger/_derive.
HANDS_DIR = Path(__file__).resolve().parent.parent / "hands"


class HandError(ValueError):
    """A hand file that cannot describe a hand (one line: file, key, what is allowed)."""


FORMAT1_KEYS = ("joints", "link_axis")
ROBOT_KEYS = ("urdf", "mjcf")     # a format-2 hand's chains from a robot description
IMPORT_KEYS = ("tip_link", "base_link")


class HandEnvironmentError(RuntimeError):
    """What reading the hand needs is not installed (Pinocchio for URDF, MuJoCo for MJCF;
    exit 3)."""


@dataclass(frozen=True)
class Face:
    """The object face a fingertip touches.

    `normal` is the object axis ("X", "Y" or "Z") of the face's outward normal, `sign` its
    direction (+1: +r_normal), `distance` the object parameter naming the face's distance from
    the object's centre (`half`: half that parameter, the top and bottom faces at ±h/2 of the
    box whose centre is at mid-height), and `tangents` the two object axes of the contact
    coordinates (11).
    """

    normal: str
    sign: int
    distance: str
    tangents: tuple[str, str]
    half: bool = False


# The box's six faces (docs/model.md §1), by the name a hand file uses: four sides at their
# own distances and the top and bottom at ±h/2.
BOX_FACES = {
    "+X": Face(normal="X", sign=+1, distance="D_i", tangents=("Y", "Z")),
    "-X": Face(normal="X", sign=-1, distance="d", tangents=("Y", "Z")),
    "+Y": Face(normal="Y", sign=+1, distance="W_m", tangents=("X", "Z")),
    "-Y": Face(normal="Y", sign=-1, distance="W_t", tangents=("X", "Z")),
    "+Z": Face(normal="Z", sign=+1, distance="h", tangents=("X", "Y"), half=True),
    "-Z": Face(normal="Z", sign=-1, distance="h", tangents=("X", "Y"), half=True),
}


@dataclass(frozen=True)
class PolyFace:
    """A face of the convex polyhedral object (docs/README-objects.md) whose geometry is a
    run-time parameter of the finger: the object-frame outward unit normal n, two tangents
    (t_u, t_v) completing an orthonormal frame, the offset c of the face's plane from the
    centre of mass (n·p = c on the face) and the face polygon as `max_edges` half-planes
    a_k u + b_k v <= c_k in the face's tangent coordinates (u, v) (unused rows padded with the
    always-true 0·u + 0·v <= 1). Only `max_edges` is structural: one compiled model serves
    every convex polyhedron whose touched faces have at most that many edges. `name` is the
    face of the hand file's default object the finger touches (the runtime reassigns it).
    """

    name: str
    max_edges: int
    tangents: tuple[str, str] = ("u", "v")


@dataclass(frozen=True)
class SurfaceFace:
    """The smooth convex surface of a superellipsoid object (derive/surface.py,
    docs/model.md §16): the finger's contact coordinates (u, v) are chart angles on the
    surface, states of the model with their own differential equations; the shape (semi-axes,
    exponents) is a run-time parameter. `name` is the box side the finger starts near (the
    hand file's face), for reports only."""

    name: str
    tangents: tuple[str, str] = ("u", "v")


OBJECTS = ("box", "polyhedron", "surface")


@dataclass(frozen=True)
class Finger:
    """One serial finger.

    Format 1 (the paper's shape): `joints[k]` lists the elementary rotation axes (of the moving frame) that come before
    link k+1; link k's frame is the product of every rotation up to and including group k.
    Links point along `link_axis` of their own frame. The tip hemisphere's centre x_0j is
    at the end of the last link. `defaults` holds the finger's default parameter values
    (keys of parameters.finger_blocks) and its initial joint angles q0; its link lengths,
    mass centres, masses and inertias are run-time parameters.
    Format 2: `chain` (derive/chain.py) gives every joint's origin and axis, every link's
    inertia, the tip and the dome axis as exact constants of the derivation; `joints` is
    empty and `link_axis` "".
    """

    name: str
    joints: tuple[tuple[str, ...], ...]
    link_axis: str
    face: Face | PolyFace | SurfaceFace
    root: tuple[float, float, float]
    q0: tuple[float, ...]
    defaults: dict[str, Any] = field(default_factory=dict, compare=False)
    chain: Chain | None = None

    @property
    def dof(self) -> int:
        if self.chain is not None:
            return self.chain.dof
        return sum(len(g) for g in self.joints)

    @property
    def n_links(self) -> int:
        if self.chain is not None:
            return self.chain.dof
        return len(self.joints)

    def record(self) -> dict:
        """The manifest's description of the finger's structure (its face aside)."""
        if self.chain is None:
            return {"name": self.name, "dof": self.dof, "links": self.n_links,
                    "joints": [list(g) for g in self.joints], "link_axis": self.link_axis}
        return {"name": self.name, "dof": self.dof, "links": self.n_links,
                "joint_names": [j.name for j in self.chain.joints]}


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
    object: str = "box"
    source: bytes = field(default=b"", compare=False, repr=False)

    @property
    def adaptive(self) -> bool:
        """Whether the controller carries the adaptive estimates N̂_j (33)."""
        return self.controller == "tahara"

    @property
    def polyhedral(self) -> bool:
        """Whether the object is the run-time polyhedron (faces as parameters), not the box."""
        return self.object == "polyhedron"

    @property
    def curved(self) -> bool:
        """Whether the object is the smooth superellipsoid (contact coordinates as state)."""
        return self.object == "surface"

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


def _imported(where: str, t: dict, robot: tuple[str, Path]) -> Chain:
    """A finger's chain from the hand's URDF file (derive/importer.py) or MJCF file
    (derive/mjcf_import.py), named by its tip link (and base link): an MJCF body."""
    from . import importer, mjcf_import
    kind, path = robot
    extra = [k for k in ("joint", "tip", "root", "root_rpy") if k in t]
    if extra:
        raise HandError(f"{where}.{extra[0]}: the chain comes from the {kind} file; give "
                        "tip_link (and base_link) only")
    tip = _need(where, t, "tip_link", str)
    base = t.get("base_link")
    if base is not None and not isinstance(base, str):
        raise HandError(f"{where}.base_link = {base!r}: expected a link name")
    dome = _numbers(f"{where}.dome", t["dome"], 3) if "dome" in t else None
    try:
        if kind == "mjcf":
            return mjcf_import.import_chain(str(path), tip, base, dome, where)  # type: ignore
        return importer.import_chain(str(path), kind, tip, base, dome, where)  # type: ignore
    except importer.ImportError_ as exc:
        raise HandError(f"{where}: {exc}" if not str(exc).startswith(where) else str(exc)) \
            from None
    except importer.MissingReader as exc:
        raise HandEnvironmentError(str(exc)) from None


def _finger(where: str, t: dict, shared: dict, max_edges: int | None, fmt: int,
            robot: tuple[str, Path] | None = None, curved: bool = False) -> Finger:
    name = _need(where, t, "name", str)
    if not name.isidentifier():
        raise HandError(f"{where}.name = {name!r}: must be an identifier (letters, digits, _)")
    where = f"finger {name!r}"
    face = _need(where, t, "face", str)
    if max_edges is None and face not in BOX_FACES:
        raise HandError(f"{where}.face = {face!r}: must be one of {', '.join(BOX_FACES)}")
    chain = None
    if fmt == 1:
        joints = _need(where, t, "joints", list)
        if not joints or any(not isinstance(g, list) or not g or any(a not in AXES for a in g)
                             for g in joints):
            raise HandError(f"{where}.joints = {joints!r}: expected one non-empty list of axes "
                            f"({', '.join(AXES)}) per link")
        link_axis = _need(where, t, "link_axis", str)
        if link_axis not in AXES:
            raise HandError(f"{where}.link_axis = {link_axis!r}: must be one of x, y, z")
        dof = sum(len(g) for g in joints)
        root = _numbers(f"{where}.root", _need(where, t, "root", list), 3)
        structural = ("name", "face", "root", "q0") + FORMAT1_KEYS
    else:
        stray = [k for k in FORMAT1_KEYS if k in t]
        if stray:
            raise HandError(f"{where}.{stray[0]}: a format-1 key; format 2 gives [[finger.joint]]"
                            " tables")
        try:
            chain = parse_chain(where, t) if robot is None else _imported(where, t, robot)
        except ChainError as exc:
            raise HandError(str(exc)) from None
        joints, link_axis, dof, root = (), "", chain.dof, chain.root
        structural = ("name", "face", "q0") + CHAIN_KEYS + IMPORT_KEYS
    q0 = _numbers(f"{where}.q0", _need(where, t, "q0", list), dof)
    defaults = {**shared, **{k: v for k, v in t.items() if k not in structural}}
    return Finger(name=name, joints=tuple(tuple(g) for g in joints), link_axis=link_axis,
                  face=SurfaceFace(face) if curved else
                  BOX_FACES[face] if max_edges is None else PolyFace(face, max_edges),
                  root=root, q0=q0, defaults=defaults, chain=chain)  # type: ignore[arg-type]


def _merge(base: dict, over: dict) -> dict:
    """A hand file over the one it extends: tables merged key by key, fingers by name."""
    out = {**base}
    for k, v in over.items():
        if k == "finger" and isinstance(v, list) and isinstance(base.get(k), list):
            mine = {t.get("name"): t for t in v if isinstance(t, dict)}
            out[k] = [{**t, **mine.pop(t.get("name"), {})} for t in base[k]] + list(mine.values())
        elif isinstance(v, dict) and isinstance(base.get(k), dict):
            out[k] = {**base[k], **v}
        else:
            out[k] = v
    return out


def read_hand_text(p: Path, where: str) -> str:
    """A hand file's text through the runtime's one bounded reader (tripfinger's textfile: a
    regular file of at most 1 MiB, never a pipe or device, UTF-8); its refusal as a
    HandError."""
    try:
        return textfile.read_text(p, textfile.HAND.max_bytes, where, textfile.HAND.too_large)
    except ConfigError as exc:
        raise HandError(str(exc)) from None


def _read(text: str, where: str, folder: Path | None, depth: int = 0) -> tuple[dict, bytes]:
    """A hand file's data with `extends = "other.toml"` (a file beside it) resolved, and the
    bytes of every file it was read from (hashed into the manifest)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise HandError(f"{where}: TOML syntax error: {exc}") from None
    parent = data.pop("extends", None)
    if parent is None:
        return data, text.encode()
    if not isinstance(parent, str) or folder is None or depth > 4:
        raise HandError(f"{where}: extends = {parent!r}: expected the name of a hand file "
                        "beside this one")
    p = folder / parent
    base_text = read_hand_text(p, f"{where}: extends = {parent!r}")
    base, base_bytes = _read(base_text, f"hand file {p.name!r}", p.parent, depth + 1)
    return _merge(base, data), base_bytes + b"\0" + text.encode()


def _robot(where: str, data: dict, folder: Path | None, fmt: int) -> tuple[str, Path] | None:
    """The hand's URDF or MJCF file (`urdf = "..."` or `mjcf = "..."`, a path relative to
    the hand file)."""
    given = [k for k in ROBOT_KEYS if k in data]
    if not given:
        return None
    if fmt != 2 or len(given) > 1 or not isinstance(data[given[0]], str):
        raise HandError(f"{where}: {given[0]} = {data[given[0]]!r}: a format-2 hand file names "
                        "one URDF or MJCF file (a path relative to the hand file)")
    return given[0], (folder or Path(".")) / data[given[0]]


def parse_hand(text: str, where: str = "hand", folder: Path | None = None) -> Hand:
    """A Hand from a hand file's text; every problem is one HandError line. `folder` is where
    a file named by `extends` is looked for."""
    data, source = _read(text, where, folder)
    fmt = data.get("format")
    if fmt not in FORMATS or isinstance(fmt, bool):
        raise HandError(f"{where}: format = {fmt!r}; this derive reads hand files of format "
                        f"{' or '.join(map(str, FORMATS))}")
    name = _need(where, data, "name", str)
    if not name.isidentifier():
        raise HandError(f"{where}: name = {name!r}: must be an identifier (letters, digits, _)")
    controller = _need(where, data, "controller", str)
    if controller not in CONTROLLERS:
        raise HandError(f"{where}: controller = {controller!r}: must be one of "
                        f"{', '.join(CONTROLLERS)}")
    obj = data.get("object_shape", "box")
    if obj not in OBJECTS:
        raise HandError(f"{where}: object_shape = {obj!r}: must be one of {', '.join(OBJECTS)}")
    max_edges = None
    if obj == "polyhedron":
        max_edges = _need(where, data, "max_edges", int)
        if max_edges < 3:
            raise HandError(f"{where}: max_edges = {max_edges!r}: a face has at least 3 edges")
    shared = data.get("finger_defaults", {})
    tables = _need(where, data, "finger", list)
    robot = _robot(where, data, folder, fmt)
    if robot is not None and robot[1].is_file():  # its numbers are the hand's: hashed too
        source += b"\0" + robot[1].read_bytes()
    fingers = tuple(_finger(f"{where}: finger[{i}]", t, shared, max_edges, fmt, robot,
                            obj == "surface")
                    for i, t in enumerate(tables))
    names = [f.name for f in fingers]
    if len(set(names)) != len(names):
        raise HandError(f"{where}: finger names {names} repeat")
    if controller == "pair" and len(fingers) != 2:
        raise HandError(f"{where}: controller \"pair\" needs exactly 2 fingers, got {len(fingers)}")
    if len(fingers) < 2:
        raise HandError(f"{where}: a grasp needs at least 2 fingers, got {len(fingers)}")
    defaults = {sec: dict(data.get(sec, {})) for sec in ("object", "control", "model")}
    return Hand(name=name, fingers=fingers, controller=controller, defaults=defaults,
                source=source, object=obj)


def load_hand(path: str | Path) -> Hand:
    """Read a hand file."""
    p = Path(path)
    text = read_hand_text(p, f"hand file {str(p)!r}")
    return parse_hand(text, f"hand file {p.name!r}", p.parent)


def shipped_hands() -> dict[str, Path]:
    """The hands `make derive` derives: every hands/*.toml of the project, by name."""
    return {p.stem: p for p in sorted(HANDS_DIR.glob("*.toml"))}


def shipped(name: str) -> Hand:
    return load_hand(shipped_hands()[name])
