"""Coulomb contact modes as inputs of the generated functions (docs/model.md §15).

Each contact j is, at every instant, in a mode m_j ∈ {0 stick, 1 slip, 2 separated}, an input
of the generated functions (so one compiled function serves every combination). The
indicators are polynomials in m_j, exact at the integers:

    stick_j = (1 − m)(2 − m)/2,   slip_j = m (2 − m),   sep_j = m (m − 1)/2,
    touch_j = stick_j + slip_j

- stick: the two rolling rows of §4 hold; their multipliers λ_j are the static friction force.
- slip: the rows are released; the kinetic friction force acts at the contact centre, equal
  and opposite on fingertip and object, as the multiplier-like tangential force

      φ_j = μ_k f_j e_j,   e_j = u_j/|u_j| (aligned) or d_j (held),   u_j = A_j v

  entering the equations as −A_jᵀ φ_j (A_jᵀ maps a force along the face tangents at the
  contact centre to generalized forces; u_j is the rows' relative tangential velocity of the
  two material points there). Its power −φ_jᵀu_j is −μ_k f_j |u_j| when aligned. u/|u| has
  the stiffness μ_k f_j/|u_j| across the slip, unbounded where every slip starts and ends
  (u = 0), so below HOLD_SPEED the direction is held: d_j, a unit vector the runtime sets
  (the consistent slip direction at a start, u/|u| when a slip slows down), while the
  magnitude μ_k f_j stays exact. `align_j` (0 held, 1 aligned) is a mode input too.
- separated: no normal force, no twist damping, no rows.

The normal force keeps the law (21), f_j = k Δr_j² + ξ_j Δṙ_j, while the contact touches; a
contact separates where f_j reaches 0 and touches again where Δr_j > 0 and that law is
positive again. The force is thus max(0, kΔr² + ξ_jΔṙ): continuous at both switches (ξ_j's
patch area vanishes at Δr = 0). While the law is clipped with Δr_j > 0 the elastic energy
k Δr³/3 is released without work: that power, −k Δr_j² Δṙ_j ≥ 0, is dissipation, so
    E = K + Σ_j k max(Δr_j, 0)³/3 + V_g + φ + V_N
is continuous across every switch and
    dE/dt = −Σ_j (q̇ᵀCq̇ + touch_j (ξ_jΔṙ² + 2T_j) + φ_jᵀu_j + sep_j (−kΔr_j²Δṙ_j)) ≤ 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .contact import Contact
from .equations import Model, generalized_gradient
from .state import State, gradient

MODES = ("stick", "slip", "separated")
# Below HOLD_SPEED [m/s] of slip speed the friction direction is held (it switches to
# held below HOLD_SPEED/2, to aligned above HOLD_SPEED): the stiffness of u/|u| across the
# slip, μ_k f/(m_eff |u|), is then bounded by its value at HOLD_SPEED/2. With it Table I at
# μ = 0.5 (24 transitions) takes as many steps per simulated second as the rolling run.
HOLD_SPEED = 1e-4
# The slip guards ignore slip speeds below REST_FLOOR [m/s] (the default atol): a slip that
# starts from rest has no direction there yet.
REST_FLOOR = 1e-10


class ramp(sp.Function):
    """max(x, 0), kept unevaluated (codegen turns it into fmax)."""


@dataclass
class ContactMode:
    """The mode inputs of one contact and what follows from them."""

    name: str
    mode: sp.Symbol
    mu_s: sp.Symbol
    mu_k: sp.Symbol
    d: sp.Matrix                 # held slip direction (2, face tangents)
    align: sp.Symbol             # 1: friction along u/|u|; 0: along d

    @property
    def stick(self) -> sp.Expr:
        m = self.mode
        return (1 - m) * (2 - m) / 2

    @property
    def slip(self) -> sp.Expr:
        m = self.mode
        return m * (2 - m)

    @property
    def sep(self) -> sp.Expr:
        m = self.mode
        return m * (m - 1) / 2

    @property
    def touch(self) -> sp.Expr:
        m = self.mode
        return (2 - m) * (1 + m) / 2


@dataclass
class ModeInputs:
    """The inputs appended to the parameter vector: per contact (mode, μ_s, μ_k, d)."""

    contacts: list[ContactMode]

    @property
    def symbols(self) -> list[sp.Symbol]:
        out: list[sp.Symbol] = []
        for c in self.contacts:
            out += [c.mode, c.mu_s, c.mu_k, *c.d, c.align]
        return out

    def layout(self, offset: int) -> list[dict]:
        """Manifest records of the inputs, after `offset` parameter entries."""
        out = []
        for c in self.contacts:
            for key, size, unit, doc in (
                    ("mode", 1, "1", "contact mode: 0 stick, 1 slip, 2 separated"),
                    ("mu_static", 1, "1", "static friction coefficient μ_s"),
                    ("mu_kinetic", 1, "1", "kinetic friction coefficient μ_k"),
                    ("slip_direction", 2, "1", "held slip direction d_j (face tangents)"),
                    ("align", 1, "1", "1: friction along u/|u|; 0: along the held d_j")):
                out.append({"name": f"{c.name}.{key}", "offset": offset, "size": size,
                            "unit": unit, "doc": doc})
                offset += size
        return out


def mode_inputs(finger_names: list[str]) -> ModeInputs:
    cms = []
    for n in finger_names:
        sym = lambda k: sp.Symbol(f"{k}_{n}", real=True)  # noqa: E731
        cms.append(ContactMode(n, sym("mode"), sym("mu_s"), sym("mu_k"),
                               sp.Matrix([sym("d0"), sym("d1")]), sym("align")))
    return ModeInputs(cms)


@dataclass
class CoulombTerms:
    """The mode-dependent equations of one hand (SymPy), beside the rolling Model."""

    inputs: ModeInputs
    F: sp.Matrix                 # generalized forces without the tangential contact forces
    slip_velocity: list[sp.Matrix]   # u_j = A_j v per contact (2)
    phi: list[sp.Matrix]             # kinetic friction force φ_j (zero unless slipping)
    friction_power: list[sp.Expr]    # φ_jᵀ u_j
    dissipation: sp.Expr
    E: sp.Expr
    f: list[sp.Expr]                 # normal force as exerted: touch_j · f_j
    f_law: list[sp.Expr]             # the law (21) itself, f_j
    P: sp.Expr                       # Σ k max(Δr, 0)³/3


def contact_force(c: Contact, s: State) -> sp.Matrix:
    """Generalized force of contact j's normal spring, its damping and its twist damping,
    as the rolling model's F carries them (with the minus sign): ∂P_j + ξ_jΔṙ ∂Δṙ + 2η_j τ ∂τ."""
    v = s.v
    out = generalized_gradient(c.P, s)
    out += c.xi * c.delta_r_dot * gradient(c.delta_r_dot, v).T
    out += 2 * c.eta * c.twist_rate * gradient(c.twist_rate, v).T
    return out


def coulomb_terms(model: Model) -> CoulombTerms:
    """F, friction, dissipation and E of docs/model.md §15 for every mode combination."""
    s, P = model.s, model.P
    names = [c.finger.name for c in model.contacts]
    inputs = mode_inputs(names)
    v = s.v
    U = []
    for kin in model.kins:
        U.extend(list(model.ctrl.u[kin.finger.name]))
    U = sp.Matrix(U + [0] * 6)
    F = U - model.bias - generalized_gradient(model.energy.V_g, s)
    dissipation = sp.Integer(0)
    for kin in model.kins:
        fs = s.fingers[kin.finger.name]
        dissipation += (fs.qd.T * P[f"{kin.finger.name}.C"].matrix() * fs.qd)[0, 0]
    E_pot = sp.Integer(0)
    u_all, phi_all, power_all, f_out, f_law = [], [], [], [], []
    for j, (c, cm) in enumerate(zip(model.contacts, inputs.contacts)):
        F -= cm.touch * contact_force(c, s)
        u = sp.Matrix(model.rows[2 * j:2 * j + 2])
        # |u| + 1e-300: finite at u = 0, where the aligned term is multiplied by align = 0
        u_hat = u / sp.sqrt(u[0]**2 + u[1]**2 + sp.Float(1e-300))
        phi = cm.slip * cm.mu_k * c.f * (cm.align * u_hat + (1 - cm.align) * cm.d)
        power = (phi.T * u)[0, 0]
        pos = ramp(c.delta_r)
        dissipation += cm.touch * (c.xi * c.delta_r_dot**2 + 2 * c.T) + power \
            - cm.sep * c.k * pos**2 * c.delta_r_dot
        E_pot += c.k * pos**3 / 3
        u_all.append(u)
        phi_all.append(phi)
        power_all.append(power)
        f_out.append(cm.touch * c.f)
        f_law.append(c.f)
    en = model.energy
    E = en.K + E_pot + en.V_g + en.phi + en.V_N
    return CoulombTerms(inputs, F, u_all, phi_all, power_all, dissipation, E, f_out, f_law,
                        E_pot)


__all__ = ["HOLD_SPEED", "REST_FLOOR", "MODES", "ModeInputs", "CoulombTerms", "coulomb_terms", "contact_force", "ramp"]
