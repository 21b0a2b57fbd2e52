"""The grasp's stiffness: fingertip springs, the controller's joint stiffness, the object's 6 × 6.

Small displacements δ of the configuration, in the coordinates of v (δq, δx world, δθ object
frame), about a state whose velocities are set to zero, with the estimates N̂ held:

* the fingertip springs: k_n,j = d(k Δr_j²)/dΔr_j = 2 k Δr_j (21) along b_j = ∂Δr_j/∂config
  (the first row of the generated B_j, grasp.py): k_n,j b_j b_jᵀ;
* the controller's joint stiffness K_q = −∂u/∂q (34), by central differences of the
  generated torque u (the adaptive term (32) makes it slightly non-symmetric);
* the preload's geometric stiffness K_g = ∂(Σ_j B_jᵀ c_j)/∂config at fixed contact forces
  c_j (the run's f_j, λ_j): how the directions of the forces turn as the grasp moves, by
  central differences of the generated B_j.

K = blockdiag(K_q, 0) + Σ k_n b bᵀ + K_g (symmetrised), restricted to the displacements the
rolling rows allow (δ = N_A ζ, N_A spanning null(A)): K_A = N_Aᵀ K N_A. The object's stiffness
is the least energy over the finger motions that leave a given object displacement δu
(Cutkosky & Kao 1989; Prattichizzo & Trinkle 2016, §38.6): with ζ = E⁺ δu + N_E z (E the
object rows of N_A, N_E spanning null(E)), K_o = H_uu − H_uz H_zz⁺ H_zu, the
pseudo-inverse dropping the hand's own soft directions (below SOFT_REL of its largest). It is reported with
the rotation in world axes and scaled by the torque scale ρ (δu_s = (δx, ρ δφ); entries N/m).
Zero eigenvalues of K_A are displacements that cost no energy: the equilibrium manifold's
configuration directions (tripfinger stability), to be compared with them.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sl

from .grasp import contact_forces
from .linearize import EPS, quat_mul
from .stability import linearise, numerical_rank
from ..compiled.model import Model
from ..config.paramtypes import block_value

H_Q = 1e-7   # central-difference step [rad, m]: truncation ~H²|f'''| and rounding ~eps|f|/H
             # both below 1e-9 of the entries for the O(1) geometry of a grasp
SOFT_REL = 1e-3   # an eigenvalue of K_A below SOFT_REL·max counts as "soft" (no restoring)
# The manifold's basis vectors mix joint angles with the object's pose (unit vectors in rad
# and m); an object component below MANIFOLD_REL of the largest is taken as none (the
# singular values are recorded beside the rank).
MANIFOLD_REL = 1e-3


def at_rest(model: Model, x: np.ndarray) -> np.ndarray:
    """x with every velocity zeroed (a static displacement analysis)."""
    x0 = x.copy()
    for f in model.fingers:
        x0[model.state[f"{f}.qd"].slice] = 0.0
    x0[model.state["object.xd"].slice] = 0.0
    x0[model.state["object.w"].slice] = 0.0
    return x0


def displaced(model: Model, x: np.ndarray, i: int, s: float) -> np.ndarray:
    """x moved by s along configuration coordinate i of v (q..., x world, θ object frame)."""
    y = x.copy()
    q_idx = [model.state[f"{f}.q"].offset + k for f in model.fingers for k in range(model.dof[f])]
    if i < len(q_idx):
        y[q_idx[i]] += s
    elif i < len(q_idx) + 3:
        y[model.state["object.x"].offset + i - len(q_idx)] += s
    else:
        sq = model.state["object.quat"].slice
        e = np.zeros(4)
        e[0], e[1 + i - len(q_idx) - 3] = 1.0, s / 2
        quat = quat_mul(y[sq], e)
        y[sq] = quat / np.linalg.norm(quat) * np.linalg.norm(y[sq])
    return y


def _central(fun, model: Model, x: np.ndarray, n: int) -> np.ndarray:
    return np.column_stack([(fun(displaced(model, x, i, H_Q)) - fun(displaced(model, x, i, -H_Q)))
                            / (2 * H_Q) for i in range(n)])


def joint_torques(model: Model, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The controller's torque u (34) of every finger, from the generated `terms`."""
    out = model.function("terms").call({"x": x, "p": p})
    return np.concatenate([np.asarray(out[f"u_{f}"]).ravel() for f in model.fingers])


def joint_stiffness(model: Model, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """K_q = −∂u/∂q (n_q × n_q) at x (velocities as given; N̂ held)."""
    return -_central(lambda z: joint_torques(model, z, p), model, x, sum(model.dof.values()))


def contact_rows(model: Model, x: np.ndarray, p: np.ndarray) -> list[np.ndarray]:
    """The PCWF rows (f, λ_a, λ_b) of each generated B_j at x."""
    out = model.function("grasp").call({"x": x, "p": p})
    return [np.asarray(out[f"B_{f}"])[:3] for f in model.fingers]


def geometric_stiffness(model: Model, x: np.ndarray, p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """K_g = ∂(Σ_j B_jᵀ c_j)/∂config at fixed contact forces c (n_v × n_v)."""
    def generalized(z):   # Σ_j B_jᵀ c_j: minus the contacts' generalized force
        return sum(B.T @ c[3 * j:3 * j + 3]
                   for j, B in enumerate(contact_rows(model, z, p))).ravel()
    return _central(generalized, model, x, sum(model.dof.values()) + 6)


def stiffness_parts(model: Model, x: np.ndarray, p: np.ndarray, y: np.ndarray,
                    params) -> dict[str, np.ndarray]:
    """K_q, the k_n,j, the b_j and K_g at the state (v's coordinates)."""
    x0 = at_rest(model, x)
    K_q = joint_stiffness(model, x0, p)
    K_g = geometric_stiffness(model, x0, p, contact_forces(model, y))
    b = np.array([B[0] for B in contact_rows(model, x0, p)])
    k_n = np.array([2 * float(np.ravel(block_value(params, f"{f}.k"))[0])
                    * float(y[model.outputs[f"delta_r_{f}"].slice][0]) for f in model.fingers])
    return {"K_q": K_q, "K_g": K_g, "b": b, "k_n": k_n,
            "A": np.asarray(model.kinematics(x0, p)["A"]),
            "R": np.asarray(model.kinematics(x0, p)["R"])}


def object_stiffness(parts: dict[str, np.ndarray], rho: float) -> dict[str, Any]:
    """K_A's spectrum and the object's K_o (world axes, rotations scaled by ρ)."""
    K_q, K_g, b, k_n, A, R = (parts[k] for k in ("K_q", "K_g", "b", "k_n", "A", "R"))
    n_q = K_q.shape[0]
    K = K_g.copy()
    K[:n_q, :n_q] += K_q
    K += b.T @ np.diag(k_n) @ b
    asym = float(np.linalg.norm(K - K.T) / np.linalg.norm(K))
    K = 0.5 * (K + K.T)
    N_A = sl.null_space(A)
    K_A = N_A.T @ K @ N_A
    lam_A = np.linalg.eigvalsh(K_A)
    E = N_A[n_q:]
    basis = np.hstack([np.linalg.pinv(E), sl.null_space(E)])
    H = basis.T @ K_A @ basis
    K_o = H[:6, :6] - H[:6, 6:] @ np.linalg.pinv(H[6:, 6:], rcond=SOFT_REL) @ H[6:, :6]
    # (δx, δθ_object) → (δx, ρ δφ_world): δφ = R δθ
    S = sl.block_diag(np.eye(3), R / rho)
    K_s = S @ (0.5 * (K_o + K_o.T)) @ S.T
    w, V = np.linalg.eigh(K_s)
    soft = np.abs(lam_A) < SOFT_REL * np.abs(lam_A).max()
    return {"object_stiffness": K_s, "object_stiffness_eigenvalues": w,
            "object_stiffness_eigenvectors": V,
            "constrained_stiffness_eigenvalues": lam_A,
            "soft_directions": int(soft.sum()), "stiffness_asymmetry": asym,
            "soft_basis": N_A @ np.linalg.eigh(K_A)[1][:, soft]}


__all__ = ["H_Q", "MANIFOLD_REL", "SOFT_REL", "manifold_comparison", "object_stiffness",
           "stiffness_parts"]


def manifold_comparison(model: Model, x: np.ndarray, p: np.ndarray, R: np.ndarray, rho: float,
                        V_soft_first: np.ndarray) -> dict[str, Any]:
    """The equilibrium manifold of `tripfinger stability` with N̂ held (the null space of the
    static Jacobian ∂v̇/∂(q, x, θ), threshold √eps·σ_max as there), projected on the object's
    displacement (δx, ρ δφ): its rank r (MANIFOLD_REL), and the principal angles between that span and the r
    softest eigenvectors of K_o (V_soft_first: eigenvectors, softest first)."""
    lin = linearise(model, x, p)
    tan = lin.tangent
    static = tan.static[:tan.blocks["q"].stop - tan.blocks["q"].start + 6]   # N̂ held
    K = lin.J[tan.blocks["velocity"]][:, static]
    rank, _ = numerical_rank(K, np.sqrt(EPS))
    basis = np.linalg.svd(K)[2][rank:].T
    n_q = tan.blocks["q"].stop - tan.blocks["q"].start
    obj = np.vstack([basis[n_q:n_q + 3], rho * R @ basis[n_q + 3:n_q + 6]])
    U, s, _ = np.linalg.svd(obj)
    r = int((s > MANIFOLD_REL * s[0]).sum()) if s.size else 0
    angles = sl.subspace_angles(V_soft_first[:, :r], U[:, :r]) if r else np.zeros(0)
    return {"manifold_dim_N_hat_held": int(basis.shape[1]),
            "manifold_object_singular_values": s, "manifold_object_rank": r,
            "angles_to_softest_deg": np.degrees(angles)}
