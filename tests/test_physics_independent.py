"""Every physics term of both shipped models against formulas written here in NumPy from the
generated kinematic outputs alone (joint origins, link frames, fingertip centres, J_0, R) and
the parameters, at random states where the model holds (0 < Δr_j < r_j) with random,
symmetry-free parameters (tests/conftest.py: unequal fingers, full inertias, full C and Γ_N).

Derivatives the formulas need (link Jacobians, the potential's gradient, Δṙ) are central
differences of those outputs with step h = 1e-6 (m, rad): truncation ~h²·|g'''| ≈ 1e-12 and
rounding ~eps·|g|/h ≈ 1e-10 relative, so comparisons are to FD_TOL = 1e-7 relative to the
size of the compared block; a planted modelling error moves a term by ≥ 1e-4 of it.
Terms without differences (controller, adaptive law, energies) are compared to 1e-12.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import block_diag

from conftest import FACE_DISTANCE, random_params, valid_state
from tripfinger.config.state import R_from_quat, quat_from_R, velocity_indices

N_STATES = 8
H = 1e-6
FD_TOL = 1e-7
TOL = 1e-12
AXIS = {"X": 0, "Y": 1, "Z": 2}


def close(a, b, tol, what=""):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    err = np.abs(a - b).max() / scale
    assert err <= tol, f"{what}: relative difference {err:.3g} > {tol:g}"


def rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    M = np.eye(3)
    M[i, i] = M[j, j] = c
    M[i, j], M[j, i] = -s, s
    return M


def vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2


class Point:
    """One random state of one model, with the hand-written quantities of the note."""

    def __init__(self, model, rng):
        self.model = model
        self.prm, self.x, self.p = valid_state(model, random_params(rng, fingers=len(
            model.fingers)), rng)
        self.iv = velocity_indices(model)
        self.x[self.iv] = rng.normal(0, 0.5, len(self.iv))      # A v ≠ 0: every term active
        if model.adaptive:
            for f in model.fingers:
                self.x[model.state[f"{f}.N_hat"].slice] = rng.normal(0, 1e-2, 3)
        self.kin = model.kinematics(self.x, self.p)
        self.terms = {k: np.asarray(v) for k, v in
                      model.function("terms").call({"x": self.x, "p": self.p}).items()}
        self.y = model.outputs_of(self.x, self.p)
        self.R = R_from_quat(self.x[model.state["object.quat"].slice])

    # ---- state access
    def s(self, name, x=None):
        return (self.x if x is None else x)[self.model.state[name].slice]

    def out(self, name, y=None):
        v = (self.y if y is None else y)[self.model.outputs[name].slice]
        return float(v[0]) if len(v) == 1 else v

    # ---- configuration moved along one velocity direction (q_j, x, or R → R·Rot(e_k, h))
    def moved(self, k: int, h: float) -> np.ndarray:
        m, x = self.model, self.x.copy()
        nq = sum(m.dof.values())
        if k < nq:
            qs = np.concatenate([self.s(f"{f}.q") for f in m.fingers])
            qs[k] += h
            off = 0
            for f in m.fingers:
                x[m.state[f"{f}.q"].slice] = qs[off:off + m.dof[f]]
                off += m.dof[f]
        elif k < nq + 3:
            x[m.state["object.x"].offset + k - nq] += h
        else:
            x[m.state["object.quat"].slice] = quat_from_R(self.R @ rot(k - nq - 3, h))
        return x

    def gradient(self, g) -> np.ndarray:
        """Central-difference gradient of a scalar or vector function of the state along v."""
        cols = [(np.asarray(g(self.moved(k, H))) - np.asarray(g(self.moved(k, -H)))) / (2 * H)
                for k in range(len(self.iv))]
        return np.stack(cols, axis=-1)

    # ---- the note's formulas
    def face(self, f):
        return next(e["face"] for e in self.model.manifest["fingers"] if e["name"] == f)

    def delta_r(self, f, x):
        """(6): Δr_j = r_j + D + s r_nᵀ(x − x_0j), x_0j from the kinematics."""
        fc = self.face(f)
        kin = self.model.kinematics(x, self.p)
        R = R_from_quat(self.s("object.quat", x))
        D = self.prm.object.block(FACE_DISTANCE[f].split(".")[1])
        return (self.prm.finger(f).r + D + fc["sign"] * R[:, AXIS[fc["normal"]]]
                @ (self.s("object.x", x) - kin[f"x0_{f}"].ravel()))

    def patch(self, f):
        r, dr = self.prm.finger(f).r, self.delta_r(f, self.x)
        return np.pi * (2 * r * dr - dr * dr)

    def link_jacobians(self, f):
        """Per link: mass-centre Jacobian and world angular-velocity Jacobian, by differences
        of the joint origins and link frames (columns of the finger's own q only)."""
        m = self.model
        fp = self.prm.finger(f)
        nq0 = sum(m.dof[g] for g in m.fingers[:m.fingers.index(f)])

        def centres(x):
            pts = m.kinematics(x, self.p)[f"points_{f}"]
            return np.stack([pts[:, k] + fp.lg[k] / fp.l[k] * (pts[:, k + 1] - pts[:, k])
                             for k in range(3)])

        def frames(x):
            return m.kinematics(x, self.p)[f"frames_{f}"].reshape(3, 3, 3, order="F")

        cols = range(nq0, nq0 + m.dof[f])
        Jc = np.stack([(centres(self.moved(k, H)) - centres(self.moved(k, -H))) / (2 * H)
                       for k in cols], axis=-1)                      # link × 3 × dof
        Fr = frames(self.x)
        Jw = np.zeros((3, 3, len(cols)))
        for j, k in enumerate(cols):
            dF = (frames(self.moved(k, H)) - frames(self.moved(k, -H))) / (2 * H)
            for link in range(3):
                Jw[link, :, j] = vee(dF[:, :, link] @ Fr[:, :, link].T)
        return Jc, Jw, Fr

    def H_hand(self, f):
        """H_j = Σ_links m J_cᵀJ_c + J_ωᵀ (R_k I_k R_kᵀ) J_ω (world angular Jacobians)."""
        fp = self.prm.finger(f)
        Jc, Jw, Fr = self.link_jacobians(f)
        Hm = np.zeros((self.model.dof[f],) * 2)
        for k, I in enumerate((fp.I1, fp.I2, fp.I3)):
            Rk = Fr[:, :, k]
            Hm += fp.m[k] * Jc[k].T @ Jc[k] + Jw[k].T @ Rk @ np.array(I) @ Rk.T @ Jw[k]
        return Hm

    def gain(self):
        return self.prm.block("control.f_d") / sum(self.prm.finger(f).r for f in self.model.fingers)

    def x0(self, f):
        return self.kin[f"x0_{f}"].ravel()

    def u_hand(self, f):
        """(34) for three fingers, the pair controller (docs/model.md §9) for two."""
        m, kin = self.model, self.kin
        qd = self.s(f"{f}.qd")
        fp = self.prm.finger(f)
        if m.adaptive:
            target = sum(self.x0(g) for g in m.fingers) / 3
        else:
            target = self.x0(next(g for g in m.fingers if g != f))
        u = -self.gain() * kin[f"J0_{f}"].T @ (self.x0(f) - target) - np.array(fp.C) @ qd
        if m.adaptive:
            cj = fp.r * self.prm.block("control.f_d") / (3 * sum(self.prm.finger(g).r for g in m.fingers))
            u -= cj * kin[f"JOmega_{f}"].T @ self.s(f"{f}.N_hat")
        return u

    def twist_rate(self, f):
        """n_jᵀ(R w − J_Ωj q̇_j), n_j along the face normal."""
        n = self.R[:, AXIS[self.face(f)["normal"]]]
        return n @ (self.R @ self.s("object.w") - self.kin[f"JOmega_{f}"] @ self.s(f"{f}.qd"))

    def twist_rate_gradient(self, f):
        """∂τ_j/∂v: −nᵀJ_Ω on q̇_j, nᵀR on w, zero elsewhere."""
        m = self.model
        g = np.zeros(len(self.iv))
        n = self.R[:, AXIS[self.face(f)["normal"]]]
        nq0 = sum(m.dof[h] for h in m.fingers[:m.fingers.index(f)])
        g[nq0:nq0 + m.dof[f]] = -n @ self.kin[f"JOmega_{f}"]
        g[-3:] = n @ self.R
        return g

    def potential(self, x):
        """P + V_g: Σ k Δr³/3 (24) and −Σ_links m g·c − m_obj g·x, from the joint origins."""
        kin = self.model.kinematics(x, self.p)
        g = np.array(self.prm.block("model.gravity"))
        V = -self.prm.object.m * g @ self.s("object.x", x)
        for f in self.model.fingers:
            fp = self.prm.finger(f)
            V += fp.k * self.delta_r(f, x) ** 3 / 3
            pts = kin[f"points_{f}"]
            for k in range(3):
                V -= fp.m[k] * g @ (pts[:, k] + fp.lg[k] / fp.l[k] * (pts[:, k + 1] - pts[:, k]))
        return V


@pytest.fixture(scope="module", params=["three_finger", "two_finger"])
def points(request, model3, model2):
    model = model3 if request.param == "three_finger" else model2
    rng = np.random.default_rng(1234 if model.adaptive else 4321)
    return [Point(model, rng) for _ in range(N_STATES)]


def test_states_are_valid(points):
    for pt in points:
        for f in pt.model.fingers:
            assert 0 < pt.out(f"delta_r_{f}") < pt.prm.finger(f).r
            assert pt.out(f"delta_r_{f}") == pytest.approx(pt.delta_r(f, pt.x), rel=1e-12)


def test_angular_jacobian_of_the_fingertip(points):
    """J_Ωj: the world angular velocity of the last link, vee(Ṙ Rᵀ) by differences."""
    for pt in points:
        for f in pt.model.fingers:
            _, Jw, _ = pt.link_jacobians(f)
            close(pt.kin[f"JOmega_{f}"], Jw[2], FD_TOL, f"J_Omega {f}")


def test_inertia_matrix_from_links(points):
    """H_j = Σ m J_cᵀJ_c + J_ωᵀ R I Rᵀ J_ω with full, non-axisymmetric link inertias."""
    for pt in points:
        for f in pt.model.fingers:
            close(pt.kin[f"H_{f}"], pt.H_hand(f), FD_TOL, f"H {f}")


def test_controller_and_adaptive_law(points):
    """u_j of (34) (or the pair's) and, for three fingers, dN̂_j/dt of (33) with random N̂:
    (r_j f_d / 3Σr) Γ_Nj⁻¹ J_Ωj q̇_j, read from the compiled right-hand side."""
    for pt in points:
        xdot = pt.model.c_rhs(pt.x, pt.p)
        for f in pt.model.fingers:
            close(pt.terms[f"u_{f}"].ravel(), pt.u_hand(f), TOL, f"u {f}")
            if pt.model.adaptive:
                fp = pt.prm.finger(f)
                cj = fp.r * pt.prm.block("control.f_d") / (3 * sum(pt.prm.finger(g).r for g in pt.model.fingers))
                hand = cj * np.linalg.solve(np.array(fp.Gamma_N),
                                            pt.kin[f"JOmega_{f}"] @ pt.s(f"{f}.qd"))
                close(pt.s(f"{f}.N_hat", xdot), hand, TOL, f"N_hat_dot {f}")


def test_contact_force_twist_and_dissipation(points):
    """f_j = kΔr² + ξ_jΔṙ (21) with Δṙ by differences of (6); the dissipation
    Σ q̇ᵀCq̇ + ξ_jΔṙ² + 2η_j(nᵀ(Rw − J_Ω q̇))² (22), and the rate of ∫dissipation."""
    for pt in points:
        v = pt.x[pt.iv]
        D = 0.0
        for f in pt.model.fingers:
            fp = pt.prm.finger(f)
            dr = pt.delta_r(f, pt.x)
            drdot = pt.gradient(lambda x: pt.delta_r(f, x)) @ v
            xi, eta = fp.xi * pt.patch(f), fp.eta * pt.patch(f)
            f_hand = fp.k * dr ** 2 + xi * drdot
            assert pt.out(f"f_{f}") == pytest.approx(f_hand, rel=FD_TOL, abs=FD_TOL * fp.k * dr ** 2)
            qd = pt.s(f"{f}.qd")
            D += qd @ np.array(fp.C) @ qd + xi * drdot ** 2 + 2 * eta * pt.twist_rate(f) ** 2
        assert pt.out("dissipation") == pytest.approx(D, rel=FD_TOL)
        assert pt.model.c_rhs(pt.x, pt.p)[pt.model.state["dissipated"].offset] == \
            pytest.approx(D, rel=FD_TOL)


def test_energies(points):
    """K (23) with the hand-built H, P (24), V_g, φ, V_N, and E their sum."""
    for pt in points:
        m, o = pt.model, pt.prm.object
        K = 0.5 * o.m * pt.s("object.xd") @ pt.s("object.xd") + \
            0.5 * pt.s("object.w") @ np.array(o.I) @ pt.s("object.w")
        P = V_N = 0.0
        for f in m.fingers:
            fp = pt.prm.finger(f)
            qd = pt.s(f"{f}.qd")
            K += 0.5 * qd @ pt.H_hand(f) @ qd
            P += fp.k * pt.delta_r(f, pt.x) ** 3 / 3
            if m.adaptive:
                V_N += 0.5 * pt.s(f"{f}.N_hat") @ np.array(fp.Gamma_N) @ pt.s(f"{f}.N_hat")
        x0 = [pt.x0(f) for f in m.fingers]
        if m.adaptive:
            xM = sum(x0) / 3
            phi = pt.gain() / 2 * sum((a - xM) @ (a - xM) for a in x0)
        else:
            phi = pt.gain() / 2 * (x0[0] - x0[1]) @ (x0[0] - x0[1])
        Vg = pt.potential(pt.x) - P
        for name, hand in (("K", K), ("P", P), ("V_g", Vg), ("phi", phi), ("V_N", V_N)):
            assert pt.out(name) == pytest.approx(hand, rel=FD_TOL, abs=1e-15), name
        assert pt.out("E") == pytest.approx(K + P + Vg + phi + V_N, rel=FD_TOL)


def test_equations_of_motion(points):
    """M v̇ + Aᵀλ = F with every piece written here: M = blockdiag(H_j, m 1, I) from the
    hand-built H_j; F = u − bias − ∂(P + V_g)/∂v − damping, where the finger bias is
    Ḣq̇ − ½∂_q(q̇ᵀHq̇) (differences of the hand H), the object's is (0, w × I w) with the
    full I, the potential gradient is by differences along v (rotation: R → R·Rot(e_k, h),
    w in the object frame), and the damping is ξ_jΔṙ_j∇Δṙ_j + 2η_jτ_j∇τ_j (21), (22)."""
    for pt in points:
        m, o = pt.model, pt.prm.object
        v = pt.x[pt.iv]
        nq = sum(m.dof.values())
        bias = np.zeros(len(v))
        u = np.concatenate([pt.u_hand(f) for f in m.fingers] + [np.zeros(6)])
        off = 0
        for f in m.fingers:
            n = m.dof[f]
            qd = pt.s(f"{f}.qd")
            dH = []
            for k in range(off, off + n):
                plus, minus = pt.moved(k, H), pt.moved(k, -H)
                dH.append((pt.model.kinematics(plus, pt.p)[f"H_{f}"]
                           - pt.model.kinematics(minus, pt.p)[f"H_{f}"]) / (2 * H))
            Hdot = sum(d * qd[i] for i, d in enumerate(dH))
            bias[off:off + n] = Hdot @ qd - 0.5 * np.array([qd @ d @ qd for d in dH])
            off += n
        w = pt.s("object.w")
        bias[-3:] = np.cross(w, np.array(o.I) @ w)
        grad_V = pt.gradient(pt.potential)
        damping = np.zeros(len(v))
        for f in m.fingers:
            fp = pt.prm.finger(f)
            g_dr = pt.gradient(lambda x: pt.delta_r(f, x))
            damping += fp.xi * pt.patch(f) * (g_dr @ v) * g_dr
            damping += 2 * fp.eta * pt.patch(f) * pt.twist_rate(f) * pt.twist_rate_gradient(f)
        F = u - bias - grad_V - damping
        T = {k: pt.terms[k].ravel() for k in ("bias", "damping", "potential_force", "F")}
        close(T["bias"][-3:], bias[-3:], TOL, "object bias w × I w")
        close(T["bias"][:nq], bias[:nq], FD_TOL, "finger bias")
        close(T["damping"], damping, FD_TOL, "damping ξΔṙ∇Δṙ + 2ητ∇τ")
        close(T["potential_force"][nq + 3:], grad_V[nq + 3:], FD_TOL, "potential torque")
        close(pt.terms["F"].ravel()[nq:nq + 3], F[nq:nq + 3], FD_TOL, "F on x")
        close(pt.terms["F"].ravel()[nq + 3:], F[nq + 3:], FD_TOL, "F on w")
        off = 0
        for f in m.fingers:
            sl = slice(off, off + m.dof[f])
            close(pt.terms["F"].ravel()[sl], F[sl], FD_TOL, f"F on q_{f}")
            off += m.dof[f]
        M = block_diag(*[pt.H_hand(f) for f in m.fingers], o.m * np.eye(3), np.array(o.I))
        lhs = M @ pt.terms["vdot"].ravel() + pt.kin["A"].T @ pt.terms["lambda"].ravel()
        close(lhs, F, FD_TOL, "M vdot + A^T lambda")
