"""The grasped object's geometry, a type per kind: the paper's box (its face distances are the
box models' object.* blocks), a convex polyhedron given by the configuration, or only the
faces the fingers touch (a polyhedral model whose configuration gives no solid: the faces are
the fingers' face_* blocks). A run's `ObjectParams.shape` is one of them; code that needs
the geometry asks the shape, never which fields happen to be None."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar


@dataclass(frozen=True)
class Box:
    """The paper's box: centre-to-face distances D_i (+X), d (−X), W_m (+Y), W_t (−Y) and its
    height h, all in metres, object frame."""

    D_i: float
    d: float
    W_m: float
    W_t: float
    h: float
    kind: ClassVar[str] = "box"

    def blocks(self) -> dict[str, Any]:
        """The shape's object.* parameter blocks by their keys (without "object.")."""
        return {"D_i": self.D_i, "d": self.d, "W_m": self.W_m, "W_t": self.W_t, "h": self.h}

    def corners(self) -> list[tuple[float, float, float]]:
        """The 8 corners: corner i has X = D_i if i & 1 else −d, Y = W_m if i & 2 else −W_t,
        Z = h/2 if i & 4 else −h/2."""
        return [(self.D_i if i & 1 else -self.d, self.W_m if i & 2 else -self.W_t,
                 self.h / 2 if i & 4 else -self.h / 2) for i in range(8)]


@dataclass(frozen=True)
class Polyhedron:
    """A convex polyhedron as the configuration gave it, moved to the object frame (centre of
    mass at the origin): its [[object.faces]] tables (polyhedron.Face.to_dict) and the face
    each finger touches."""

    faces: tuple[dict, ...]
    contacts: dict[str, str]
    kind: ClassVar[str] = "polyhedron"

    def blocks(self) -> dict[str, Any]:
        return {"faces": self.faces, "contacts": self.contacts}


@dataclass(frozen=True)
class TouchedFaces:
    """A polyhedral model run with no solid in the configuration: only the faces the fingers
    touch are known (each finger's face_* parameter blocks)."""

    kind: ClassVar[str] = "touched_faces"

    def blocks(self) -> dict[str, Any]:
        return {}


@dataclass(frozen=True)
class Superellipsoid:
    """A smooth convex object (config/surface.py, docs/model.md §16): semi-axes (a, b, c) [m]
    along the object's X, Y, Z and exponents (e1, e2); the sphere and the ellipsoid are
    special cases. Its blocks are the surface model's object.semi_axes, object.exponents."""

    semi_axes: tuple[float, float, float]
    exponents: tuple[float, float]
    kind: ClassVar[str] = "superellipsoid"

    def blocks(self) -> dict[str, Any]:
        return {"semi_axes": self.semi_axes, "exponents": self.exponents}


Shape = Box | Polyhedron | TouchedFaces | Superellipsoid
BOX_KEYS = ("D_i", "d", "W_m", "W_t", "h")
SURFACE_KEYS = ("semi_axes", "exponents")
