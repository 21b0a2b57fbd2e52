"""What Fig. 6 plots: the imbalances ΔD∞ (42), (51) (docs/model.md §8), for n fingers.

Each Δ compares what a contact exerts on its fingertip with what the controller's virtual
spring asks, built from the controller's own expressions: the centroid x_M (2) and the share
Q = f_d/(nΣr) of (32)–(33). With D_j = n Rᵀ(x_0j − x_M) (the paper's I, M, T for n = 3, in
object axes) and finger j's face of outward normal s_j r_n and tangents (a, b):

    Δf_j  = f_j − Q s_j D_j[n]                    (the paper's T_Y = −D_t[Y] is this s_j)
    Δλ_aj = λ_aj + Q D_j[a]                        (each tangent a of the face)
    N_j   = −((r_j − Δr_j)/r_j) s_j r_n × R D_j    (41), the printed N_t's sign corrected
    ΔN_j  = J_Ωjᵀ (N̂_j − N_j)

On a polyhedral face (object-frame outward normal n, tangents t_a) s_j D_j[n] becomes n·D_j,
D_j[a] becomes t_a·D_j and s_j r_n becomes R n. For the paper's hand these are exactly docs/model.md §8's
components. For another hand with
the tahara controller they are the same definitions with n fingers (each finger's spring
target is the centroid of all n tips); for the pair controller, whose springs pull each tip
towards the other and carry no N̂_j, ΔD∞ is not defined and not reported.

The net contact wrench on the object (net_wrench) is the object's part of the same balance.
λ enters as the symbols `lambda_symbols`, which codegen binds to the solved multipliers.
"""
from __future__ import annotations

from typing import Any

import sympy as sp

from .contact import AXIS, Contact
from .hand import PolyFace, SurfaceFace
from .controller import spring_share
from .energy import centroid
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State


def net_wrench(model: Any, lam: dict[str, sp.Symbol]) -> sp.Matrix:
    """The net contact wrench on the object (force in world axes, torque in object axes): the
    object rows of the generalized force F − Aᵀλ of (29)–(30) without its velocity term w × I w.

    `model` is an equations.Model (A, F, bias in v's order; the object's 6 rows last)."""
    n_q = model.A.shape[1] - 6
    lam_vec = sp.Matrix(list(lam.values()))
    obj = model.F[n_q:, 0] - model.A[:, n_q:].T * lam_vec
    return obj + sp.Matrix([0, 0, 0, *model.bias[n_q + 3:n_q + 6, 0]])


def lambda_symbols(labels: list[str]) -> list[sp.Symbol]:
    """One symbol per constraint row (label "Y_index", ...), bound to λ by codegen."""
    return [sp.Symbol(f"lambda_{lab}", real=True) for lab in labels]


def _normal_cross(s: State, normal: str, D: sp.Matrix) -> sp.Matrix:
    """r_n × (R D) column by column: Σ_k ε(n, k, m) r_m D_k (needs no orthonormality of R)."""
    n = AXIS[normal]
    out = sp.zeros(3, 1)
    for k in range(3):
        if k == n:
            continue
        m = 3 - n - k
        eps = 1 if (n, k, m) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1
        out += eps * s.R[:, m] * D[k]
    return out


def delta_D(kins: list[FingerKinematics], contacts: list[Contact], s: State, P: Parameters,
            lam: dict[str, sp.Symbol]) -> list[tuple[str, sp.Expr | sp.Matrix]]:
    """The ΔD∞ components and N_j, Q by output name (Delta_f_<finger>, Delta_lambda_<a>_<finger>,
    Delta_N_<finger>, N_<finger>, Q)."""
    x_M = centroid(kins)
    n = len(kins)
    Q = spring_share(contacts, P)
    D = {k.finger.name: n * s.R.T * (k.x_0 - x_M) for k in kins}
    out: list[tuple[str, sp.Expr | sp.Matrix]] = []
    poly = {c.finger.name: isinstance(c.finger.face, (PolyFace, SurfaceFace)) for c in contacts}

    def along(c: Contact, k: int) -> sp.Expr:
        """Q times D_j's component along the face's outward normal (k = -1) or tangent k."""
        name, face = c.finger.name, c.finger.face
        if poly[name]:
            e = c.frame.normal if k < 0 else c.frame.tangents[k]
            return Q * (e.T * D[name])[0, 0]
        if k < 0:
            return Q * face.sign * D[name][AXIS[face.normal]]
        return Q * D[name][AXIS[face.tangents[k]]]

    for c in contacts:
        out.append((f"Delta_f_{c.finger.name}", c.f - along(c, -1)))
    for c in contacts:
        face, name = c.finger.face, c.finger.name
        for k, a in enumerate(face.tangents):
            out.append((f"Delta_lambda_{a}_{name}", lam[f"{a}_{name}"] + along(c, k)))
    N = {}
    for c in contacts:
        face, name = c.finger.face, c.finger.name
        if poly[name]:
            cross = c.n.cross(s.R * D[name])
            N[name] = -(c.r - c.delta_r) / c.r * cross
        else:
            N[name] = -face.sign * (c.r - c.delta_r) / c.r * _normal_cross(s, face.normal,
                                                                            D[name])
    for k in kins:
        name = k.finger.name
        out.append((f"Delta_N_{name}", k.J_Omega.T * (s.fingers[name].N_hat - N[name])))
    out += [(f"N_{name}", N[name]) for name in N]
    out.append(("Q", Q))
    return out


__all__ = ["delta_D", "lambda_symbols", "net_wrench"]
