"""The grasped object as a convex polyhedron (docs/README-objects.md): its faces from a
configuration, their checks and the solid's mass properties (face_params.py turns them into a
polyhedral model's parameters, hands/three_finger_polyhedron.toml).

A configuration gives the object in one of three forms under [object]:

    [[object.faces]]   name, normal (outward, unit), offset (n·p = offset on the face),
                       polygon (vertices [u, v] in the face's tangent coordinates, either
                       orientation), tangents (optional: [t_u, t_v], orthonormal with n)
    [object.prism]     section = [[x, y], ...] (a convex polygon), h: a right prism along Z,
                       faces named side0.. (side k from vertex k to k+1), top and bottom
    [object.wedge]     angle [deg] and the box's D_i, d, W, h: Table I's box with its +Y and
                       -Y faces tilted by angle/2 each towards each other (apart towards -X);
                       faces named +X, +Y, -X, -Y, top, bottom

and `object.contacts = {finger = "face name", ...}` (default: the faces the model's hand file
names). The geometry is given in a frame of the user's choosing; the object frame of the
model is that frame moved to the centre of mass (the uniform solid's, unless `object.com`
is given), so `object.x0` is where the centre of mass starts. `object.m` is the mass;
`object.I` defaults to the uniform solid's inertia about the centre of mass.

Everything here is NumPy: the runtime never needs SymPy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.errors import ConfigError
from ..base.values import _number, _positive, _vector

# Geometric tolerance relative to the object's size (unit normals and orthonormal tangents are
# checked to UNIT_TOL absolutely).
REL_TOL = 1e-9
UNIT_TOL = 1e-9
# Configuration keys of [object] that describe a polyhedron (polyhedral models only).
KEYS = ["faces", "prism", "wedge", "contacts", "com"]
FACE_KEYS = {"name", "normal", "offset", "polygon", "tangents"}


@dataclass(frozen=True)
class Face:
    """One face: outward unit normal n, tangents (t_u, t_v), plane offset c (n·p = c) and the
    polygon's vertices in (u, v), counter-clockwise in (u, v)."""

    name: str
    normal: np.ndarray
    tangents: tuple[np.ndarray, np.ndarray]
    offset: float
    polygon: np.ndarray          # (k, 2)

    def points(self) -> np.ndarray:
        """The polygon's vertices in 3-D, (k, 3)."""
        t_u, t_v = self.tangents
        return (self.offset * self.normal[None, :] + self.polygon[:, :1] * t_u[None, :]
                + self.polygon[:, 1:] * t_v[None, :])

    def half_planes(self) -> np.ndarray:
        """Rows (a, b, c), unit (a, b), with a u + b v <= c inside the polygon, one per edge."""
        p = self.polygon
        d = np.roll(p, -1, axis=0) - p
        ab = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
        return np.column_stack([ab, np.sum(ab * p, axis=1)])

    def to_dict(self) -> dict[str, Any]:
        """The face as a [[object.faces]] table (plain floats); parse_faces reads it back
        exactly."""
        return {"name": self.name, "normal": [float(x) for x in self.normal],
                "offset": float(self.offset),
                "polygon": [[float(u), float(v)] for u, v in self.polygon],
                "tangents": [[float(x) for x in t] for t in self.tangents]}

    def moved(self, shift: np.ndarray) -> "Face":
        """The same face in a frame whose origin is at `shift` (old frame)."""
        t_u, t_v = self.tangents
        return Face(self.name, self.normal, self.tangents, self.offset - float(self.normal @ shift),
                    self.polygon - np.array([t_u @ shift, t_v @ shift])[None, :])


@dataclass(frozen=True)
class MassProperties:
    """Of the uniform solid of mass m: volume [m³], centre of mass [m] and inertia about it
    [kg m²] (frame of the faces)."""

    volume: float
    com: np.ndarray
    inertia: np.ndarray


def _vec(key: str, v: Any, n: int) -> np.ndarray:
    return np.array(_vector(key, v, n))


def default_tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """t_v: the object's Z made orthogonal to n (Y for a face facing ±Z); t_u: X (else Y) made
    orthogonal to both. For the box's side faces these are the box's (Y, Z) and (X, Z)."""
    def ortho(e: np.ndarray, against: list[np.ndarray]) -> np.ndarray:
        for a in against:
            e = e - (a @ e) * a
        return e

    eye = np.eye(3)
    t_v = next(ortho(e, [n]) for e in (eye[2], eye[1]) if abs(n @ e) < 0.9)
    t_v = t_v / np.linalg.norm(t_v)
    t_u = next(r for r in (ortho(e, [n, t_v]) for e in eye) if np.linalg.norm(r) > 0.3)
    return t_u / np.linalg.norm(t_u), t_v


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _polygon(where: str, v: Any, scale: float) -> np.ndarray:
    """A convex polygon's vertices, made counter-clockwise; refused if not convex."""
    if not isinstance(v, (list, tuple)) or len(v) < 3:
        raise ConfigError(f"{where}.polygon = {v!r}: expected at least 3 vertices [u, v]")
    p = np.array([_vec(f"{where}.polygon[{i}]", x, 2) for i, x in enumerate(v)])
    if np.allclose(p[0], p[-1]):
        p = p[:-1]
    area2 = float(np.sum(_cross2(p, np.roll(p, -1, axis=0))))
    if abs(area2) <= (REL_TOL * scale) ** 2:
        raise ConfigError(f"{where}.polygon: zero area")
    if area2 < 0:
        p = p[::-1]
    d = np.roll(p, -1, axis=0) - p
    turn = _cross2(d, np.roll(d, -1, axis=0))
    if np.any(turn < -REL_TOL * scale * np.abs(d).max()):
        k = int(np.argmin(turn))
        raise ConfigError(f"{where}.polygon: not convex (it turns the other way at vertex "
                          f"{(k + 1) % len(p)})")
    return p


def _unit(key: str, v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    if abs(norm - 1) > UNIT_TOL:
        raise ConfigError(f"{key} = {v.tolist()!r}: not a unit vector (|n| = {norm:.12g})")
    return v


def parse_faces(value: Any) -> list[Face]:
    """[[object.faces]] as Face records (each face checked on its own)."""
    if not isinstance(value, list) or len(value) < 4:
        raise ConfigError("object.faces: expected an array of at least 4 tables [[object.faces]]")
    raw = []
    for i, t in enumerate(value):
        where = f"object.faces[{i}]"
        if not isinstance(t, dict):
            raise ConfigError(f"{where}: expected a table (name, normal, offset, polygon)")
        extra = set(t) - FACE_KEYS
        if extra:
            raise ConfigError(f"{where}: unknown key {sorted(extra)[0]!r} (allowed: "
                              f"{', '.join(sorted(FACE_KEYS))})")
        for k in ("name", "normal", "offset", "polygon"):
            if k not in t:
                raise ConfigError(f"{where}: missing key {k!r}")
        if not isinstance(t["name"], str) or not t["name"]:
            raise ConfigError(f"{where}.name = {t['name']!r}: expected a face name")
        raw.append(t)
    scale = max(abs(float(np.max(np.abs(np.array(t["polygon"], dtype=float)))))
                for t in raw if isinstance(t["polygon"], list) and t["polygon"]) or 1.0
    faces = []
    for i, t in enumerate(raw):
        where = f"object.faces[{i}] ({t['name']!r})"
        n = _unit(f"{where}.normal", _vec(f"{where}.normal", t["normal"], 3))
        offset = _number(f"{where}.offset", t["offset"])
        if "tangents" in t:
            tv = t["tangents"]
            if not isinstance(tv, list) or len(tv) != 2:
                raise ConfigError(f"{where}.tangents: expected two vectors [t_u, t_v]")
            tu_, tv_ = (_vec(f"{where}.tangents[{k}]", tv[k], 3) for k in range(2))
            check_frame(where, n, tu_, tv_)
            tangents = (tu_, tv_)
        else:
            tangents = default_tangents(n)
        faces.append(Face(t["name"], n, tangents, offset, _polygon(where, t["polygon"], scale)))
    names = [f.name for f in faces]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ConfigError(f"object.faces: face name {dup[0]!r} given twice")
    return faces


def check_frame(where: str, n: Any, t_u: Any, t_v: Any) -> None:
    """n, t_u, t_v orthonormal (to UNIT_TOL), else one ConfigError line."""
    F = np.array([n, t_u, t_v], dtype=float)
    err = np.abs(F @ F.T - np.eye(3)).max()
    if not err <= UNIT_TOL:
        raise ConfigError(f"{where}: normal and tangents are not orthonormal (|F Fᵀ − I| = "
                          f"{err:.3g})")


def face_from_points(name: str, n: np.ndarray, pts: np.ndarray) -> Face:
    """A face of outward normal n through the 3-D points pts (its polygon's vertices)."""
    t_u, t_v = default_tangents(n)
    offset = float(np.mean(pts @ n))
    return Face(name, n, (t_u, t_v), offset,
                _polygon(f"face {name!r}", [[float(p @ t_u), float(p @ t_v)] for p in pts], 1.0))


def prism(section: np.ndarray, h: float, names: list[str] | None = None) -> list[Face]:
    """The right prism of a convex polygon `section` (x, y) and height h, centred on z = 0."""
    p = _polygon("object.prism.section", section.tolist(), float(np.abs(section).max()))
    k = len(p)
    names = names or [f"side{i}" for i in range(k)]
    faces = []
    for i in range(k):
        a, b = p[i], p[(i + 1) % k]
        d = b - a
        n = np.array([d[1], -d[0], 0.0]) / np.linalg.norm(d)
        pts = np.array([[a[0], a[1], -h / 2], [b[0], b[1], -h / 2], [b[0], b[1], h / 2],
                        [a[0], a[1], h / 2]])
        faces.append(face_from_points(names[i], n, pts))
    for name, z in (("top", h / 2), ("bottom", -h / 2)):
        pts = np.column_stack([p, np.full(k, z)])
        faces.append(face_from_points(name, np.array([0.0, 0.0, math.copysign(1.0, z)]), pts))
    return faces


def wedge_section(angle_deg: float, D_i: float, d: float, W: float) -> np.ndarray:
    """The wedge's cross-section: the box's [−d, D_i] × [−W, W] with its ±Y sides turned by
    angle/2 each about their mid-points (x = 0) so that they close in towards −X (a negative
    angle: towards +X); vertex order makes side0..3 the +X, +Y, −X, −Y faces."""
    t = math.tan(math.radians(angle_deg) / 2)
    if not -180 < angle_deg < 180 or W - d * t <= 0 or W + D_i * t <= 0:
        raise ConfigError(f"object.wedge.angle = {angle_deg!r}: must lie in "
                          f"({-2 * math.degrees(math.atan(W / D_i)):.4g}, "
                          f"{2 * math.degrees(math.atan(W / d)):.4g}) degrees for this box "
                          "(the -X or +X face would vanish)")
    return np.array([[D_i, -(W + D_i * t)], [D_i, W + D_i * t], [-d, W - d * t],
                     [-d, -(W - d * t)]])


WEDGE_FACES = ["+X", "+Y", "-X", "-Y"]


def _table(key: str, v: Any, keys: set[str]) -> dict:
    if not isinstance(v, dict):
        raise ConfigError(f"{key} = {v!r}: expected a table [{key}]")
    extra = set(v) - keys
    if extra:
        raise ConfigError(f"{key}: unknown key {sorted(extra)[0]!r} (allowed: "
                          f"{', '.join(sorted(keys))})")
    missing = keys - set(v)
    if missing:
        raise ConfigError(f"{key}: missing key {sorted(missing)[0]!r}")
    return v


def faces_of(values: dict[str, Any]) -> list[Face] | None:
    """The polyhedron a configuration gives (object.faces, .prism or .wedge), or None."""
    given = [k for k in ("faces", "prism", "wedge") if f"object.{k}" in values]
    if not given:
        return None
    if len(given) > 1:
        raise ConfigError(f"object.{given[0]} and object.{given[1]} both given: give one shape")
    kind, v = given[0], values[f"object.{given[0]}"]
    if kind == "faces":
        return parse_faces(v)
    if kind == "prism":
        t = _table("object.prism", v, {"section", "h"})
        sec = t["section"]
        if not isinstance(sec, list) or len(sec) < 3:
            raise ConfigError("object.prism.section: expected at least 3 vertices [x, y]")
        pts = np.array([_vec(f"object.prism.section[{i}]", x, 2) for i, x in enumerate(sec)])
        return prism(pts, _positive_number("object.prism.h", t["h"]))
    t = _table("object.wedge", v, {"angle", "D_i", "d", "W", "h"})
    dims = {k: _positive_number(f"object.wedge.{k}", t[k]) for k in ("D_i", "d", "W", "h")}
    section = wedge_section(_number("object.wedge.angle", t["angle"]), dims["D_i"], dims["d"],
                            dims["W"])
    return prism(section, dims["h"], WEDGE_FACES)


def _positive_number(key: str, v: Any) -> float:
    return _positive(key, _number(key, v))


def check_closed(faces: list[Face]) -> None:
    """Every polygon edge is shared, reversed, with exactly one other face (the faces close
    into a solid), and every vertex lies inside every face's half-space (convexity)."""
    pts = [f.points() for f in faces]
    outward = [float(np.cross(*f.tangents) @ f.normal) for f in faces]
    # Orient each polygon counter-clockwise seen from outside.
    loops = [p if s > 0 else p[::-1] for p, s in zip(pts, outward)]
    allp = np.concatenate(pts)
    scale = float(np.abs(allp).max()) or 1.0
    tol = 1e-7 * scale
    edges = []
    for fi, p in enumerate(loops):
        for k in range(len(p)):
            edges.append((fi, k, p[k], p[(k + 1) % len(p)]))
    for fi, k, a, b in edges:
        mates = [gi for gi, _, c, d in edges if gi != fi and np.linalg.norm(c - b) < tol
                 and np.linalg.norm(d - a) < tol]
        if len(mates) != 1:
            raise ConfigError(
                f"object.faces: face {faces[fi].name!r}'s polygon does not close the solid (its "
                f"edge {np.round(a * 1e3, 4).tolist()}–{np.round(b * 1e3, 4).tolist()} mm is "
                f"shared with {len(mates)} other faces, not 1)")
    for f in faces:
        out = allp @ f.normal - f.offset
        if out.max() > tol:
            raise ConfigError(f"object.faces: not convex: a vertex lies {out.max() * 1e3:.4g} mm "
                              f"outside the plane of face {f.name!r}")


def mass_properties(faces: list[Face], m: float) -> MassProperties:
    """Volume, centre of mass and inertia about it of the uniform solid of mass m, by the
    divergence theorem: tetrahedra from the origin over each face's fan triangles,
    ∫ p pᵀ dV = Σ det/120 · (a aᵀ + b bᵀ + c cᵀ + (a + b + c)(a + b + c)ᵀ)."""
    vol, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    for f in faces:
        p = f.points()
        if float(np.cross(*f.tangents) @ f.normal) < 0:
            p = p[::-1]
        for k in range(1, len(p) - 1):
            a, b, c = p[0], p[k], p[k + 1]
            det = float(a @ np.cross(b, c))
            vol += det / 6
            first += det / 24 * (a + b + c)
            s = a + b + c
            second += det / 120 * (np.outer(a, a) + np.outer(b, b) + np.outer(c, c)
                                   + np.outer(s, s))
    com = first / vol
    rho = m / vol
    C = rho * second - m * np.outer(com, com)
    return MassProperties(vol, com, np.trace(C) * np.eye(3) - C)


__all__ = ["Face", "MassProperties", "check_closed", "check_frame", "default_tangents",
           "faces_of", "mass_properties", "prism", "wedge_section"]
