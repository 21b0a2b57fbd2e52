"""Rolling constraints (8)–(14) as Pfaffian rows A(config)·v = 0 (docs/model.md §4).

Each row is obtained by differentiating a contact coordinate (11) along the velocities
and subtracting the rolling velocity of the fingertip's contact centre (8)–(10):

    d/dt c_a − (r − Δr_j) r_aᵀ (s (−ṙ_n + Ω_j × r_n)) = 0,  ṙ_n = R[w×] e_n,

for each tangent axis a of the face (normal r_n, outward sign s). On a polyhedral face
(object-frame normal n, tangents t_a) the same with s r_n → R n, s ṙ_n → R[w×] n and
r_a → R t_a. The row's coefficients are the gradient of that (linear) expression with
respect to v.
"""
from __future__ import annotations

import sympy as sp

from .contact import Contact
from .kinematics import FingerKinematics
from .state import State, gradient, skew, time_derivative


def rolling_rows(kin: FingerKinematics, contact: Contact, s: State) -> list[sp.Expr]:
    """The two constraint expressions (linear in v) of one finger, in face.tangents order."""
    frame = contact.frame
    n_world = s.R * frame.normal
    n_dot = s.R * skew(s.w) * frame.normal
    Omega = kin.J_Omega * s.fingers[kin.finger.name].qd
    rolling = -n_dot + Omega.cross(n_world)
    rows = []
    for t, c in zip(frame.tangents, contact.coords):
        r_a = s.R * t
        rows.append(time_derivative(c, s) - (contact.r - contact.delta_r) * (r_a.T * rolling)[0, 0])
    return rows


def pfaffian(rows: list[sp.Expr], s: State) -> sp.Matrix:
    """A with A·v = rows (18): the Jacobian of the linear rows with respect to v."""
    return sp.Matrix.vstack(*[gradient(row, s.v) for row in rows])
