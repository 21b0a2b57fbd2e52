"""The settled sphere grasp's spectrum (docs/model.md §16, "The sphere's equilibrium
manifold"): the zero eigenvalues against the manifold's count, the sphere's free turns once
the contact coordinates follow the configuration, the one extra direction (fingertips that
translate without turning while the sphere rolls between them), and the slow mode that keeps
|v| on its plateau (a weak negative stiffness against the joint dampers)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from tripfinger.analysis import equilibrium as eqm
from tripfinger.analysis import stability as st
from tripfinger.analysis.jacobians import derivatives
from tripfinger.analysis.linearize import tangent
from tripfinger.config import params as tp
from tripfinger.config.state import mass_matrix, velocity_indices
from tripfinger.run.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
T_END = 8.0          # settled (|v| below 1e-3 from 2.05 s) and on the plateau from about 5 s
# |λ| of a zero that rounding moves: at Newton's equilibrium (max |v̇| ~ 5e-11) the 17 exact
# zeros measure ≤ 2e-9 s⁻¹ and the slow mode 3.6e-5 s⁻¹; 1e-6 is a decade and more from both
ROUNDING_ZERO = 1e-6


@pytest.fixture(scope="module")
def sphere():
    P = tp.from_dict(tomllib.loads((ROOT / "examples/objects/sphere.toml").read_text()))
    res = simulate(P, t_end=T_END)
    model, p = res.model, res.p
    deriv = derivatives(str(model.dir))
    eq = eqm.find(model, deriv, res.x[-1], p)
    assert eq.converged, eq.history
    lin = st.linearise(model, res.x[-1], p, deriv)
    at_eq = st.linearise(model, eq.x, p, deriv)
    return res, deriv, eq, lin, at_eq


def static_block(lin) -> np.ndarray:
    tan = lin.tangent
    return lin.J[tan.blocks["velocity"]][:, tan.static]


def test_zero_eigenvalues_against_the_manifold(sphere):
    """28 unknowns at v = 0 (13 joint angles, 6 of the pose, 9 of N̂) and 13 static equations
    (19 velocities less 6 rolling rows): a box has rank 13, a manifold of 15. The sphere loses
    one rank (the extra direction, next tests): 16, and one Jordan partner (the creep, as on
    the box) makes 17 exact zeros at the equilibrium. The √eps·ρ(J) count also takes the
    slow mode (|λ| ≈ 3.6e-5 s⁻¹ < 1.1e-4 s⁻¹) for a zero: 18 there, and 18 predicted because
    the partner test at the same √eps level takes it for a partner too."""
    res, _, _, lin, at_eq = sphere
    model = res.model
    n_q = sum(model.state[f"{f}.q"].size for f in model.fingers)
    unknowns = n_q + 6 + 3 * len(model.fingers)
    equations = len(velocity_indices(model)) - 2 * len(model.fingers)
    d = st.zero_count(lin, at_eq)
    manifold = d["n_zero_predicted_terms"]["equilibrium_manifold"]
    assert (manifold["unknowns"], manifold["static_rank"]) == (unknowns, equations - 1)
    assert manifold["value"] == unknowns - equations + 1 == 16
    kept, dropped = manifold["singular_values_at_gap"]
    assert kept > 1e3 * manifold["rank_threshold"] > 1e3 * dropped
    lam = at_eq.modes.eigenvalues
    exact = np.abs(lam) < ROUNDING_ZERO
    assert exact.sum() == manifold["value"] + 1 == 17
    slow = lam[~exact & (np.abs(lam) < d["zero_tolerance"])]
    assert slow.size == 1 and abs(slow[0].imag) == 0.0 and slow[0].real > 0
    assert d["n_zero"] == d["n_zero_predicted"] == 18


def test_the_sphere_turns_freely_once_the_contacts_follow(sphere):
    """Turning the sphere about its centre moves nothing that does work: with σ following the
    configuration (δσ = −G⁻¹ ∂g/∂c δc) the static equations' θ-columns vanish to rounding
    (relative to ‖K‖: measured 1e-17). Holding σ instead glues each contact to the turning
    surface: the columns are then of the order of the fingertip stiffness (measured 1e-3 of
    ‖K‖), which is what made the earlier count wrong."""
    res, deriv, eq, _, at_eq = sphere
    model, p = res.model, res.p
    theta = slice(at_eq.tangent.blocks["object"].start + 3, at_eq.tangent.blocks["object"].stop)
    K = static_block(at_eq)
    cols = at_eq.tangent.static
    th = [k for k, c in enumerate(cols) if theta.start <= c < theta.stop]
    assert np.linalg.norm(K[:, th]) < 1e-13 * np.linalg.norm(K, 2)
    held = tangent(model, eq.x, model.kinematics(eq.x, p)["A"])
    K_held = (held.P @ deriv.jac_x(eq.x, p) @ held.T)[held.blocks["velocity"]][:, held.static]
    assert np.linalg.norm(K_held[:, th]) > 1e-5 * np.linalg.norm(K_held, 2)


def test_the_extra_direction_turns_no_fingertip(sphere):
    """The static equations' one dependency y (yᵀK = 0) is the power of the generalized forces
    along one admissible velocity u = N_A (N_Aᵀ M N_A)⁻¹ y. Its N̂ columns are −(r f_d/3Σr)
    J_Ωᵀ, so u must turn no fingertip: Ω_j(u) = J_Ωj q̇_j = 0 for every finger, while the tips
    translate and the sphere rolls between them (|w| of the order of |q̇|). Checked on the
    generated kinematics, which the rank computation never reads."""
    res, _, eq, _, at_eq = sphere
    model, p = res.model, res.p
    U, s, _ = np.linalg.svd(static_block(at_eq))
    tan = at_eq.tangent
    iv = velocity_indices(model)
    NA = tan.T[iv][:, tan.blocks["velocity"]]
    kin = model.kinematics(eq.x, p)
    M = mass_matrix(model, kin, res.params)
    u = NA @ np.linalg.solve(NA.T @ M @ NA, U[:, -1])
    u /= np.linalg.norm(u)
    off = 0
    for f in model.fingers:
        n = model.state[f"{f}.q"].size
        qd = u[off:off + n]
        off += n
        Omega = kin[f"JOmega_{f}"] @ qd
        # rounding of J_Ω q̇ is ~1e-15 |q̇| (measured ≤ 1.3e-14); the tips move ~13 mm/rad
        assert np.linalg.norm(Omega) < 1e-9 * np.linalg.norm(qd)
        assert np.linalg.norm(kin[f"J0_{f}"] @ qd) > 1e-3 * np.linalg.norm(qd)
    w = u[off + 3:off + 6]
    assert np.linalg.norm(w) > 0.1


def test_the_plateau_is_a_slow_mode_of_the_joint_dampers(sphere):
    """|v| stays near 4.5e-5 because the state sits on a slow real mode: λ = +3.6e-5 s⁻¹ at the
    equilibrium, a weak negative stiffness k against the joint damping C (λ ≈ −k/c for an
    overdamped mode far slower than every other). Doubling or halving every C_j (the
    equilibrium does not depend on C) halves or doubles it: measured within 1.4 %, 5 %
    allowed for the mode's coupling to the N̂ dynamics and the inertia (λ² terms, ~1e-9
    relative). Along the run ln|v| rises (6–8 s), slower than the tolerance 1e-4 s⁻¹."""
    res, deriv, eq, _, at_eq = sphere
    model, p = res.model, res.p

    def slow_rate(scale: float) -> float:
        pp = p.copy()
        for f in model.fingers:
            d = model.parameters[f"{f}.C"]
            pp[d["offset"]:d["offset"] + d["size"]] *= scale
        lin = st.linearise(model, eq.x, pp, deriv)
        lam = lin.modes.eigenvalues
        pick = lam[(np.abs(lam) > ROUNDING_ZERO) & (np.abs(lam) < 1e-3)]
        assert pick.size == 1
        return float(pick[0].real)

    base = slow_rate(1.0)
    assert 1e-5 < base < 1e-4
    assert slow_rate(2.0) == pytest.approx(base / 2, rel=0.05)
    assert slow_rate(0.5) == pytest.approx(base * 2, rel=0.05)
    m = res.t >= T_END - 2.0
    slope = np.polyfit(res.t[m], np.log(res.speed[m]), 1)[0]
    assert 0 < slope < 1e-4


def test_docs_counts_are_this_analysis(sphere):
    """docs/model.md §16's counts (docs/numbers/surface_stability.json, the 20 s run) are the
    ones this analysis finds at 8 s: integers, so equal (between the two the plateau state
    moves by ~5e-4 rad, |v| ≈ 4.5e-5 for 12 s, far from any change of rank)."""
    import json
    stored = json.loads((ROOT / "docs/numbers/surface_stability.json").read_text())["numbers"]
    _, _, _, lin, at_eq = sphere
    d = st.zero_count(lin, at_eq)
    man = d["n_zero_predicted_terms"]["equilibrium_manifold"]
    exact = int((np.abs(at_eq.modes.eigenvalues) < ROUNDING_ZERO).sum())
    assert (stored["n_zero"], stored["n_zero_predicted"], stored["manifold"],
            stored["static_rank"], stored["unknowns"], stored["n_exact_zero"],
            stored["partners"]) == \
        (d["n_zero"], d["n_zero_predicted"], man["value"], man["static_rank"],
         man["unknowns"], exact, d["n_zero_predicted_terms"]["jordan_partners"]["value"])
