"""A smooth convex object in a configuration: sphere, ellipsoid or superellipsoid.

The surface model (`model.name = "three_finger_surface"`, docs/model.md §16) takes the shape
as the run-time blocks `object.semi_axes` (a, b, c) and `object.exponents` (e1, e2); this
module turns the configuration's shorthand into them and supplies the mass properties:

    [object]
    shape = "sphere"          # or "ellipsoid", "superellipsoid"
    radius = 0.0129           # sphere
    # semi_axes = [a, b, c]   # ellipsoid, superellipsoid
    # exponents = [e1, e2]    # superellipsoid (both in [0.1, 1])
    # density = 1000.0        # optional: m = density · volume (else object.m)

The uniform solid's volume and inertia are Jaklič, Leonardis & Solina's closed forms in beta
functions (Segmentation and Recovery of Superquadrics, 2000, §2.4); object.I overrides them.
It also solves the initial contact coordinates σ_j: Newton's iteration on the generated
holonomic conditions g(σ) = 0 (the model's `chart` function), from the direction of the tip
centre — the surface is never written here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import beta as B

from ..base.errors import ConfigError, InitialStateError
from ..base.values import _fmt, _number, _positive, _vector

SHAPES = ("sphere", "ellipsoid", "superellipsoid")
KEYS = ["shape", "radius", "density"]
EXPONENT_RANGE = (0.1, 1.0)


def check_exponents(key: str, value: Any) -> None:
    """The superellipsoid's exponents: convex and twice differentiable (one line if not)."""
    lo, hi = EXPONENT_RANGE
    for i, e in enumerate(value):
        if not lo <= e <= hi:
            raise ConfigError(
                f"{key}[{i}] = {_fmt(e)}: must lie in [{lo:g}, {hi:g}] (above 1 the surface has "
                "edges where the contact equations need curvature, above 2 it is not convex; "
                "below 0.1 it is a box: use three_finger_polyhedron)")


@dataclass(frozen=True)
class MassProperties:
    volume: float
    inertia: np.ndarray     # per unit density, about the centre, object frame


def mass_properties(semi_axes, exponents) -> MassProperties:
    """Volume and unit-density inertia of the uniform superellipsoid (closed form)."""
    a1, a2, a3 = semi_axes
    e1, e2 = exponents
    k = a1 * a2 * a3 * e1 * e2
    V = 2 * k * B(e1 / 2 + 1, e1) * B(e2 / 2, e2 / 2)
    z = 4 * a3**2 * B(e2 / 2, e2 / 2 + 1) * B(3 * e1 / 2, e1 + 1)
    c = B(e1 / 2, 2 * e1 + 1)
    Ixx = k / 2 * (a2**2 * B(3 * e2 / 2, e2 / 2) * c + z)
    Iyy = k / 2 * (a1**2 * B(e2 / 2, 3 * e2 / 2) * c + z)
    Izz = k / 2 * (a1**2 * B(e2 / 2, 3 * e2 / 2) + a2**2 * B(3 * e2 / 2, e2 / 2)) * c
    return MassProperties(float(V), np.diag([Ixx, Iyy, Izz]))


@dataclass(frozen=True)
class Resolved:
    values: dict[str, Any]
    notes: list[str]


def _shape_blocks(shape: str, values: dict, given: set[str]) -> tuple[tuple, tuple]:
    """(semi_axes, exponents) of the named shape, every key it needs checked."""
    def refuse(key: str) -> None:
        if key in given:
            raise ConfigError(f"{key}: not a key of object.shape = {shape!r}")

    if shape == "sphere":
        refuse("object.semi_axes")
        refuse("object.exponents")
        if "object.radius" not in given:
            raise ConfigError("object.shape = \"sphere\": give object.radius [m]")
        R = _positive("object.radius", _number("object.radius", values["object.radius"]))
        return (R, R, R), (1.0, 1.0)
    refuse("object.radius")
    if "object.semi_axes" not in given:
        raise ConfigError(f"object.shape = {shape!r}: give object.semi_axes = [a, b, c] [m]")
    semi = _vector("object.semi_axes", values["object.semi_axes"], 3)
    for i, x in enumerate(semi):
        _positive(f"object.semi_axes[{i}]", x)
    if shape == "ellipsoid":
        refuse("object.exponents")
        return semi, (1.0, 1.0)
    if "object.exponents" not in given:
        raise ConfigError("object.shape = \"superellipsoid\": give object.exponents = [e1, e2]")
    ex = _vector("object.exponents", values["object.exponents"], 2)
    check_exponents("object.exponents", ex)
    return semi, ex


def resolve(values: dict[str, Any], given: set[str]) -> Resolved | None:
    """The shape blocks, mass and inertia of the configuration's object.shape (None: the
    model's default object stands)."""
    for key in ("object.radius", "object.density"):
        if key in given and "object.shape" not in given:
            raise ConfigError(f"{key}: give object.shape (one of {', '.join(SHAPES)})")
    if "object.shape" not in given:
        return None
    shape = values["object.shape"]
    if shape not in SHAPES:
        raise ConfigError(f"object.shape = {_fmt(shape)}: must be one of {', '.join(SHAPES)}")
    semi, ex = _shape_blocks(shape, values, given)
    mp = mass_properties(semi, ex)
    out: dict[str, Any] = {"object.semi_axes": tuple(float(x) for x in semi),
                           "object.exponents": tuple(float(x) for x in ex)}
    notes = []
    if "object.density" in given:
        if "object.m" in given:
            raise ConfigError("object.density and object.m: give one")
        rho = _positive("object.density", _number("object.density", values["object.density"]))
        out["object.m"] = rho * mp.volume
        notes.append(f"object.m = {out['object.m']:.6g} kg from the density and the volume")
    m = out.get("object.m", _number("object.m", values["object.m"]))
    if "object.I" not in given:
        I = mp.inertia * m / mp.volume
        out["object.I"] = tuple(tuple(float(x) for x in row) for row in I)
        notes.append(f"object.I of the uniform {shape} (no inertia given)")
    return Resolved(out, notes)


def is_surface(model: Any) -> bool:
    return model.manifest.get("object") == "surface"


def solve_sigma(model: Any, x: np.ndarray, p: np.ndarray, tol: float = 1e-13,
                iterations: int = 50) -> None:
    """Set each finger's σ in `x` to the closest point of the surface to its tip centre:
    Newton on g(σ) = 0 from the direction of the tip centre (in place)."""
    chart = model.function("chart")
    names = list(model.fingers)
    first = chart.call({"x": x, "p": p})
    for f in names:
        x[model.state[f"{f}.sigma"].slice] = np.asarray(first[f"guess_{f}"]).ravel()
    for _ in range(iterations):
        out = chart.call({"x": x, "p": p})
        worst = 0.0
        for f in names:
            sl = model.state[f"{f}.sigma"].slice
            step = np.linalg.solve(np.asarray(out[f"G_{f}"]), np.asarray(out[f"g_{f}"]).ravel())
            x[sl] -= step
            worst = max(worst, float(np.max(np.abs(step))))
        if worst < tol:
            return
    raise InitialStateError(f"initial contact coordinates: the closest-point iteration did not "
                            f"converge in {iterations} steps (last step {worst:.3g} rad)")


def mesh(model: Any, p: np.ndarray, n_u: int = 32, n_v: int = 16
         ) -> tuple[np.ndarray, list[tuple[tuple[int, ...], np.ndarray]]]:
    """The surface as a longitude–latitude mesh for drawing: vertices (object frame) from
    the model's own chart c(σ) (the generated `chart` function, the surface is not written
    here) and quadrilaterals with their outward unit normals."""
    chart = model.function("chart")
    f = model.fingers[0]
    sl = model.state[f"{f}.sigma"].slice
    x = np.zeros(model.nx)
    x[model.state["object.quat"].slice] = (1.0, 0.0, 0.0, 0.0)
    us = np.linspace(-np.pi, np.pi, n_u, endpoint=False)
    vs = np.linspace(-np.pi / 2, np.pi / 2, n_v + 1)
    pts = np.empty((n_v + 1, n_u, 3))
    for i, v in enumerate(vs):
        for j, u in enumerate(us):
            x[sl] = (u, v)
            pts[i, j] = np.asarray(chart.call({"x": x, "p": p})[f"c_{f}"]).ravel()
    faces = []
    for i in range(n_v):
        for j in range(n_u):
            k = [i * n_u + j, i * n_u + (j + 1) % n_u, (i + 1) * n_u + (j + 1) % n_u,
                 (i + 1) * n_u + j]
            q = pts.reshape(-1, 3)[k]
            n = np.cross(q[2] - q[0], q[3] - q[1])
            n = n / np.linalg.norm(n)
            faces.append((tuple(k), n if n @ q.mean(axis=0) > 0 else -n))
    return pts.reshape(-1, 3), faces


__all__ = ["KEYS", "mesh", "SHAPES", "check_exponents", "is_surface", "mass_properties", "resolve",
           "solve_sigma"]
