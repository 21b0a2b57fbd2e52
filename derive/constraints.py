"""Rolling constraints (8)–(14) as Pfaffian rows A(config)·v = 0 (docs/model.md §4).

Each row is obtained by differentiating a contact coordinate (11) along the velocities
and subtracting the rolling velocity of the fingertip's contact centre (8)–(10):

    d/dt c_a − (r − Δr_j) r_aᵀ (s (−ṙ_n + Ω_j × r_n)) = 0,  ṙ_n = R[w×] e_n,

for each tangent axis a of the face (normal r_n, outward sign s). The row's coefficients
are the gradient of that (linear) expression with respect to v.
"""
from __future__ import annotations

import sympy as sp

from .contact import AXIS, Contact, axis_vector
from .kinematics import FingerKinematics
from .state import State, skew, time_derivative


def rolling_rows(kin: FingerKinematics, contact: Contact, s: State) -> list[sp.Expr]:
    """The two constraint expressions (linear in v) of one finger, in face.tangents order."""
    face = kin.finger.face
    r_n = axis_vector(s.R, face.normal)
    e_n = sp.zeros(3, 1)
    e_n[AXIS[face.normal]] = 1
    r_n_dot = s.R * skew(s.w) * e_n
    Omega = kin.J_Omega * s.fingers[kin.finger.name].qd
    rolling = face.sign * (-r_n_dot + Omega.cross(r_n))
    rows = []
    for a, c in zip(face.tangents, contact.coords):
        r_a = axis_vector(s.R, a)
        rows.append(time_derivative(c, s) - (contact.r - contact.delta_r) * (r_a.T * rolling)[0, 0])
    return rows


def pfaffian(rows: list[sp.Expr], s: State) -> sp.Matrix:
    """A with A·v = rows (18): the Jacobian of the linear rows with respect to v."""
    return sp.Matrix(rows).jacobian(s.v)
