"""Soft-fingertip contact quantities (docs/model.md §3; paper (6), (11), (21), (22)).

For a finger on the face with outward normal s·r_n at distance D from the centre:
    Δr_j = (r_j + D) + s r_nᵀ (x − x_0j)                  (6)
    contact coordinate along object axis a:  −r_aᵀ (x − x_0j)      (11)
    f_j = k Δr_j² + ξ_j Δṙ_j,  ξ_j = ξ π (2 r Δr_j − Δr_j²)          (21)
    T_j = η_j (n_jᵀ (R w − Ω_j))²,  η_j = η π (2 r Δr_j − Δr_j²)     (22)
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .hand import Finger
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State, time_derivative

AXIS = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class Contact:
    finger: Finger
    n: sp.Matrix                  # outward face normal s·r_n (world)
    delta_r: sp.Expr              # Δr_j (6)
    delta_r_dot: sp.Expr          # Δṙ_j along the velocities
    coords: tuple[sp.Expr, sp.Expr]   # contact coordinates (11), in face.tangents order
    r: sp.Symbol
    k: sp.Symbol
    xi: sp.Expr                   # ξ_j(Δr_j)
    eta: sp.Expr                  # η_j(Δr_j)
    f: sp.Expr                    # normal force f_j (21)
    P: sp.Expr                    # P_j = k Δr_j³/3 (24)
    twist_rate: sp.Expr           # n_jᵀ(R w − Ω_j)
    T: sp.Expr                    # twist dissipation function T_j (22)
    face_distance: sp.Symbol


def axis_vector(R: sp.Matrix, axis: str) -> sp.Matrix:
    """r_X, r_Y or r_Z: a column of R."""
    return R[:, AXIS[axis]]


def finger_contact(kin: FingerKinematics, s: State, P: Parameters) -> Contact:
    finger = kin.finger
    face = finger.face
    name = finger.name
    r = P[f"{name}.r"].scalar
    k = P[f"{name}.k"].scalar
    D = P[f"object.{face.distance}"].scalar
    r_n = axis_vector(s.R, face.normal)
    rel = s.x - kin.x_0
    delta_r = (r + D) + face.sign * (r_n.T * rel)[0, 0]
    coords = tuple(-(axis_vector(s.R, a).T * rel)[0, 0] for a in face.tangents)
    delta_r_dot = time_derivative(delta_r, s)
    patch = sp.pi * (2 * r * delta_r - delta_r**2)
    xi = P[f"{name}.xi"].scalar * patch
    eta = P[f"{name}.eta"].scalar * patch
    qd = s.fingers[name].qd
    Omega = kin.J_Omega * qd
    twist_rate = (r_n.T * (s.R * s.w - Omega))[0, 0]
    return Contact(
        finger=finger, n=face.sign * r_n, delta_r=delta_r, delta_r_dot=delta_r_dot,
        coords=coords, r=r, k=k, xi=xi, eta=eta,
        f=k * delta_r**2 + xi * delta_r_dot, P=k * delta_r**3 / 3,
        twist_rate=twist_rate, T=eta * twist_rate**2, face_distance=D,
    )


def face_bounds(contact: Contact, P: Parameters) -> list[tuple[sp.Expr, sp.Expr]]:
    """(lower, upper) of each contact coordinate on the finger's face (docs/model.md §1)."""
    half_h = P["object.h"].scalar / 2
    extent = {
        "X": (-P["object.d"].scalar, P["object.D_i"].scalar),
        "Y": (-P["object.W_t"].scalar, P["object.W_m"].scalar),
        "Z": (-half_h, half_h),
    }
    return [extent[a] for a in contact.finger.face.tangents]
