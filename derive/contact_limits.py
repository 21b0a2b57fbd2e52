"""Where the soft-contact model stops describing a real fingertip (docs/model.md §12).

The model treats each fingertip as a whole sphere (§3) and assumes rolling without slipping
(§4). Two quantities say how far a run relies on that:

    rim angle  θ_j = ∠(e_j, −n_j)                the dome axis e_j (the last link's dome
                                                 axis of the hand file) against the
                                                 direction from the tip centre to the
                                                 contact (n_j the face's outward normal);
                                                 θ_j > π/2: the contact is past the rim
    friction   μ_j = √(λ_aj² + λ_bj²) / f_j      the friction coefficient the rolling rows
                                                 need: tangential over normal force (21)

θ_j = atan2(|e_j × (−n_j)|, e_j · (−n_j)) is exact at every angle (an arccos of the dot
product loses digits near 0 and π and turns rounding above 1 into NaN).

The runtime checks both on the output samples (`output_checks` of the manifest): by default
it warns, `checks.rim = "stop"` or `checks.friction = "stop"` makes a crossing end the run.
"""
from __future__ import annotations

import sympy as sp

from .contact import Contact
from .kinematics import FingerKinematics


def dome_axis(kin: FingerKinematics) -> sp.Matrix:
    """The last link's dome axis in the world frame: the axis of the fingertip hemisphere."""
    return kin.frames[-1] * kin.dome


def rim_angle(kin: FingerKinematics, contact: Contact) -> sp.Expr:
    """θ_j, the angle between the dome axis and the direction to the contact [rad]."""
    e, to_contact = dome_axis(kin), -contact.n
    cross = e.cross(to_contact)
    return sp.atan2(sp.sqrt(cross.dot(cross)), e.dot(to_contact))


def friction_needed(contact: Contact, lam: dict[str, sp.Symbol]) -> sp.Expr:
    """μ_j = |λ_tangential,j| / f_j, with λ's two rows of the finger's face (paper's order)."""
    name = contact.finger.name
    rows = [lam[f"{a}_{name}"] for a in contact.finger.face.tangents]
    return sp.sqrt(sum(r**2 for r in rows)) / contact.f


# The checks on these outputs: output name prefix, the bound the runtime compares with, the
# run status a stopping crossing ends with, and the configuration key that sets the mode.
LIMITS = [
    {"check": "rim", "output": "rim_angle", "limit": "pi/2", "unit": "rad",
     "status": "past_rim", "quantity": "contact past the hemisphere's rim"},
    {"check": "friction", "output": "mu", "limit": "checks.mu_max", "unit": "1",
     "status": "friction_limit", "quantity": "friction needed above checks.mu_max"},
]


def output_checks(finger_names: list[str]) -> list[dict]:
    """One manifest record per finger and limit: `output` exceeding `limit` is a crossing."""
    return [{"name": f"{lim['output']}_{n}>{lim['limit']}", "finger": n, **lim,
             "output": f"{lim['output']}_{n}"}
            for lim in LIMITS for n in finger_names]


__all__ = ["dome_axis", "friction_needed", "output_checks", "rim_angle"]
