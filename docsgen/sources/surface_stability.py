"""The settled sphere grasp's spectrum (docs/model.md §16, "The sphere's equilibrium
manifold"): examples/objects/sphere.toml for 20 s, `tripfinger stability` at its end, the
same linearisation with the contact coordinates held (the earlier, wrong, tangent space), the
slow mode's dependence on the joint damping, and what the plateau of |v| consists of."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from tripfinger.analysis import equilibrium as eqm
from tripfinger.analysis import stability as st
from tripfinger.analysis.jacobians import derivatives
from tripfinger.analysis.linearize import modes, tangent
from tripfinger.config import params as tp
from tripfinger.run.simulate import simulate

from ..output import Output
from docsgen import tolerance as tol

ROOT = Path(__file__).resolve().parents[2]
T_END = 20.0
ROUNDING_ZERO = 1e-6   # s⁻¹, between the exact zeros (≤ 2e-9) and the slow mode (3.6e-5)
COMMAND = ("tripfinger simulate --config examples/objects/sphere.toml --t-end 20 --out R && "
           "tripfinger stability R; the same for ellipsoid.toml and superellipsoid.toml at 10 s")



# How far a re-run may move each number (docs/numbers/surface_stability.json; no freshness test re-runs
# this source today, so this is the rule `make docs` output is held to when one does).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "runs at rtol 1e-8: another machine's rounding grows to 100·rtol"))
def static_block(tan, J: np.ndarray) -> np.ndarray:
    return J[tan.blocks["velocity"]][:, tan.static]


def theta_columns(tan) -> list[int]:
    obj = tan.blocks["object"]
    return [k for k, c in enumerate(tan.static) if obj.start + 3 <= c < obj.stop]


def held(model, deriv, x, p):
    """The reduced Jacobian with σ held (no δσ in the tangent basis)."""
    tan = tangent(model, x, model.kinematics(x, p)["A"])
    return tan, tan.P @ deriv.jac_x(x, p) @ tan.T


def slow_rate(model, deriv, x, p, scale: float) -> float:
    pp = p.copy()
    for f in model.fingers:
        d = model.parameters[f"{f}.C"]
        pp[d["offset"]:d["offset"] + d["size"]] *= scale
    lam = st.linearise(model, x, pp, deriv).modes.eigenvalues
    pick = lam[(np.abs(lam) > ROUNDING_ZERO) & (np.abs(lam) < 1e-3)]
    return float(pick[0].real)


def plateau(out: Output, res) -> None:
    """|v| along the plateau, its slope, and what moves at the end (world frame)."""
    t, v = res.t, res.speed
    for T in (5, 20):
        out.set(f"speed_{T}s", float(v[np.argmin(np.abs(t - T))]))
    m = t >= 8.0
    out.set("ln_speed_slope", float(np.polyfit(t[m], np.log(v[m]), 1)[0]))
    model, x, p = res.model, res.x[-1], res.p
    kin = model.kinematics(x, p)
    w = kin["R"] @ x[model.state["object.w"].slice]
    out.set("w_x_urad", float(w[0] * 1e6))
    out.set("w_share_pct", float(100 * abs(w[0]) / np.linalg.norm(w)))
    out.set("xd_z_um", float(x[model.state["object.xd"].slice][2] * 1e6))
    omega = 0.0
    for f in model.fingers:
        qd = x[model.state[f"{f}.qd"].slice]
        out.set(f"tip_z_um_{f}", float((kin[f"J0_{f}"] @ qd)[2] * 1e6))
        omega = max(omega, float(np.linalg.norm(kin[f"JOmega_{f}"] @ qd)))
    out.set("omega_max_urad", omega * 1e6)
    phi = np.ravel(res.output("phi"))
    k8 = int(np.argmin(np.abs(t - 8.0)))
    out.set("phi_rate", float(phi[-1] - phi[k8]) / (t[-1] - t[k8]))
    out.set("dissipation", float(np.mean(np.ravel(res.output("dissipation"))[m])))


def others(out: Output) -> None:
    """The ellipsoid (axisymmetric about its Z: one free turn) and the superellipsoid (none)
    after 10 s: their counts, for comparison with the sphere's three free turns."""
    for name in ("ellipsoid", "superellipsoid"):
        P = tp.from_dict(tomllib.loads((ROOT / "examples/objects" / f"{name}.toml").read_text()))
        res = simulate(P, t_end=10.0)
        d = st.analyse(res.model, res.x[-1], res.p)
        man = d["n_zero_predicted_terms"]["equilibrium_manifold"]
        out.set(f"{name}_n_zero", d["n_zero"])
        out.set(f"{name}_n_zero_predicted", d["n_zero_predicted"])
        out.set(f"{name}_manifold", man["value"])
        out.set(f"{name}_static_rank", man["static_rank"])
        out.set(f"{name}_sv_kept", man["singular_values_at_gap"][0])


def produce(out: Output) -> None:
    others(out)
    P = tp.from_dict(tomllib.loads((ROOT / "examples/objects/sphere.toml").read_text()))
    res = simulate(P, t_end=T_END)
    model, p, x = res.model, res.p, res.x[-1]
    deriv = derivatives(str(model.dir))
    d = st.analyse(model, x, p)
    man = d["n_zero_predicted_terms"]["equilibrium_manifold"]
    out.update({"n_eigenvalues": len(d["eigenvalues"]), "n_zero": d["n_zero"],
                "n_zero_predicted": d["n_zero_predicted"], "zero_tolerance": d["zero_tolerance"],
                "manifold": man["value"], "unknowns": man["unknowns"],
                "static_rank": man["static_rank"], "sv_kept": man["singular_values_at_gap"][0],
                "sv_dropped": man["singular_values_at_gap"][1],
                "rank_threshold": man["rank_threshold"],
                "partners": d["n_zero_predicted_terms"]["jordan_partners"]["value"],
                "eq_distance_joints": d["equilibrium"]["distance"]["joints_rad"]})
    eq = eqm.find(model, deriv, x, p)
    at_eq = st.linearise(model, eq.x, p, deriv)
    lam = at_eq.modes.eigenvalues
    exact = np.abs(lam) < ROUNDING_ZERO
    out.set("n_exact_zero", int(exact.sum()))
    out.set("exact_zero_largest", float(np.abs(lam[exact]).max()))
    base = slow_rate(model, deriv, eq.x, p, 1.0)
    out.set("slow_rate", base)
    out.set("slow_rate_C2_ratio", slow_rate(model, deriv, eq.x, p, 2.0) / base)
    out.set("slow_rate_Chalf_ratio", slow_rate(model, deriv, eq.x, p, 0.5) / base)
    K = static_block(at_eq.tangent, at_eq.J)
    out.set("theta_columns_rel", float(np.linalg.norm(K[:, theta_columns(at_eq.tangent)])
                                      / np.linalg.norm(K, 2)))
    tan_h, J_h = held(model, deriv, eq.x, p)
    K_h = static_block(tan_h, J_h)
    out.set("held_theta_columns_rel", float(np.linalg.norm(K_h[:, theta_columns(tan_h)])
                                           / np.linalg.norm(K_h, 2)))
    tan_s, J_s = held(model, deriv, x, p)
    lam_h = modes(J_s).eigenvalues
    tol_h = float(np.sqrt(np.finfo(float).eps) * np.abs(lam_h).max())
    real_slow = np.sort(-lam_h[(np.abs(lam_h) > tol_h) & (np.abs(lam_h) < 10.0)].real)
    out.set("held_n_zero", int((np.abs(lam_h) < tol_h).sum()))
    out.set("held_slow_1", float(real_slow[0]))
    out.set("held_slow_2", float(real_slow[1]))
    plateau(out, res)
