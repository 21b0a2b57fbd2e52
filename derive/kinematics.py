"""Finger kinematics (docs/model.md §1–§2): link frames, fingertip centres x_0j, J_0j, J_Ωj, H_j.

Angular-velocity Jacobians are built column by column from the partial products of the
elementary rotations (world frame: prefix products; link frame: suffix products), which
keeps the expressions small (docs/model.md §10); nothing is simplified.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .hand import AXES, Finger
from .parameters import Parameters

E = {a: sp.Matrix([1 if i == k else 0 for i in range(3)]) for k, a in enumerate(AXES)}


def rot(axis: str, angle) -> sp.Matrix:
    """Right-handed elementary rotation about x, y or z."""
    c, s = sp.cos(angle), sp.sin(angle)
    if axis == "x":
        return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass
class FingerKinematics:
    """Everything the derivation needs about one finger, as SymPy expressions."""

    finger: Finger
    frames: list[sp.Matrix]          # world_R_link k
    joints: list[sp.Matrix]          # proximal joint origin of each link, then the tip centre
    mass_centres: list[sp.Matrix]
    x_0: sp.Matrix                   # fingertip centre x_0j
    J_0: sp.Matrix                   # ∂x_0j/∂q_j
    J_Omega: sp.Matrix               # world angular velocity of the last link per q̇_j
    H: sp.Matrix                     # inertia matrix H_j


def finger_kinematics(finger: Finger, q: sp.Matrix, P: Parameters) -> FingerKinematics:
    name = finger.name
    root = P[f"{name}.root"].matrix()
    lengths = P[f"{name}.l"].symbols
    centres = P[f"{name}.lg"].symbols
    masses = P[f"{name}.m"].symbols
    e_link = E[finger.link_axis]

    # Elementary rotations in chain order, with the link each one precedes.
    chain: list[tuple[str, sp.Symbol, int]] = []
    k_q = 0
    for link, group in enumerate(finger.joints):
        for axis in group:
            chain.append((axis, q[k_q], link))
            k_q += 1
    n = len(chain)
    rots = [rot(a, qq) for a, qq, _ in chain]
    prefix = [sp.eye(3)]                      # prefix[j] = product of rotations before joint j
    for Rj in rots:
        prefix.append(prefix[-1] * Rj)

    frames, joints, mass_centres = [], [], []
    origin = root
    H = sp.zeros(n, n)
    for link in range(finger.n_links):
        last = max(j for j, (_, _, lk) in enumerate(chain) if lk == link)
        R_link = prefix[last + 1]
        frames.append(R_link)
        joints.append(origin)
        c = origin + centres[link] * R_link * e_link
        mass_centres.append(c)
        J_v = c.jacobian(q)
        # Link-frame angular velocity: column j = (rotations after j up to this link)ᵀ e_axis.
        J_w = sp.zeros(3, n)
        suffix = sp.eye(3)
        for j in range(last, -1, -1):
            J_w[:, j] = suffix.T * E[chain[j][0]]
            suffix = rots[j] * suffix
        I_link = P[f"{name}.I{link + 1}"].matrix()
        H += masses[link] * (J_v.T * J_v) + J_w.T * I_link * J_w
        origin = origin + lengths[link] * R_link * e_link
    joints.append(origin)
    x_0 = origin
    J_0 = x_0.jacobian(q)
    J_Omega = sp.zeros(3, n)
    for j in range(n):
        J_Omega[:, j] = prefix[j] * E[chain[j][0]]
    return FingerKinematics(finger, frames, joints, mass_centres, x_0, J_0, J_Omega, H)


def bias_forces(H: sp.Matrix, q: sp.Matrix, qd: sp.Matrix) -> sp.Matrix:
    """Velocity terms of Lagrange's equations: Ḣ q̇ − ½ ∂(q̇ᵀ H q̇)/∂q.

    Equals {½Ḣ + S_j} q̇ of (26)–(28) with S_j skew-symmetric.
    """
    Hqd = H * qd
    Hdot_qd = Hqd.jacobian(q) * qd
    grad = sp.Matrix([(qd.T * H.diff(qk) * qd)[0, 0] for qk in q]) / 2
    return Hdot_qd - grad


def christoffel_coriolis(H: sp.Matrix, q: sp.Matrix, qd: sp.Matrix) -> sp.Matrix:
    """The Christoffel-symbol Coriolis matrix Cor(q, q̇), with Cor q̇ = bias_forces (tests)."""
    n = len(q)
    Cor = sp.zeros(n, n)
    dH = [H.diff(qk) for qk in q]
    for i in range(n):
        for j in range(n):
            Cor[i, j] = sum((dH[k][i, j] + dH[j][i, k] - dH[i][j, k]) * qd[k] for k in range(n)) / 2
    return Cor
