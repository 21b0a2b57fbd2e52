"""The grasp matrix, the hand Jacobian and the internal-force split at one state of a run.

Every model-dependent quantity comes from the generated `grasp` function (derive/grasp.py):
for each contact j the rows B_j with B_j v = (Δṙ_j, A_ja v, A_jb v, ω_j), whose conjugate
forces c_j = (f_j, λ_ja, λ_jb, τ_j) the model applies as the generalized force −B_jᵀ c_j.
With v = (q̇, ẋ, w) (w in the object frame) and R the object's orientation:

    G_j = −[I 0; 0 R] B_j[:, object]ᵀ     (6 × 4: force in world axes, torque about the
                                            object's centre in world axes)
    J_hj = B_j[:, fingers]                 (4 × n_q: contact velocities per joint rate)

so that the contact-closure identity J_h q̇ = Gᵀ (ẋ, R w) holds for rigid contact (Δṙ = 0),
and a joint torque τ = J_hᵀ c balances contact forces c (Murray, Li & Sastry 1994, §5.2).
The first three columns of each contact are the point contact with friction (PCWF) that the
static analysis uses; the fourth, the twist moment, the model has only as a damper (22), which
transmits no moment at rest: `grasp_matrix` is the PCWF matrix and the soft-finger column is
kept apart (`G_twist`) for the net-wrench balance of a moving sample.

The split of the contact forces (Prattichizzo & Trinkle 2016, §38.3.3): with the run's net
contact wrench w = G c,

    c_balancing = G⁺ w        (the least-norm forces that produce w; in range(Gᵀ))
    c_internal  = c − G⁺ w    (in null(G): forces that squeeze without moving the object)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from ..base.errors import ConfigError
from ..compiled.model import Model
from ..config.paramtypes import block_value



@dataclass(frozen=True)
class Grasp:
    """The grasp of one state: per-contact geometry and the matrices of grasp analysis."""

    fingers: list[str]
    G: np.ndarray            # 6 × 3n, PCWF columns (f, λ_a, λ_b) per contact
    G_twist: np.ndarray      # 6 × n, the twist-moment column of each contact
    J_h: np.ndarray          # 3n × n_q, PCWF rows per contact
    J_twist: np.ndarray      # n × n_q, the twist-rate row of each contact
    points: np.ndarray       # n × 3, contact centres (world)
    frames: np.ndarray       # n × 3 × 3, columns: inward normal, tangent a, tangent b (world)
    centre: np.ndarray       # object centre (world)
    twist: np.ndarray        # n, the twist moments τ_j the damper transmits at this state
    R: np.ndarray            # object orientation (object → world)

    @property
    def n_contacts(self) -> int:
        return len(self.fingers)


def grasp_at(model: Model, x: np.ndarray, p: np.ndarray) -> Grasp:
    """The Grasp at state x with parameter vector p, from the generated `grasp` function."""
    if "grasp" not in model.manifest.get("functions", {}).get("model.c", []):
        raise ConfigError(f"model {model.name!r} was derived without the grasp function; "
                          "re-derive it (`tripfinger derive` or `make derive`)")
    out = {k: np.asarray(v) for k, v in model.function("grasp").call({"x": x, "p": p}).items()}
    R = model.kinematics(x, p)["R"]
    n_q = sum(model.dof.values())
    to_world = sl.block_diag(np.eye(3), R)
    G, Gt, J, Jt = [], [], [], []
    for f in model.fingers:
        B = out[f"B_{f}"]
        Gj = -to_world @ B[:, n_q:].T
        G.append(Gj[:, :3])
        Gt.append(Gj[:, 3:])
        J.append(B[:3, :n_q])
        Jt.append(B[3:, :n_q])
    return Grasp(list(model.fingers), np.hstack(G), np.hstack(Gt), np.vstack(J), np.vstack(Jt),
                 np.array([out[f"point_{f}"].ravel() for f in model.fingers]),
                 np.array([out[f"frame_{f}"] for f in model.fingers]),
                 x[model.state["object.x"].slice].copy(),
                 np.array([out[f"twist_moment_{f}"].item() for f in model.fingers]), R)


def contact_forces(model: Model, y: np.ndarray) -> np.ndarray:
    """The run's PCWF contact forces c = (f_j, λ_ja, λ_jb)_j from an output sample y."""
    c = []
    for f in model.fingers:
        face = model.faces[f]
        c.append(y[model.outputs[f"f_{f}"].slice][0])
        for a in face["tangents"]:
            c.append(y[model.outputs[f"lambda_{a}_{f}"].slice][0])
    return np.array(c)


def run_wrench(model: Model, g: Grasp, y: np.ndarray, params) -> np.ndarray:
    """The net contact wrench on the object the run reports, in world axes: its
    object_force less gravity's m g (that output includes the weight), its object_torque
    (object axes) turned by R."""
    force = y[model.outputs["object_force"].slice] - weight(model, params)[:3]
    return np.concatenate([force, g.R @ y[model.outputs["object_torque"].slice]])


def numerical_rank(M: np.ndarray) -> int:
    """Rank with numpy's threshold max(shape)·eps·σ_max."""
    s = sl.svdvals(M)
    return int((s > max(M.shape) * np.finfo(float).eps * (s[0] if s.size else 0.0)).sum())


@dataclass(frozen=True)
class Split:
    balancing: np.ndarray    # G⁺ G c
    internal: np.ndarray     # c − G⁺ G c, in null(G)
    null_basis: np.ndarray   # orthonormal columns spanning null(G)


def split(G: np.ndarray, c: np.ndarray) -> Split:
    """c into the least-norm part producing G c and the internal part (null(G))."""
    balancing = np.linalg.pinv(G) @ (G @ c)
    return Split(balancing, c - balancing, sl.null_space(G))


def weight(model: Model, params) -> np.ndarray:
    """Gravity's wrench on the object, m g (world), zero torque about its centre."""
    g = np.asarray(block_value(params, "model.gravity"), dtype=float).ravel()
    m = float(np.asarray(block_value(params, "object.m"), dtype=float).ravel()[0])
    return np.concatenate([m * g, np.zeros(3)])


__all__ = ["Grasp", "Split", "contact_forces", "grasp_at", "numerical_rank", "run_wrench", "split",
           "weight"]
