"""Soft-fingertip contact quantities (docs/model.md §3; paper (6), (11), (21), (22)).

For a finger on the face with outward normal s·r_n at distance D from the centre:
    Δr_j = (r_j + D) + s r_nᵀ (x − x_0j)                  (6)
    contact coordinate along object axis a:  −r_aᵀ (x − x_0j)      (11)
On a polyhedral face (hand.PolyFace) of object-frame outward unit normal n, tangents t_u, t_v
and plane offset c, the same with r_n, r_a replaced by the face's world frame R n, R t_a:
    Δr_j = (r_j + c) + (R n)ᵀ (x − x_0j),   u_j = −(R t_u)ᵀ (x − x_0j),  v_j likewise.
(The box's faces are the special case n = ±e_n, t = e_a, c = D.)
    f_j = k Δr_j² + ξ_j Δṙ_j,  ξ_j = ξ π (2 r Δr_j − Δr_j²)          (21)
    T_j = η_j (n_jᵀ (R w − Ω_j))²,  η_j = η π (2 r Δr_j − Δr_j²)     (22)
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .hand import Finger, PolyFace
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State, time_derivative

AXIS = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class FaceFrame:
    """A contacted face in the object frame: outward normal, tangents (contact-coordinate
    order), the offset of its plane, and the axis the twist rate is measured about."""

    normal: sp.Matrix             # n (object frame), outward
    tangents: list[sp.Matrix]     # t_a (object frame), the face's tangents order
    offset: sp.Expr               # c: n·p = c on the face (the box: its distance D)
    twist_axis: sp.Matrix         # object-frame axis of the twist rate (sign irrelevant)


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
    face_distance: sp.Expr
    frame: FaceFrame


def axis_vector(R: sp.Matrix, axis: str) -> sp.Matrix:
    """r_X, r_Y or r_Z: a column of R."""
    return R[:, AXIS[axis]]


def unit(axis: str) -> sp.Matrix:
    e = sp.zeros(3, 1)
    e[AXIS[axis]] = 1
    return e


def face_frame(finger: Finger, P: Parameters) -> FaceFrame:
    """The object-frame geometry of finger's face: the box's by axis, a polyhedron's from the
    run-time parameters face_normal, face_u, face_v, face_offset."""
    face, name = finger.face, finger.name
    if isinstance(face, PolyFace):
        n = P[f"{name}.face_normal"].matrix()
        return FaceFrame(n, [P[f"{name}.face_u"].matrix(), P[f"{name}.face_v"].matrix()],
                         P[f"{name}.face_offset"].scalar, n)
    D = P[f"object.{face.distance}"].scalar
    return FaceFrame(face.sign * unit(face.normal), [unit(a) for a in face.tangents],
                     D / 2 if face.half else D, unit(face.normal))


def finger_contact(kin: FingerKinematics, s: State, P: Parameters) -> Contact:
    finger = kin.finger
    name = finger.name
    r = P[f"{name}.r"].scalar
    k = P[f"{name}.k"].scalar
    frame = face_frame(finger, P)
    D = frame.offset
    r_n = s.R * frame.twist_axis
    rel = s.x - kin.x_0
    delta_r = (r + D) + ((s.R * frame.normal).T * rel)[0, 0]
    coords = tuple(-((s.R * t).T * rel)[0, 0] for t in frame.tangents)
    delta_r_dot = time_derivative(delta_r, s)
    patch = sp.pi * (2 * r * delta_r - delta_r**2)
    xi = P[f"{name}.xi"].scalar * patch
    eta = P[f"{name}.eta"].scalar * patch
    qd = s.fingers[name].qd
    Omega = kin.J_Omega * qd
    twist_rate = (r_n.T * (s.R * s.w - Omega))[0, 0]
    return Contact(
        finger=finger, n=s.R * frame.normal, delta_r=delta_r, delta_r_dot=delta_r_dot,
        coords=coords, r=r, k=k, xi=xi, eta=eta,
        f=k * delta_r**2 + xi * delta_r_dot, P=k * delta_r**3 / 3,
        twist_rate=twist_rate, T=eta * twist_rate**2, face_distance=D, frame=frame,
    )


def edge_margins(contact: Contact, P: Parameters) -> list[sp.Expr]:
    """c_k − a_k u − b_k v of each edge half-plane of a polyhedral face: > 0 while the contact
    centre (u, v) is inside the face polygon (a padded row gives 1)."""
    name = contact.finger.name
    u, v = contact.coords
    a, b, c = (P[f"{name}.face_{k}"].symbols for k in "abc")
    return [ck - ak * u - bk * v for ak, bk, ck in zip(a, b, c)]


def face_bounds(contact: Contact, P: Parameters) -> list[tuple[sp.Expr, sp.Expr]]:
    """(lower, upper) of each contact coordinate on the finger's box face (docs/model.md §1)."""
    half_h = P["object.h"].scalar / 2
    extent = {
        "X": (-P["object.d"].scalar, P["object.D_i"].scalar),
        "Y": (-P["object.W_t"].scalar, P["object.W_m"].scalar),
        "Z": (-half_h, half_h),
    }
    return [extent[a] for a in contact.finger.face.tangents]
