"""The drawn object as a solid in its own frame: the box from its face distances, a polyhedron
from its configured faces (or only the faces the fingers touch), a smooth surface as a mesh of
the model's chart."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compiled.model import load as load_model
from ..config import surface
from ..config.params import ObjectParams
from ..config.paramtypes import pack
from ..config.polyhedron import parse_faces
from ..config.shapes import Box, Polyhedron, Superellipsoid, TouchedFaces


# Box faces as corner indices (corner i has local X = D_i if i & 1 else −d, Y = W_m if
# i & 2 else −W_t, Z = h/2 if i & 4 else −h/2), each with its outward normal, object frame.
FACES = (((1, 3, 7, 5), (1, 0, 0)), ((0, 4, 6, 2), (-1, 0, 0)), ((2, 6, 7, 3), (0, 1, 0)),
         ((0, 1, 5, 4), (0, -1, 0)), ((4, 5, 7, 6), (0, 0, 1)), ((0, 2, 3, 1), (0, 0, -1)))


def box_corners(x: np.ndarray, R: np.ndarray, obj: ObjectParams) -> np.ndarray:
    """The box's 8 corners in world coordinates (see FACES for their order)."""
    return np.asarray(x, float) + box_solid(obj).vertices @ np.asarray(R, float).T


@dataclass(frozen=True)
class Solid:
    """The object's surface in its own frame: vertices (N × 3) and faces, each its vertex
    indices in order round the polygon and its outward unit normal."""

    vertices: np.ndarray
    faces: tuple[tuple[tuple[int, ...], np.ndarray], ...]


def box_solid(obj: ObjectParams) -> Solid:
    """The box from its face distances D_i, d, W_m, W_t and height h."""
    local = np.array(obj.shape.corners())
    return Solid(local, tuple((idx, np.array(n, float)) for idx, n in FACES))


def face_polygon(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The convex polygon {a u + b v <= c} (rows with a = b = 0 are padding), its vertices
    counter-clockwise in (u, v): the pairwise intersections of the edge lines that satisfy
    every row."""
    rows = [(ai, bi, ci) for ai, bi, ci in zip(a, b, c) if abs(ai) + abs(bi) > 0]
    scale = max(abs(ci) for _, _, ci in rows) or 1.0
    pts = []
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            M = np.array([rows[i][:2], rows[j][:2]])
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            p = np.linalg.solve(M, [rows[i][2], rows[j][2]])
            if all(ai * p[0] + bi * p[1] <= ci + 1e-9 * scale for ai, bi, ci in rows):
                pts.append(p)
    pts = np.unique(np.round(np.array(pts), 12), axis=0)
    centre = pts.mean(axis=0)
    return pts[np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))]


def polyhedron_solid(params: Any) -> Solid:
    """A polyhedral object: all its faces when the configuration gave the shape
    (`object.faces`), else only the faces the fingers touch (their face_* parameters)."""
    if isinstance(params.object.shape, Polyhedron):
        faces = [(f.points(), f.normal) for f in parse_faces(list(params.object.shape.faces))]
    else:
        faces = []
        for f in params.hand:
            n, t_u, t_v = (np.asarray(v, float) for v in (f.face_normal, f.face_u, f.face_v))
            uv = face_polygon(np.asarray(f.face_a), np.asarray(f.face_b), np.asarray(f.face_c))
            faces.append((f.face_offset * n + uv[:, :1] * t_u + uv[:, 1:] * t_v, n))
    vertices, out, k = [], [], 0
    for pts, n in faces:
        vertices.append(pts)
        out.append((tuple(range(k, k + len(pts))), np.asarray(n, float)))
        k += len(pts)
    return Solid(np.concatenate(vertices), tuple(out))


def partial(params: Any) -> bool:
    """Is the drawn object only the faces the fingers touch (a polyhedral model run on its
    default faces, with no shape in the configuration)?"""
    return isinstance(params.object.shape, TouchedFaces)


def surface_solid(params: Any) -> Solid:
    """A smooth object (config/surface.py): its surface as a mesh from the model's chart."""
    model = load_model(params.model)
    vertices, faces = surface.mesh(model, pack(params, model.manifest))
    return Solid(vertices, tuple(faces))


def solid(params: Any) -> Solid:
    """The drawn object of a run's parameters: the box, a polyhedron or a smooth surface."""
    if isinstance(params.object.shape, Superellipsoid):
        return surface_solid(params)
    return box_solid(params.object) if isinstance(params.object.shape, Box) \
        else polyhedron_solid(params)
