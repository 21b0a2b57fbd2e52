"""Lagrange's equations (26)–(30) in the KKT form of docs/model.md §5.

    M(config) v̇ + Aᵀ λ = F(config, v, N̂),    A v̇ = −Ȧ v − α A v

M = blockdiag(H_j, m I₃, I);  for each finger F_j = −(Ḣ_j q̇_j − ½∂_q(q̇ᵀH_jq̇)) − ∂V/∂q_j
− (damping) + u_j;  for the object F_x = −∂V/∂x − (damping), F_w = −w × I w − ∂V/∂θ − (damping),
with V = P + V_g the plant's potential and the damping forces ξ_j Δṙ_j ∂Δṙ_j/∂v + ∂T_j/∂v
(21), (22). The linear solve is left to CasADi (codegen.py); this module stays symbolic.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import hand as hd
from .constraints import pfaffian, rolling_rows
from .contact import Contact, finger_contact
from .controller import Control, control
from .energy import Energies, energies
from .kinematics import FingerKinematics, finger_kinematics, newton_euler_bias
from .parameters import Parameters, hand_parameters
from .state import State, gradient, make_state, rotation_force
from .surface import surface_contact, surface_rows


@dataclass
class Model:
    hand: hd.Hand
    P: Parameters
    s: State
    kins: list[FingerKinematics]
    contacts: list[Contact]
    energy: Energies
    ctrl: Control
    rows: list[sp.Expr]            # A·v, six (or four) rolling-constraint expressions
    A: sp.Matrix
    H_blocks: list[sp.Matrix]      # H_j..., m I₃, I
    F: sp.Matrix                   # generalized forces, incl. bias and controller
    bias: sp.Matrix                # velocity terms (finger Coriolis, w × I w)
    damping: sp.Matrix             # ξ and η generalized forces
    potential_force: sp.Matrix     # ∂V/∂(config) along v's directions
    surfaces: list | None = None   # surface.SurfaceContact per finger on a smooth object


def generalized_gradient(V: sp.Expr, s: State) -> sp.Matrix:
    """∂V along each component of v: ∂/∂q, ∂/∂x, and ∂/∂θ on the rotation."""
    dq = [sp.diff(V, qk) for qk in s.q_all]
    dx = [sp.diff(V, xk) for xk in s.x]
    return sp.Matrix(dq + dx + list(rotation_force(V, s)))


def build(hand: hd.Hand) -> Model:
    P = hand_parameters(hand)
    s = make_state(hand)
    kins = [finger_kinematics(f, s.fingers[f.name].q, P) for f in hand.fingers]
    surfaces = None
    if hand.curved:
        pairs = [surface_contact(k, s, P) for k in kins]
        contacts, surfaces = [c for c, _ in pairs], [sc for _, sc in pairs]
    else:
        contacts = [finger_contact(k, s, P) for k in kins]
    en = energies(hand, kins, contacts, s, P)
    ctrl = control(hand, kins, contacts, s, P)
    roll = surface_rows if hand.curved else rolling_rows
    rows = [row for k, c in zip(kins, contacts) for row in roll(k, c, s)]
    A = pfaffian(rows, s)
    v = s.v

    bias = []
    for kin in kins:
        fs = s.fingers[kin.finger.name]
        bias.extend(list(newton_euler_bias(kin, fs.qd)))
    I_obj = P["object.I"].matrix()
    bias.extend([0, 0, 0])
    bias.extend(list(s.w.cross(I_obj * s.w)))
    bias = sp.Matrix(bias)

    damping = sp.zeros(len(v), 1)
    for c in contacts:
        damping += c.xi * c.delta_r_dot * gradient(c.delta_r_dot, v).T
        damping += 2 * c.eta * c.twist_rate * gradient(c.twist_rate, v).T

    potential_force = generalized_gradient(en.physical_potential, s)
    u = []
    for kin in kins:
        u.extend(list(ctrl.u[kin.finger.name]))
    U = sp.Matrix(u + [0] * 6)
    F = U - bias - potential_force - damping
    H_blocks = [k.H for k in kins] + [P["object.m"].scalar * sp.eye(3), I_obj]
    return Model(hand, P, s, kins, contacts, en, ctrl, rows, A, H_blocks, F, bias, damping,
                 potential_force, surfaces)
