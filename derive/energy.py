"""Energies and dissipation (paper (23), (24), (22); docs/model.md §5, §7).

    K  = Σ_j ½ q̇_jᵀ H_j q̇_j + ½ m |ẋ|² + ½ wᵀ I w                     (23)
    P  = Σ_j k Δr_j³ / 3                                                (24)
    V_g = −Σ_links m g·c − m_obj g·x         (gravity; zero by default)
    φ  = (f_d / 2Σr) Σ_j |x_0j − x_M|²       (controller's virtual spring, tahara)
       = (f_d / 2(r_m + r_t)) |x_0m − x_0t|²  (pair, docs/model.md §9)
    V_N = Σ_j ½ N̂_jᵀ Γ_Nj N̂_j
    E  = K + P + V_g + φ + V_N,   dE/dt = −Σ_j (q̇_jᵀ C_j q̇_j + ξ_j Δṙ_j² + 2 T_j)   (45)
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .contact import Contact
from .hand import Hand
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State


@dataclass
class Energies:
    K: sp.Expr
    P: sp.Expr
    V_g: sp.Expr
    phi: sp.Expr
    V_N: sp.Expr
    dissipation: sp.Expr

    @property
    def E(self) -> sp.Expr:
        return self.K + self.P + self.V_g + self.phi + self.V_N

    @property
    def physical_potential(self) -> sp.Expr:
        """The potential of the plant itself (fingertips and gravity), not the controller's."""
        return self.P + self.V_g


def centroid(kins: list[FingerKinematics]) -> sp.Matrix:
    """x_M (2): the centroid of the fingertip centres."""
    return sum((k.x_0 for k in kins), sp.zeros(3, 1)) / len(kins)


def grasp_gain(hand: Hand, contacts: list[Contact], P: Parameters) -> sp.Expr:
    """f_d / Σ r_j, the stiffness of the controller's virtual spring (1)."""
    return P["control.f_d"].scalar / sum(c.r for c in contacts)


def spring_potential(hand: Hand, kins: list[FingerKinematics], contacts: list[Contact],
                     P: Parameters) -> sp.Expr:
    """φ, whose q_j-gradient is the position part of the controller (1) (docs/model.md §7, §9)."""
    gain = grasp_gain(hand, contacts, P)
    if hand.adaptive:
        x_M = centroid(kins)
        return gain / 2 * sum(((k.x_0 - x_M).T * (k.x_0 - x_M))[0, 0] for k in kins)
    a, b = kins
    d = a.x_0 - b.x_0
    return gain / 2 * (d.T * d)[0, 0]


def energies(hand: Hand, kins: list[FingerKinematics], contacts: list[Contact], s: State,
             P: Parameters) -> Energies:
    K = sp.Integer(0)
    V_g = sp.Integer(0)
    g = P["model.gravity"].matrix()
    V_N = sp.Integer(0)
    dissipation = sp.Integer(0)
    for kin, c in zip(kins, contacts):
        name = kin.finger.name
        fs = s.fingers[name]
        K += (fs.qd.T * kin.H * fs.qd)[0, 0] / 2
        for m_link, c_link in zip(kin.masses, kin.mass_centres):
            V_g -= m_link * (g.T * c_link)[0, 0]
        if fs.N_hat is not None:
            V_N += (fs.N_hat.T * P[f"{name}.Gamma_N"].matrix() * fs.N_hat)[0, 0] / 2
        C = P[f"{name}.C"].matrix()
        dissipation += (fs.qd.T * C * fs.qd)[0, 0] + c.xi * c.delta_r_dot**2 + 2 * c.T
    m = P["object.m"].scalar
    I_obj = P["object.I"].matrix()
    K += m * (s.xd.T * s.xd)[0, 0] / 2 + (s.w.T * I_obj * s.w)[0, 0] / 2
    V_g -= m * (g.T * s.x)[0, 0]
    P_contact = sum((c.P for c in contacts), sp.Integer(0))
    phi = spring_potential(hand, kins, contacts, P)
    return Energies(K=K, P=P_contact, V_g=V_g, phi=phi, V_N=V_N, dissipation=dissipation)
