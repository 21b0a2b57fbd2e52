"""Grasp analysis of one sample of a run: everything `analysis.json` holds for one time.

Combines the grasp matrix and the internal-force split (grasp.py), force closure and the
Ferrari–Canny quality (closure.py) and the stiffness (stiffness.py) at the state, with the
run's own contact forces. The contact model is the point contact with friction (PCWF): the
normal spring (21) and the two rolling multipliers carry force; the model's twist term (22)
is a damper, zero at rest, so it contributes no static torsional friction (docs/README-analysis.md).

μ: `choose_mu` — the caller's value, else the run's own `contact.mu_static` parameter if its
model has one, else DEFAULT_MU (said so in the record).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from . import closure, grasp as gr, stiffness as st
from ..compiled.model import Model
from ..config.params import flatten

DEFAULT_MU = 0.5   # a rubber-like fingertip on a box; stated in analysis.json when used
UP = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])   # a wrench along +Z: holding against gravity


def choose_mu(params, given: float | None) -> tuple[float, str]:
    """μ and where it came from: --mu, the run's contact.mu_static, or the default."""
    if given is not None:
        return float(given), "--mu"
    own = flatten(params.to_dict()).get("contact.mu_static")
    if own is not None:
        return float(own), "the run's contact.mu_static"
    return DEFAULT_MU, (f"default μ = {DEFAULT_MU:g} (the run has no contact.mu_static; "
                        "--mu sets one)")


def per_contact(G: np.ndarray, n: int) -> list[np.ndarray]:
    """G's PCWF columns split per contact (6 × 3 each)."""
    return [G[:, 3 * j:3 * j + 3] for j in range(n)]


def torque_scale(g: gr.Grasp) -> float:
    """ρ: the largest distance from the object's centre to a contact centre."""
    return float(np.max(np.linalg.norm(g.points - g.centre, axis=1)))


def quality(g: gr.Grasp, mu: float, rho: float, edges: int) -> dict[str, Any]:
    """Force closure, μ_min, ε_L1, ε_L∞ and the largest +Z force per unit normal force."""
    Gs = per_contact(g.G, g.n_contacts)
    closed = closure.force_closed(Gs, mu, rho, edges)
    mu_lo = closure.mu_min(Gs, rho, edges)
    return {"force_closure": closed,
            "mu_min_closure": mu_lo,
            "mu_min_closure_exact_cone_bracket": None if mu_lo is None else
            [mu_lo * float(np.cos(np.pi / edges)), mu_lo],
            "epsilon_L1": closure.epsilon_L1(Gs, mu, rho, edges) if closed else 0.0,
            "epsilon_Linf": closure.epsilon_Linf(Gs, mu, rho, edges) if closed else 0.0,
            "up_force_per_unit_normal": closure.largest_along(Gs, mu, UP, edges)}


def forces(model: Model, g: gr.Grasp, y: np.ndarray, params) -> dict[str, Any]:
    """The run's contact forces split into balancing and internal parts, and the check that
    G c (+ the twist moments) reproduces the run's own net contact wrench."""
    c = gr.contact_forces(model, y)
    sp_ = gr.split(g.G, c)
    w_run = gr.run_wrench(model, g, y, params)
    w_G = g.G @ c + g.G_twist @ g.twist
    normal = c[0::3]
    tangential = np.hypot(c[1::3], c[2::3])
    need = np.divide(tangential, normal, out=np.full_like(normal, np.inf), where=normal > 0)
    return {"contact_force": c, "mu_needed": float(need.max()),
            "mu_needed_finger": model.fingers[int(np.argmax(need))], "balancing_force": sp_.balancing,
            "internal_force": sp_.internal, "internal_basis": sp_.null_basis,
            "internal_norm": float(np.linalg.norm(sp_.internal)),
            "balancing_norm": float(np.linalg.norm(sp_.balancing)),
            "grasping_force": float(normal.sum()),
            "G_internal_residual": float(np.linalg.norm(g.G @ sp_.internal)),
            "net_wrench_run": w_run, "net_wrench_from_G": w_G,
            "net_wrench_mismatch": float(np.linalg.norm(w_G - w_run))}


def analyse_sample(model: Model, x: np.ndarray, p: np.ndarray, y: np.ndarray, params,
                   mu: float, edges: int = closure.DEFAULT_EDGES,
                   with_stiffness: bool = True) -> dict[str, Any]:
    """All of one time's analysis (arrays as NumPy; results.dumps writes them as lists)."""
    g = gr.grasp_at(model, x, p)
    rho = torque_scale(g)
    out: dict[str, Any] = {
        "grasp_matrix": g.G, "hand_jacobian": g.J_h,
        "twist_columns": g.G_twist,
        "rank": {"grasp_matrix": gr.numerical_rank(g.G),
                 "hand_jacobian": gr.numerical_rank(g.J_h),
                 "grasp_matrix_with_twist": gr.numerical_rank(np.hstack([g.G, g.G_twist]))},
        "contact_points": g.points, "contact_frames": g.frames, "torque_scale": rho}
    out["internal_dim"] = g.G.shape[1] - out["rank"]["grasp_matrix"]
    out.update(forces(model, g, y, params))
    out.update(quality(g, mu, rho, edges))
    f_cap = float(out["contact_force"][0::3].max())
    out["up_force_resisted_N"] = out["up_force_per_unit_normal"] * f_cap
    if with_stiffness:
        parts = st.stiffness_parts(model, x, p, y, params)
        out["contact_stiffness"] = parts["k_n"]
        out["joint_stiffness"] = 0.5 * (parts["K_q"] + parts["K_q"].T)
        out.update({k: v for k, v in st.object_stiffness(parts, rho).items()
                    if k != "soft_basis"})
        out["manifold_comparison"] = st.manifold_comparison(
            model, x, p, g.R, rho, out["object_stiffness_eigenvectors"])
    return out


__all__ = ["DEFAULT_MU", "analyse_sample", "choose_mu", "per_contact", "quality",
           "torque_scale"]
