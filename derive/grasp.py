"""What grasp analysis needs from the model: each contact's velocity rows and frame.

For finger j the contact velocities are, all linear in v = (q̇, ẋ, w):

    B_j v = (Δṙ_j, A_ja v, A_jb v, ω_j)ᵀ

with Δṙ_j the penetration rate (6), A_ja, A_jb its two rolling rows (docs/model.md §4) and
ω_j = n_jᵀ(R w − Ω_j) the twist rate of (22). These are the quantities whose conjugate forces
the model already applies: the generalized force of the contact on v is

    −B_jᵀ c_j,   c_j = (f_j, λ_ja, λ_jb, τ_j),   τ_j = 2 η_j ω_j

(the normal force (21) through −f_j ∂Δr_j/∂v, the multipliers through −Aᵀλ of (26)–(30),
the twist damping through −∂T_j/∂v of (22)). The grasp matrix and the hand Jacobian of grasp
analysis are B_j's object and finger columns (the runtime, tripfinger/analysis/grasp.py, slices them);
nothing about the contact geometry is typed there. The contact frame (inward normal −n_j and
the face tangents, world axes) and the contact centre x_0j − (r_j − Δr_j) n_j are given
beside them for figures and reports.
"""
from __future__ import annotations

import sympy as sp

from .contact import Contact
from .kinematics import FingerKinematics
from .state import State, gradient


def contact_rows(rolling: list[sp.Expr], contact: Contact, s: State) -> sp.Matrix:
    """B_j (4 × len(v)): the gradients in v of Δṙ_j, the two rolling rows and ω_j."""
    rates = [contact.delta_r_dot, *rolling, contact.twist_rate]
    return sp.Matrix.vstack(*[gradient(rate, s.v) for rate in rates])


def twist_moment(contact: Contact) -> sp.Expr:
    """τ_j = 2 η_j ω_j, the moment the twist damper (22) transmits (zero at rest)."""
    return 2 * contact.eta * contact.twist_rate


def contact_frame(contact: Contact, s: State) -> sp.Matrix:
    """Columns: the inward normal −n_j and the face's two tangents, world axes."""
    return sp.Matrix.hstack(-contact.n, *[s.R * t for t in contact.frame.tangents])


def contact_point(kin: FingerKinematics, contact: Contact) -> sp.Matrix:
    """The contact centre x_0j − (r_j − Δr_j) n_j (world), on the compressed sphere."""
    return kin.x_0 - (contact.r - contact.delta_r) * contact.n


__all__ = ["contact_frame", "contact_point", "contact_rows", "twist_moment"]
