"""Blind-grasping control (paper (1), (32)–(34); docs/model.md §6, §9).

Tahara: u_j = −(f_d/Σr) J_0jᵀ (x_0j − x_M) − C_j q̇_j − (r_j f_d / nΣr) J_Ωjᵀ N̂_j  (1),(32),(34)
        dN̂_j/dt = (r_j f_d / nΣr) Γ_Nj⁻¹ J_Ωj q̇_j                                    (33)
        (n fingers, x_M their centroid; the paper's hand has n = 3)
Pair:   u_j = −(f_d/(r_m + r_t)) J_0jᵀ (x_0j − x_0k) − C_j q̇_j                        (§9)

Written from the printed control laws, not from φ: a test checks ∂φ/∂q_j against them.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .contact import Contact
from .energy import centroid, grasp_gain
from .hand import Hand
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State


@dataclass
class Control:
    u: dict[str, sp.Matrix]             # joint torques per finger
    N_hat_dot: dict[str, sp.Matrix]     # adaptive law (triple only)
    u_s: dict[str, sp.Matrix]           # (1) without damping: the virtual spring part


def spring_share(contacts: list[Contact], P: Parameters) -> sp.Expr:
    """Q = f_d / (n Σr) for n fingers (the paper's f_d/(3Σr), docs/model.md §6, §8)."""
    return P["control.f_d"].scalar / (len(contacts) * sum(c.r for c in contacts))


def adaptive_gain(contact: Contact, contacts: list[Contact], P: Parameters) -> sp.Expr:
    """r_j f_d / (n Σr), the coefficient of (32) and (33) (n = 3 in the paper)."""
    return contact.r * spring_share(contacts, P)


def control(hand: Hand, kins: list[FingerKinematics], contacts: list[Contact], s: State,
            P: Parameters) -> Control:
    gain = grasp_gain(hand, contacts, P)
    u, u_s, N_dot = {}, {}, {}
    if hand.adaptive:
        x_M = centroid(kins)
        targets = {k.finger.name: x_M for k in kins}
    else:
        a, b = kins
        targets = {a.finger.name: b.x_0, b.finger.name: a.x_0}
    for kin, c in zip(kins, contacts):
        name = kin.finger.name
        fs = s.fingers[name]
        spring = -gain * kin.J_0.T * (kin.x_0 - targets[name])
        u_s[name] = spring
        u[name] = spring - P[f"{name}.C"].matrix() * fs.qd
        if hand.adaptive:
            cj = adaptive_gain(c, contacts, P)
            u[name] = u[name] - cj * kin.J_Omega.T * fs.N_hat
            Gamma = P[f"{name}.Gamma_N"].matrix()
            N_dot[name] = Gamma.LUsolve(cj * kin.J_Omega * fs.qd)
    return Control(u=u, N_hat_dot=N_dot, u_s=u_s)
