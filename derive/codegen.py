"""A derived model as CasADi functions: rhs, outputs, validity, kinematics, grasp, chart, terms
(model_folder.py writes them as C with the manifest, the only thing that passes to the runtime).

The SymPy expressions of equations.py are walked into CasADi SX (sx.py). There the
orientation R is fed from a unit quaternion of the state, Ȧ·v is CasADi's directional
derivative of A·v along the flow, and the KKT system of docs/model.md §5 is solved by Schur
complement on the constraint rows, with symbolic Cholesky factors of the blocks of M
(block-diagonal per finger and object).
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from . import hand as hd
from .contact import edge_margins, face_bounds
from .contact_limits import friction_needed, rim_angle
from .equations import Model
from .equilibrium import delta_D, lambda_symbols, net_wrench
from .grasp import contact_frame, contact_point, contact_rows, twist_moment
from .kinematics import christoffel_coriolis, joint_derivatives
from .sx import SympyToCasadi, chol, chol_solve, quat_rate, quat_to_R
from .surface import POLE_MARGIN, curvatures

TANGENT_LABEL = {"X": "X", "Y": "Y", "Z": "Z"}


class Layout:
    """Named slices of a flat vector."""

    def __init__(self) -> None:
        self.entries: list[dict] = []
        self.size = 0

    def add(self, name: str, size: int, doc: str = "", unit: str = "") -> slice:
        self.entries.append({"name": name, "offset": self.size, "size": size, "doc": doc,
                             "unit": unit})
        self.size += size
        return slice(self.size - size, self.size)


def delta_D_doc(name: str) -> tuple[str, str]:
    """Description and unit of a ΔD∞ output (docs/model.md §3: N̂_j, N_j, ΔN_j are lengths)."""
    if name == "Q":
        return "Q = f_d/(nΣr), the controller's spring share (32)", "N/m"
    if name.startswith("N_"):
        return "N_j (41), what N̂_j tends to at rest", "m"
    kind = name.split("_")[1]
    return "ΔD∞ component (42), docs/model.md §8", {"f": "N", "lambda": "N", "N": "m"}[kind]


def finger_labels(model: Model) -> list[str]:
    """Constraint-row labels: λ_Y_index, λ_Z_index, λ_X_middle, ... (paper's λ order)."""
    return [f"{a}_{f.name}" for f in model.hand.fingers for a in f.face.tangents]


class Generated:
    """CasADi functions of one hand over (state, parameters)."""

    def __init__(self, model: Model, extra_inputs: list[sp.Symbol] | None = None):
        self.model = model
        self.extra_inputs = list(extra_inputs or [])
        hand, s = model.hand, model.s
        self.adaptive = hand.adaptive
        n_q = len(s.q_all)
        L = Layout()
        for f in hand.fingers:
            L.add(f"{f.name}.q", f.dof, "joint angles", "rad")
        L.add("object.x", 3, "object centre, world frame", "m")
        L.add("object.quat", 4, "unit quaternion (w, x, y, z), object frame to world: R = R(quat)", "")
        for f in hand.fingers:
            L.add(f"{f.name}.qd", f.dof, "joint velocities", "rad/s")
        L.add("object.xd", 3, "object velocity, world frame", "m/s")
        L.add("object.w", 3, "object angular velocity, OBJECT frame", "rad/s")
        if self.adaptive:
            for f in hand.fingers:
                L.add(f"{f.name}.N_hat", 3, "adaptive estimate N̂_j (33)", "m")
        L.add("dissipated", 1, "∫ dissipation dt (docs/model.md §7)", "J")
        if hand.curved:
            for f in hand.fingers:
                L.add(f"{f.name}.sigma", 2, "contact coordinates (u, v) on the surface: chart "
                      "longitude and latitude (docs/model.md §16)", "rad")
        self.add_states(L)
        self.state_layout = L
        self.nx = L.size
        self.xs = ca.SX.sym("x", self.nx)
        self.ps = ca.SX.sym("p", len(model.P.symbols) + len(self.extra_inputs))
        sl = {e["name"]: slice(e["offset"], e["offset"] + e["size"]) for e in L.entries}
        self.sl = sl
        xs = self.xs
        self.quat = xs[sl["object.quat"]]
        self.R = quat_to_R(self.quat)
        sym: dict[sp.Symbol, ca.SX] = {}
        for k, p in enumerate(model.P.symbols + self.extra_inputs):
            sym[p] = self.ps[k]
        for f in hand.fingers:
            fs = s.fingers[f.name]
            for k, qk in enumerate(fs.q):
                sym[qk] = xs[sl[f"{f.name}.q"]][k]
            for k, qk in enumerate(fs.qd):
                sym[qk] = xs[sl[f"{f.name}.qd"]][k]
            if self.adaptive:
                for k, nk in enumerate(fs.N_hat):
                    sym[nk] = xs[sl[f"{f.name}.N_hat"]][k]
            if fs.sigma is not None:
                for k, sk in enumerate(fs.sigma):
                    sym[sk] = xs[sl[f"{f.name}.sigma"]][k]
        for k in range(3):
            sym[s.x[k]] = xs[sl["object.x"]][k]
            sym[s.xd[k]] = xs[sl["object.xd"]][k]
            sym[s.w[k]] = xs[sl["object.w"]][k]
        for i in range(3):
            for j in range(3):
                sym[s.R[i, j]] = self.R[i, j]
        self.cv = SympyToCasadi(sym)
        cv = self.cv
        for sc in model.surfaces or []:   # the chart's n, c, t_u, t_v of σ (derive/surface.py)
            for ph, e in sc.bindings.items():
                cv.memo[ph] = cv(e)
        self.v = ca.vertcat(*[sym[e] for e in s.v])
        self.qd = ca.vertcat(*[sym[e] for e in s.qd_all])
        self.n_q = n_q

        self.kkt()

    def add_states(self, L: Layout) -> None:
        """States after ∫dissipation (none in the rolling model)."""

    def kkt(self) -> None:
        """The KKT system of docs/model.md §5: λ, v̇, the state derivative, E, dissipation."""
        model, cv, xs, sl, n_q = self.model, self.cv, self.xs, self.sl, self.n_q
        hand = model.hand
        # Terms of the KKT system.
        self.H = [cv(Hb) for Hb in model.H_blocks]
        self.A = cv(model.A)
        self.F = cv(model.F)
        self.Av = ca.mtimes(self.A, self.v)
        alpha = cv(model.P["model.alpha"].scalar)
        self.quat_dot = quat_rate(self.quat, xs[sl["object.w"]], alpha)
        sigma, self.sigma_dot = self.surface_coordinates()
        config = ca.vertcat(xs[0:n_q], xs[sl["object.x"]], self.quat, sigma)
        config_dot = ca.vertcat(self.qd, xs[sl["object.xd"]], self.quat_dot, self.sigma_dot)
        self.Adot_v = ca.jtimes(self.Av, config, config_dot)

        # Schur complement: λ = (A M⁻¹ Aᵀ)⁻¹ (A M⁻¹ F + Ȧv + α A v),  v̇ = M⁻¹ (F − Aᵀλ).
        blocks, offset = [], 0
        for Hb in self.H:
            nb = Hb.shape[0]
            blocks.append((offset, nb, chol(Hb)))
            offset += nb
        n_v = offset
        At = self.A.T
        Minv_At = ca.SX(n_v, self.A.shape[0])
        Minv_F = ca.SX(n_v, 1)
        for off, nb, Lb in blocks:
            rhs = ca.horzcat(At[off:off + nb, :], self.F[off:off + nb])
            sol = chol_solve(Lb, rhs)
            Minv_At[off:off + nb, :] = sol[:, :-1]
            Minv_F[off:off + nb] = sol[:, -1]
        S = ca.mtimes(self.A, Minv_At)
        S = (S + S.T) / 2
        b = ca.mtimes(self.A, Minv_F) + self.Adot_v + alpha * self.Av
        self.lam = chol_solve(chol(S), b)
        self.vdot = Minv_F - ca.mtimes(Minv_At, self.lam)

        N_dot = []
        if self.adaptive:
            for f in hand.fingers:
                N_dot.append(cv(model.ctrl.N_hat_dot[f.name]))
        self.dissipation = cv(model.energy.dissipation)
        self.xdot = ca.vertcat(self.qd, xs[sl["object.xd"]], self.quat_dot, self.vdot, *N_dot,
                               self.dissipation, self.sigma_dot)
        self.E = cv(model.energy.E)

    def surface_coordinates(self) -> tuple[ca.SX, ca.SX]:
        """The surface contact coordinates σ and σ̇ of derive/surface.py (empty on a face)."""
        if self.model.surfaces is None:
            return ca.SX(0, 1), ca.SX(0, 1)
        xs, sl = self.xs, self.sl
        return (ca.vertcat(*[xs[sl[f"{f.name}.sigma"]] for f in self.model.hand.fingers]),
                ca.vertcat(*[self.cv(sc.sigma_dot) for sc in self.model.surfaces]))

    # --- functions -------------------------------------------------------------------------
    def _fn(self, name, outs: list[tuple[str, ca.SX]]) -> ca.Function:
        return ca.Function(name, [self.xs, self.ps], [o for _, o in outs], ["x", "p"],
                           [n for n, _ in outs], {"cse": True})

    def rhs(self) -> ca.Function:
        return self._fn("rhs", [("xdot", self.xdot)])

    def output_layout(self) -> tuple[Layout, ca.SX]:
        m, cv = self.model, self.cv
        L = Layout()
        vals: list[ca.SX] = []

        def add(name, expr, doc="", unit=""):
            expr = ca.reshape(expr, -1, 1) if expr.shape[1] != 1 else expr
            L.add(name, expr.shape[0], doc, unit)
            vals.append(expr)

        en = m.energy
        add("E", self.E, "E of docs/model.md §7 (incl. gravity's potential)", "J")
        add("K", cv(en.K), "kinetic energy (23)", "J")
        add("P", cv(en.P), "fingertip potential (24)", "J")
        add("V_g", cv(en.V_g), "gravity potential", "J")
        add("phi", cv(en.phi), "controller's virtual-spring potential", "J")
        add("V_N", cv(en.V_N), "adaptive-estimate energy", "J")
        add("dissipation", self.dissipation, "Σ q̇ᵀCq̇ + ξΔṙ² + 2T (45)", "W")
        add("dE_dt", ca.mtimes(ca.jacobian(self.E, self.xs), self.xdot),
            "E's gradient times the state derivative", "W")
        add("constraint_power", -ca.dot(self.lam, self.Av), "−λᵀ A v: work rate of λ", "W")
        for c in m.contacts:
            add(f"f_{c.finger.name}", cv(c.f), "normal force f_j (21)", "N")
        labels = finger_labels(m)
        for k, lab in enumerate(labels):
            add(f"lambda_{lab}", self.lam[k], "rolling-constraint multiplier", "N")
        for c in m.contacts:
            add(f"delta_r_{c.finger.name}", cv(c.delta_r), "penetration Δr_j (6)", "m")
        for c in m.contacts:
            for a, co in zip(c.finger.face.tangents, c.coords):
                add(f"{a}_{c.finger.name}", cv(co), "contact coordinate (11)", "m")
        for k, lab in enumerate(labels):
            add(f"Av_{lab}", self.Av[k], "constraint residual (A v)", "m/s")
        add("speed", ca.norm_2(self.v),
            "|v| = √(|q̇|² + |ẋ|² + |w|²), the Euclidean norm of v = (q̇ [rad/s], ẋ [m/s], "
            "w [rad/s]) taken over numbers of mixed units; a scale for tolerances only",
            "mixed")
        wrench = self.with_lambda()(net_wrench(m, self.lambda_by_label()))
        add("object_force", wrench[0:3], "net contact force on the object, world", "N")
        add("object_torque", wrench[3:6], "net contact torque on the object, object frame", "N m")
        if self.adaptive:
            for name, expr in self.delta_D():
                add(name, expr, *delta_D_doc(name))
        for k, c in zip(m.kins, m.contacts):
            add(f"rim_angle_{c.finger.name}", cv(rim_angle(k, c)),
                "angle between the fingertip's dome axis (link 3) and the direction to the "
                "contact; above π/2 the contact is past the hemisphere's rim (docs/model.md §12)",
                "rad")
        for c, sc in zip(m.contacts, m.surfaces or []):
            add(f"curvature_{c.finger.name}", cv(sp.Matrix(curvatures(sc.chart))),
                "principal curvatures (κ_max, κ_min) of the object's surface at the contact "
                "(docs/model.md §16)", "1/m")
            add(f"chart_residual_{c.finger.name}", cv(sc.g),
                "g = τᵀ(p − c), zero at the closest point (docs/model.md §16)", "m^2")
        cvl = self.with_lambda()
        for c in m.contacts:
            add(f"mu_{c.finger.name}", cvl(self.friction_coefficient(c)),
                "friction coefficient the rolling needs, μ_j = |λ_tangential,j| / f_j "
                "(docs/model.md §12)", "1")
        return L, ca.vertcat(*vals)

    def friction_coefficient(self, c) -> sp.Expr:
        """μ_j of the output mu_<finger> (docs/model.md §12), λ as symbols."""
        return friction_needed(c, self.lambda_by_label())

    def lambda_by_label(self) -> dict[str, sp.Symbol]:
        """The multipliers as SymPy symbols by row label (bound by with_lambda)."""
        labels = finger_labels(self.model)
        return dict(zip(labels, lambda_symbols(labels)))

    def with_lambda(self) -> SympyToCasadi:
        """The SymPy → CasADi walker with the λ symbols bound to the solved multipliers."""
        syms = self.lambda_by_label().values()
        return SympyToCasadi({**self.cv.memo, **{s: self.lam[k] for k, s in enumerate(syms)}})

    def delta_D(self) -> list[tuple[str, ca.SX]]:
        """ΔD∞ (42), (51) from derive/equilibrium.py, with λ bound to the solved multipliers."""
        m, cv = self.model, self.with_lambda()
        return [(name, cv(e)) for name, e in delta_D(m.kins, m.contacts, m.s, m.P,
                                                    self.lambda_by_label())]

    def outputs(self) -> tuple[ca.Function, Layout]:
        L, y = self.output_layout()
        return self._fn("outputs", [("y", y)]), L

    def validity(self) -> tuple[ca.Function, list[dict]]:
        """g(x, p) > 0 while the model holds: 0 < Δr_j < r_j and each contact centre on its face.

        One record per check: its name, finger, quantity, bound and the run status it stops
        with."""
        m, cv = self.model, self.cv
        checks, g = [], []

        def check(name, finger, quantity, bound, status, expr):
            checks.append({"name": name, "finger": finger, "quantity": quantity, "bound": bound,
                           "status": status})
            g.append(cv(expr))

        for c in m.contacts:
            n = c.finger.name
            check(f"delta_r_{n}>0", n, "delta_r", "lower", "contact_lost", c.delta_r)
            check(f"delta_r_{n}<r", n, "delta_r", "upper", "penetration_limit", c.r - c.delta_r)
            if isinstance(c.finger.face, hd.SurfaceFace):
                check(f"pole_{n}", n, "v", "upper", "left_face",
                      sp.cos(c.coords[1]) - POLE_MARGIN)
                continue
            if isinstance(c.finger.face, hd.PolyFace):
                for k, margin in enumerate(edge_margins(c, m.P)):
                    check(f"edge{k}_{n}>0", n, f"edge{k}", "upper", "left_face", margin)
                continue
            for a, co, (lo, hi) in zip(c.finger.face.tangents, c.coords, face_bounds(c, m.P)):
                check(f"{a}_{n}>min", n, a, "lower", "left_face", co - lo)
                check(f"{a}_{n}<max", n, a, "upper", "left_face", hi - co)
        return self._fn("validity", [("g", ca.vertcat(*g))]), checks

    def kinematics(self) -> ca.Function:
        m, cv = self.model, self.cv
        outs = []
        for k in m.kins:
            n = k.finger.name
            outs.append((f"points_{n}", cv(sp.Matrix.hstack(*k.joints))))
            outs.append((f"frames_{n}", cv(sp.Matrix.hstack(*k.frames))))
            outs.append((f"x0_{n}", cv(k.x_0)))
            outs.append((f"J0_{n}", cv(k.J_0)))
            outs.append((f"JOmega_{n}", cv(k.J_Omega)))
        outs.append(("R", self.R))
        outs.append(("A", self.A))
        for k, Hb in zip(m.kins, self.H):
            outs.append((f"H_{k.finger.name}", Hb))
        return self._fn("kinematics", outs)

    def grasp(self) -> ca.Function:
        """Per contact: velocity rows B_j, frame, centre and twist moment (derive/grasp.py)."""
        m, cv = self.model, self.cv
        outs = []
        for j, (k, c) in enumerate(zip(m.kins, m.contacts)):
            n = k.finger.name
            outs.append((f"B_{n}", cv(contact_rows(m.rows[2 * j:2 * j + 2], c, m.s))))
            outs.append((f"frame_{n}", cv(contact_frame(c, m.s))))
            outs.append((f"point_{n}", cv(contact_point(k, c))))
            outs.append((f"twist_moment_{n}", cv(twist_moment(c))))
        return self._fn("grasp", outs)

    def chart(self) -> ca.Function:
        """Per finger on a smooth surface: g, G = ∂g/∂σ and the start of the closest-point
        iteration (derive/surface.py); the runtime solves g = 0 for the initial σ. The surface
        point c(σ) and its outward unit normal n(σ) (object frame) place a grasp by IK."""
        outs = []
        for f, sc in zip(self.model.hand.fingers, self.model.surfaces):
            outs += [(f"g_{f.name}", self.cv(sc.g)), (f"G_{f.name}", self.cv(sc.G)),
                     (f"guess_{f.name}", self.cv(sc.guess)),
                     (f"c_{f.name}", self.cv(sc.chart.c)),
                     (f"n_{f.name}", self.cv(sc.chart.normal))]
        return self._fn("chart", outs)

    def terms(self) -> ca.Function:
        """The KKT terms for tests: blocks of M, A, F and its parts, Ȧv, λ, v̇."""
        m, cv = self.model, self.cv
        outs = [(f"H_{k.finger.name}", Hb) for k, Hb in zip(m.kins, self.H)]
        outs += [("A", self.A), ("F", self.F), ("bias", cv(m.bias)), ("damping", cv(m.damping)),
                 ("potential_force", cv(m.potential_force)), ("Adot_v", self.Adot_v),
                 ("Av", self.Av), ("lambda", self.lam), ("vdot", self.vdot)]
        for k in m.kins:
            n = k.finger.name
            outs.append((f"u_{n}", cv(m.ctrl.u[n])))
            outs.append((f"grad_phi_{n}", cv(sp.Matrix([m.energy.phi]).jacobian(
                m.s.fingers[n].q).T)))
            outs.append((f"u_spring_{n}", cv(m.ctrl.u_s[n])))
            fs = m.s.fingers[n]
            outs.append((f"Cor_{n}", cv(christoffel_coriolis(k.H, fs.q, fs.qd))))
            dH = joint_derivatives(k.H, fs.q)
            outs.append((f"dH_dt_{n}", cv(sp.Matrix(k.H.rows, k.H.cols, [
                sum(dH_k[i] * qdk for dH_k, qdk in zip(dH, fs.qd)) for i in range(len(k.H))]))))
        return self._fn("terms", outs)


