"""The closed loop's exact equilibrium near a settled state, by Newton on the tangent space.

At v = 0 the rates of the configuration and of N̂ vanish identically (q̇ = v, N̂̇ (33) is
linear in q̇), so the equilibria are the configurations and estimates c = (q, x_o, θ, N̂)
with v̇(c, v = 0) = 0: 13 equations (three fingers; v̇ lies in null(A) when v = 0) in 28
unknowns. Newton's step is the minimum-norm solution of the linearised equations
(Gauss–Newton for an underdetermined system), so it converges to a nearby point of the
equilibrium manifold rather than to a chosen one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .jacobians import Derivatives
from .linearize import Tangent, quat_mul, sigma_indices, tangent_at
from ..compiled.model import Model
from ..config.state import velocity_indices
from ..config.surface import solve_sigma


@dataclass(frozen=True)
class Equilibrium:
    x: np.ndarray                  # the equilibrium state (v = 0)
    residual: float                # max |v̇| at x [SI: rad/s², m/s²]
    iterations: int
    converged: bool
    distance: dict[str, float]     # |x − x_sample| per block (rad, m, rad, -)
    history: list[float]           # max |v̇| per iterate


def retract(model: Model, x: np.ndarray, tan: Tangent, dz: np.ndarray,
            p: np.ndarray | None = None) -> np.ndarray:
    """x moved by dz in tangent coordinates; the quaternion stays a unit quaternion, and a
    smooth object's contact coordinates go back onto g = 0 (Newton, needs p)."""
    out = x + tan.T @ dz
    sq = model.state["object.quat"].slice
    theta = dz[tan.blocks["object"]][3:]
    angle = float(np.linalg.norm(theta))
    axis = theta / angle if angle > 0 else np.zeros(3)
    rot = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    quat = quat_mul(x[sq], rot)
    out[sq] = quat / np.linalg.norm(quat)
    if p is not None and sigma_indices(model).size:
        solve_sigma(model, out, p)
    return out


def distances(model: Model, tan: Tangent, x_a: np.ndarray, x_b: np.ndarray) -> dict[str, float]:
    """Block norms of the tangent coordinates of x_a − x_b (rotation by the quaternion)."""
    dz = tan.P @ (x_a - x_b)
    sq = model.state["object.quat"].slice
    rel = quat_mul(x_b[sq] * np.array([1.0, -1.0, -1.0, -1.0]), x_a[sq])
    obj = dz[tan.blocks["object"]]
    out = {"joints_rad": float(np.linalg.norm(dz[tan.blocks["q"]])),
           "object_position_m": float(np.linalg.norm(obj[:3])),
           "object_rotation_rad": float(2 * np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0])))}
    nh = tan.blocks["N_hat"]
    if nh.stop > nh.start:
        out["N_hat"] = float(np.linalg.norm(dz[nh]))
    return out


# max |v̇| [SI] of "converged": Newton's iterates on Table I stagnate between 1e-11 and 1e-10
# (the rounding of v̇'s largest terms, stiffness × penetration ~1e5 × eps), and the settled
# states' own |v̇| is ≥ 3e-8 (the creep), so 1e-9 is above the floor and far below the signal.
TOL = 1e-9


def find(model: Model, deriv: Derivatives, x_near: np.ndarray, p: np.ndarray,
         tol: float = TOL, max_iter: int = 30) -> Equilibrium:
    """Newton from x_near with its velocities set to zero, until max |v̇| < tol."""
    iv = velocity_indices(model)
    x = x_near.copy()
    x[iv] = 0.0
    history: list[float] = []
    if sigma_indices(model).size:
        solve_sigma(model, x, p)
    tan = tangent_at(model, deriv, x, p)
    for it in range(max_iter + 1):
        vdot = model.c_rhs(x, p)[iv]
        history.append(float(np.abs(vdot).max()))
        if history[-1] < tol or it == max_iter:
            break
        jac = deriv.jac_x(x, p)   # x is at rest throughout: σ's slope reuses it
        tan = tangent_at(model, deriv, x, p, jac)
        Jr = tan.P @ jac @ tan.T
        rows, cols = tan.blocks["velocity"], tan.static
        K = Jr[rows][:, cols]
        step = np.linalg.lstsq(K, -(tan.P @ model.c_rhs(x, p))[rows], rcond=None)[0]
        dz = np.zeros(tan.nz)
        dz[cols] = step
        x = retract(model, x, tan, dz, p)
    tan0 = tangent_at(model, deriv, x_near, p)
    return Equilibrium(x, history[-1], len(history) - 1, history[-1] < tol,
                       distances(model, tan0, x, x_near), history)
