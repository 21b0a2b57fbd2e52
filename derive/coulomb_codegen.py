"""The Coulomb contact model's CasADi functions (docs/model.md §15), beside the rolling ones.

Same state (plus ∫ friction power per contact; on a smooth object the contact coordinates σ
with the rolling model's contact equations), same parameters, with the mode inputs of
derive/friction.py appended to the parameter vector. The KKT system keeps the rows of the
sticking contacts only: with D = diag(stick per row),

    (D S D + I − D) λ_s = D (A M⁻¹ (F − Aᵀφ) + Ȧv + α A v),   S = A M⁻¹ Aᵀ
    v̇ = M⁻¹ (F − Aᵀ (λ_s + φ))

so a released row has λ_s = 0 and the tangential force of contact j is λ_s,j (stick), φ_j
(slip) or 0 (separated). With every contact sticking (D = I, φ = 0) this is the rolling
system. The validity functions add the mode guards, each > 0 while its mode holds (a guard of
another mode is 1):

    stick→slip      μ_s f_j − |λ_s,j|
    slip, held      HOLD_SPEED − |u_j|          (fast again: align the direction with u)
    slip, aligned   |u_j| − HOLD_SPEED/2        (slow: hold the direction d_j = u/|u|)
    slip→stick      u_jᵀ d_j + h (held)         (the slip reversed along d_j)
                    h = 2a exp(1 − |u_j|/a), a = REST_FLOOR: h > 2|u_j| while |u_j| ≤ a, so
                    it does not fire before a slip that starts from rest has a direction;
                    a reversal fires at |u_j| ≈ 1.4a
    touch→separated min(Δr_j, f_j/(k r))  (the law (21) or Δr_j reaches 0: the law has a
                                           second root at Δr = 0, and a step may jump both)
    separated→touch −min(Δr_j, f_j/(k r))  (both Δr_j > 0 and the law positive)
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from .codegen import Generated, Layout
from .sx import chol, chol_solve, quat_rate
from .contact import edge_margins, face_bounds
from .equations import Model
from .friction import HOLD_SPEED, MODES, REST_FLOOR, coulomb_terms
from .surface import POLE_MARGIN
from . import hand as hd

COULOMB_DIR = "coulomb"
# The mode guards of the validity function: kind, what crosses, the transition it starts.
GUARDS = [
    ("stick_slip", "tangential force reached mu_static f", "stick", "slip"),
    ("slip_align", "slip speed rose above the held band", "slip", "slip"),
    ("slip_hold", "slip speed fell into the held band", "slip", "slip"),
    ("slip_stop", "slip velocity reversed along its direction", "slip", "stick"),
    ("separation", "normal force or penetration reached 0", "touch", "separated"),
    ("recontact", "penetration and normal force positive again", "separated", "touch"),
]


class GeneratedCoulomb(Generated):
    """The generated functions of one hand with the contact mode as an input."""

    def __init__(self, model: Model):
        self.terms_c = coulomb_terms(model)
        super().__init__(model, extra_inputs=self.terms_c.inputs.symbols)

    def add_states(self, L: Layout) -> None:
        L.add("friction_work", len(self.model.contacts),
              "∫ φ_jᵀ u_j dt per contact: the work kinetic friction dissipated", "J")

    def kkt(self) -> None:
        model, cv, xs, sl, n_q = self.model, self.cv, self.xs, self.sl, self.n_q
        T = self.terms_c
        self.H = [cv(Hb) for Hb in model.H_blocks]
        self.A = cv(model.A)
        self.F = cv(T.F)
        u = ca.mtimes(self.A, self.v)
        alpha = cv(model.P["model.alpha"].scalar)
        self.quat_dot = quat_rate(self.quat, xs[sl["object.w"]], alpha)
        # a smooth object's contact coordinates σ move with the closest point whatever the
        # mode (derive/surface.py: σ̇ reads the tip centres only), and A depends on them
        sigma, self.sigma_dot = self.surface_coordinates()
        config = ca.vertcat(xs[0:n_q], xs[sl["object.x"]], self.quat, sigma)
        config_dot = ca.vertcat(self.qd, xs[sl["object.xd"]], self.quat_dot, self.sigma_dot)
        Adot_v = ca.jtimes(u, config, config_dot)
        self.stick = ca.vertcat(*[cv(cm.stick) for cm in T.inputs.contacts for _ in range(2)])
        self.phi = ca.vertcat(*[cv(ph) for ph in T.phi])
        self.u = u
        D = ca.diag(self.stick)
        blocks, offset = [], 0
        for Hb in self.H:
            nb = Hb.shape[0]
            blocks.append((offset, nb, chol(Hb)))
            offset += nb
        n_v = offset
        At = self.A.T
        F_known = self.F - ca.mtimes(At, self.phi)
        Minv_At = ca.SX(n_v, self.A.shape[0])
        Minv_F = ca.SX(n_v, 1)
        for off, nb, Lb in blocks:
            sol = chol_solve(Lb, ca.horzcat(At[off:off + nb, :], F_known[off:off + nb]))
            Minv_At[off:off + nb, :] = sol[:, :-1]
            Minv_F[off:off + nb] = sol[:, -1]
        S = ca.mtimes(self.A, Minv_At)
        S = (S + S.T) / 2
        S_eff = ca.mtimes(ca.mtimes(D, S), D) + ca.diag(1 - self.stick)
        b = ca.mtimes(D, ca.mtimes(self.A, Minv_F) + Adot_v + alpha * u)
        self.lam_stick = chol_solve(chol(S_eff), b)
        self.lam = self.lam_stick + self.phi
        self.Av = ca.mtimes(D, u)            # the residual of the rows that hold
        self.Adot_v = ca.mtimes(D, Adot_v)
        self.vdot = Minv_F - ca.mtimes(Minv_At, self.lam_stick)
        self.u_dot = ca.mtimes(self.A, self.vdot) + Adot_v   # d/dt of every row's u
        N_dot = [cv(model.ctrl.N_hat_dot[f.name]) for f in model.hand.fingers] \
            if self.adaptive else []
        self.dissipation = cv(T.dissipation)
        self.friction_power = ca.vertcat(*[cv(pw) for pw in T.friction_power])
        self.xdot = ca.vertcat(self.qd, xs[sl["object.xd"]], self.quat_dot, self.vdot, *N_dot,
                               self.dissipation, self.sigma_dot, self.friction_power)
        self.E = cv(T.E)

    def output_layout(self) -> tuple[Layout, ca.SX]:
        view = self.model
        T = self.terms_c
        # the rolling outputs, with the normal force as exerted and P of max(Δr, 0)
        self.model = _masked(view, T)
        try:
            L, y = super().output_layout()
        finally:
            self.model = view
        vals = [y]

        def add(name, expr, doc, unit):
            L.add(name, expr.shape[0], doc, unit)
            vals.append(expr)

        cv = self.cv
        for j, (c, cm) in enumerate(zip(view.contacts, T.inputs.contacts)):
            n = c.finger.name
            add(f"mode_{n}", cv(sp.Matrix([cm.mode])), "contact mode: 0 stick, 1 slip, "
                "2 separated (docs/model.md §15)", "1")
            add(f"slip_speed_{n}", ca.norm_2(self.u[2 * j:2 * j + 2]),
                "|u_j| = |A_j v|, relative tangential speed at the contact centre", "m/s")
            add(f"slip_velocity_{n}", self.u[2 * j:2 * j + 2],
                "u_j = A_j v along the face tangents: fingertip's material point minus the "
                "object's at the contact centre", "m/s")
            add(f"friction_power_{n}", self.friction_power[j],
                "φ_jᵀ u_j, power dissipated by kinetic friction", "W")
            add(f"f_law_{n}", cv(sp.Matrix([T.f_law[j]])),
                "k Δr² + ξ_j Δṙ, the law (21) whether or not the contact touches", "N")
        return L, ca.vertcat(*vals)

    def friction_coefficient(self, c) -> sp.Expr:
        """|λ_j| / f_j as exerted; 0 for a separated contact (no normal force)."""
        name = c.finger.name
        lam = self.lambda_by_label()
        cm = next(m for m in self.terms_c.inputs.contacts if m.name == name)
        rows = [lam[f"{a}_{name}"] for a in c.finger.face.tangents]
        return sp.sqrt(sum(r**2 for r in rows)) / (cm.touch * c.f + cm.sep)

    def validity(self) -> tuple[ca.Function, list[dict]]:
        m, cv, T = self.model, self.cv, self.terms_c
        checks, g = [], []

        def check(name, finger, quantity, bound, status, expr, **extra):
            checks.append({"name": name, "finger": finger, "quantity": quantity, "bound": bound,
                           "status": status, **extra})
            g.append(expr)

        for j, (c, cm) in enumerate(zip(m.contacts, T.inputs.contacts)):
            n = c.finger.name
            lam = self.lam_stick[2 * j:2 * j + 2]
            stick, slip, sep, touch = (cv(sp.Matrix([e]))
                                       for e in (cm.stick, cm.slip, cm.sep, cm.touch))
            f = cv(sp.Matrix([c.f]))
            u = self.u[2 * j:2 * j + 2]
            speed = ca.sqrt(ca.dot(u, u))
            rest = 2 * REST_FLOOR * ca.exp(1 - speed / REST_FLOOR)
            align = cv(sp.Matrix([cm.align]))
            held, aligned = slip * (1 - align), slip * align
            guards = {
                "stick_slip": stick * (cv(sp.Matrix([cm.mu_s])) * f - ca.norm_2(lam))
                + (1 - stick),
                "slip_align": held * (HOLD_SPEED - speed) + (1 - held),
                "slip_hold": aligned * (speed - HOLD_SPEED / 2) + (1 - aligned),
                "slip_stop": held * (ca.dot(u, cv(cm.d)) + rest) + (1 - held),
                "separation": touch * ca.fmin(cv(sp.Matrix([c.delta_r])),
                                              f / cv(sp.Matrix([c.k * c.r]))) + (1 - touch),
                "recontact": sep * -ca.fmin(cv(sp.Matrix([c.delta_r])),
                                            f / cv(sp.Matrix([c.k * c.r]))) + (1 - sep),
            }
            for kind, quantity, frm, to in GUARDS:
                check(f"{kind}_{n}", n, quantity, frm, "transition", guards[kind], kind=kind,
                      to=to)
            check(f"delta_r_{n}<r", n, "delta_r", "upper", "penetration_limit",
                  cv(sp.Matrix([c.r - c.delta_r])))
            if isinstance(c.finger.face, hd.SurfaceFace):
                check(f"pole_{n}", n, "v", "upper", "left_face",
                      cv(sp.Matrix([sp.cos(c.coords[1]) - POLE_MARGIN])))
                continue
            if isinstance(c.finger.face, hd.PolyFace):
                for k, margin in enumerate(edge_margins(c, m.P)):
                    check(f"edge{k}_{n}>0", n, f"edge{k}", "upper", "left_face",
                          cv(sp.Matrix([margin])))
                continue
            for a, co, (lo, hi) in zip(c.finger.face.tangents, c.coords, face_bounds(c, m.P)):
                check(f"{a}_{n}>min", n, a, "lower", "left_face", cv(sp.Matrix([co - lo])))
                check(f"{a}_{n}<max", n, a, "upper", "left_face", cv(sp.Matrix([hi - co])))
        return self._fn("validity", [("g", ca.vertcat(*g))]), checks

    def terms(self) -> ca.Function:
        base = super().terms()
        outs = [(n, base(self.xs, self.ps)[k]) for k, n in enumerate(base.name_out())]
        outs += [("phi", self.phi), ("u", self.u), ("u_dot", self.u_dot),
                 ("lambda_stick", self.lam_stick)]
        return self._fn("terms", outs)

    def manifest_extra(self) -> dict:
        inputs = self.terms_c.inputs
        n_p = len(self.model.P.symbols)
        return {"contact_model": "coulomb", "modes": list(MODES),
                "slip_direction": {"hold_speed": HOLD_SPEED, "rest_floor": REST_FLOOR},
                "mode_inputs": {"offset": n_p, "size": len(inputs.symbols),
                                "layout": inputs.layout(n_p)}}


def _masked(model: Model, T) -> Model:
    """The Model as the rolling outputs should see it under Coulomb contact: the normal force
    as exerted (touch_j f_j), P = Σ k max(Δr, 0)³/3, F without tangential forces."""
    from dataclasses import replace
    contacts = [replace(c, f=f) for c, f in zip(model.contacts, T.f)]
    return replace(model, contacts=contacts, F=T.F, energy=replace(model.energy, P=T.P))
