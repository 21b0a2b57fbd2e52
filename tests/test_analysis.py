"""Grasp analysis (tripfinger.analysis.grasp, closure, stiffness, analyze_command) against independent
formulas: the antipodal theorem, a closed-form ε, frictionless grasps, rigid-body moments,
the run's own net wrench and penetration rate."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tripfinger.analysis import closure, grasp as gr
from tripfinger.storage import results
from tripfinger.analysis.report import analyse_sample, choose_mu, per_contact
from tripfinger.commands.cli import main
from tripfinger.config.params import pack


def planar_contact(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """G_j of a planar contact at p with inward unit normal n: columns (force; torque) of a
    unit normal and a unit tangential force (t = n turned by +90°)."""
    t = np.array([-n[1], n[0]])
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]  # noqa: E731
    return np.array([[n[0], t[0]], [n[1], t[1]], [cross(p, n), cross(p, t)]])


def spatial_contact(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """G_j (6 × 3) of a point contact with friction at p, inward normal n."""
    a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    F = np.column_stack([n, a, np.cross(n, a)])
    return np.vstack([F, np.cross(p, F.T).T])


def unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


# --- known answers ------------------------------------------------------------------------

def test_antipodal_pair_closed_iff_the_line_lies_in_both_cones():
    """Nguyen (1988): two planar frictional contacts are force-closed exactly when the segment
    between them lies strictly inside both friction cones (half-angle atan μ)."""
    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for _ in range(200):
        p1, p2 = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        d = (p2 - p1) / np.linalg.norm(p2 - p1)
        n1 = unit(np.arctan2(d[1], d[0]) + rng.uniform(-0.8, 0.8))
        n2 = unit(np.arctan2(-d[1], -d[0]) + rng.uniform(-0.8, 0.8))
        mu = rng.uniform(0.1, 1.0)
        a1, a2 = np.arccos(np.clip(d @ n1, -1, 1)), np.arccos(np.clip(-d @ n2, -1, 1))
        half = np.arctan(mu)
        if min(abs(a1 - half), abs(a2 - half)) < 1e-3:
            continue  # on a cone's boundary the strict answer is decided by rounding
        expected = bool(a1 < half and a2 < half)
        Gs = [planar_contact(p1, n1), planar_contact(p2, n2)]
        assert closure.force_closed(Gs, mu, 1.0) == expected
        seen[expected] += 1
    assert min(seen.values()) > 20   # both answers occur


def disc_grasp(mu_radius: float = 0.03) -> list[np.ndarray]:
    a = mu_radius
    return [planar_contact(a * unit(2 * np.pi * k / 3), -unit(2 * np.pi * k / 3))
            for k in range(3)]


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0, 1.5])
def test_symmetric_three_contacts_on_a_disc_have_the_closed_form_epsilon(mu):
    """Three contacts 120° apart on a disc of radius a, torque scale ρ = a. The primitive
    wrenches are (n_k ± μ t_k, ∓μ): two triangles in the planes τ = ∓μ, rotated by ±atan μ.
    Their hull's facets: the two triangles (distance μ) and the side facets through an edge of
    one and a vertex of the other, whose distance (derived by hand from the three points
    (n_0 + μ t_0, −μ), (n_1 + μ t_1, −μ), (n_1 − μ t_1, μ)) is
        (1 + √3 μ) / √(7 − 2√3 μ + 5 μ²),
    so ε_L1 = min(μ, that). L1 ⊆ L∞ ⊆ 3·L1 bounds ε_L∞."""
    Gs = disc_grasp()
    expected = min(mu, (1 + np.sqrt(3) * mu) / np.sqrt(7 - 2 * np.sqrt(3) * mu + 5 * mu**2))
    eps1 = closure.epsilon_L1(Gs, mu, 0.03)
    assert eps1 == pytest.approx(expected, rel=1e-9)   # Qhull's facet planes: rounding only
    epsinf = closure.epsilon_Linf(Gs, mu, 0.03)
    assert eps1 - 1e-12 <= epsinf <= 3 * eps1 + 1e-12
    assert closure.force_closed(Gs, mu, 0.03)


def test_disc_grasp_closes_for_any_positive_mu_and_not_without_friction():
    Gs = disc_grasp()
    assert closure.mu_min(Gs, 0.03) == 0.0   # infimum: closed at every μ > 0
    assert not closure.force_closed(Gs, 0.0, 0.03)
    assert closure.epsilon_L1(Gs, 0.0, 0.03) == 0.0


def test_three_frictionless_contacts_are_never_force_closed():
    """Without friction n contacts give n wrenches; positively spanning R^d needs d + 1
    (planar: 4, spatial: 7), so 3 frictionless contacts never close, whatever the geometry;
    with friction the same contacts often do (the test can fail)."""
    rng = np.random.default_rng(3)
    closed_with_friction = 0
    for _ in range(50):
        dirs = rng.normal(size=(3, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        Gs = [spatial_contact(0.02 * d, -d) for d in dirs]
        assert not closure.force_closed(Gs, 0.0, 0.02)
        assert closure.epsilon_L1(Gs, 0.0, 0.02) == 0.0
        closed_with_friction += closure.force_closed(Gs, 1.0, 0.02)
        planar = [planar_contact(d[:2], -d[:2] / np.linalg.norm(d[:2])) for d in dirs]
        assert not closure.force_closed(planar, 0.0, 1.0)
    assert closed_with_friction > 5


def test_largest_upward_force_of_two_horizontal_contacts():
    """Two opposed horizontal contacts (normals ±X) each with normal force ≤ 1 hold at most
    2μ upwards (each cone gives μ along Z); the 8-edge cone has an edge along Z, so exactly."""
    Gs = [spatial_contact(np.array([0.01, 0, 0]), np.array([-1.0, 0, 0])),
          spatial_contact(np.array([-0.01, 0, 0]), np.array([1.0, 0, 0]))]
    up = np.array([0, 0, 1.0, 0, 0, 0])
    assert closure.largest_along(Gs, 0.4, up) == pytest.approx(0.8, rel=1e-9)
    # two point contacts cannot resist a torque about the line through them
    assert not closure.force_closed(Gs, 10.0, 0.01)


# --- the model's grasp matrix ---------------------------------------------------------------

@pytest.fixture(scope="module")
def t1(table1_run):
    res = table1_run
    return res, res.model, pack(res.params, res.model.manifest)


def test_grasp_matrix_moments_are_rigid_body_moments(t1):
    """Every column's torque is (p_j − x) × its force, p_j the contact centre (derived
    independently of the velocity rows), and the force columns are the contact frame."""
    res, m, p = t1
    for k in (0, 50, len(res.t) - 1):
        g = gr.grasp_at(m, res.x[k], p)
        for j in range(g.n_contacts):
            cols = g.G[:, 3 * j:3 * j + 3]
            assert np.allclose(cols[:3], g.frames[j], atol=1e-14)
            assert np.allclose(cols[3:], np.cross(g.points[j] - g.centre, cols[:3].T).T,
                               atol=1e-15)   # moment arms ~2e-2 m, entries O(1): rounding


def test_hand_jacobian_gives_the_penetration_rate(t1):
    """J_n q̇ − G_nᵀ (ẋ, R w) is Δṙ_j: compared with the derivative of the generated Δr_j
    output along the flow, (Δr(x + h ẋ) − Δr(x − h ẋ)) / 2h with ẋ from the compiled rhs
    (h = 1e-7 s: O(h²) truncation and eps·Δr/h rounding both ≪ 1e-6 of the rate)."""
    res, m, p = t1
    h = 1e-7
    for k in (20, 40, 400):
        x = res.x[k]
        g = gr.grasp_at(m, x, p)
        qd = np.concatenate([x[m.state[f"{f}.qd"].slice] for f in m.fingers])
        u = np.concatenate([x[m.state["object.xd"].slice], g.R @ x[m.state["object.w"].slice]])
        rate = (g.J_h @ qd - g.G.T @ u)[0::3]
        xdot = m.c_rhs(x, p)
        for j, f in enumerate(m.fingers):
            s = m.outputs[f"delta_r_{f}"].slice
            fd = (m.outputs_of(x + h * xdot, p)[s][0] - m.outputs_of(x - h * xdot, p)[s][0]) / (2 * h)
            assert rate[j] == pytest.approx(fd, rel=1e-6, abs=1e-12)
        assert np.max(np.abs(rate)) > 1e-4   # the grasp is moving at these samples


def test_internal_split_and_the_runs_net_wrench(t1):
    """G·internal = 0 to rounding; G c (+ the twist moments) equals the run's own net contact
    wrench (object_force, object_torque of the generated outputs) while the grasp is still
    moving (t = 0.05 s) and at rest (10 s)."""
    res, m, p = t1
    for k in (50, len(res.t) - 1):
        d = analyse_sample(m, res.x[k], p, res.y[k], res.params, 0.5, with_stiffness=False)
        c = d["contact_force"]
        assert np.linalg.norm(d["grasp_matrix"] @ d["internal_force"]) < 1e-14 * np.linalg.norm(c)
        assert np.allclose(d["balancing_force"] + d["internal_force"], c, atol=1e-15)
        w = d["net_wrench_run"]
        scale = np.linalg.norm(c)   # the wrench is a sum of O(|c|) terms that cancel
        assert np.allclose(d["net_wrench_from_G"], w, atol=1e-12 * scale)
        assert np.allclose(d["grasp_matrix"] @ d["balancing_force"] + d["twist_columns"]
                           @ gr.grasp_at(m, res.x[k], p).twist, w, atol=1e-12 * scale)
    early = analyse_sample(m, res.x[50], p, res.y[50], res.params, 0.5, with_stiffness=False)
    assert np.linalg.norm(early["net_wrench_run"]) > 1e-6   # moving: not a trivial 0 = 0


@pytest.mark.parametrize("model", ["three_finger_polyhedron", "two_finger"])
def test_other_models_grasp_matrix_and_net_wrench(model):
    """The polyhedral and the two-finger model through the same generated rows: moments are
    (p_j − x) × force, and G c reproduces the run's net contact wrench while moving."""
    from tripfinger.config.params import from_dict
    from tripfinger.run.simulate import simulate
    res = simulate(from_dict(None, {"model.name": model, "t_end": 0.05}))
    m, p = res.model, pack(res.params, res.model.manifest)
    k = len(res.t) - 1
    g = gr.grasp_at(m, res.x[k], p)
    for j in range(g.n_contacts):
        cols = g.G[:, 3 * j:3 * j + 3]
        assert np.allclose(cols[3:], np.cross(g.points[j] - g.centre, cols[:3].T).T, atol=1e-15)
    d = analyse_sample(m, res.x[k], p, res.y[k], res.params, 0.5, with_stiffness=False)
    assert np.allclose(d["net_wrench_from_G"], d["net_wrench_run"],
                       atol=1e-12 * np.linalg.norm(d["contact_force"]))
    assert d["rank"]["grasp_matrix"] == (6 if len(m.fingers) == 3 else 5)
    assert d["force_closure"] == (len(m.fingers) == 3)


def test_table1_grasp_at_rest_is_force_closed_and_all_internal(t1):
    res, m, p = t1
    k = len(res.t) - 1
    d = analyse_sample(m, res.x[k], p, res.y[k], res.params, 0.5)
    assert d["rank"]["grasp_matrix"] == 6 and d["internal_dim"] == 3
    assert d["balancing_norm"] < 1e-6 * d["internal_norm"]   # at rest: nothing to balance
    assert d["force_closure"]
    assert 0 < d["mu_min_closure"] < 0.5
    # closure is monotone in μ: just above μ_min closed, below it not
    Gs, rho = per_contact(d["grasp_matrix"], 3), d["torque_scale"]
    assert closure.force_closed(Gs, d["mu_min_closure"] * 1.01, rho)
    assert not closure.force_closed(Gs, d["mu_min_closure"] * 0.99, rho)
    assert 0 < d["epsilon_L1"] <= d["epsilon_Linf"] <= 3 * d["epsilon_L1"]
    # the friction the run's own forces need: the generated mu_<finger> outputs (§12)
    need = {f: res.output(f"mu_{f}")[k] for f in m.fingers}
    assert d["mu_needed"] == pytest.approx(max(need.values()), rel=1e-12)
    assert d["mu_needed_finger"] == max(need, key=need.get)
    # the fingertip springs' slope 2kΔr (21)
    for j, f in enumerate(m.fingers):
        assert d["contact_stiffness"][j] == pytest.approx(
            2 * 3e5 * res.output(f"delta_r_{f}")[k], rel=1e-12)


def test_choose_mu(table1):
    assert choose_mu(table1, 0.3) == (0.3, "--mu")
    mu, why = choose_mu(table1, None)
    assert mu == 0.5 and why.startswith("default")


# --- the command -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("analyze") / "run"
    assert main(["-q", "simulate", "--t-end", "0.3", "--out", str(folder)]) == 0
    return folder


KEYS = ("grasp_matrix", "hand_jacobian", "rank", "internal_dim", "internal_force",
        "balancing_force", "force_closure", "mu_min_closure", "epsilon_L1", "epsilon_Linf",
        "object_stiffness")


def test_analyze_writes_analysis_json_into_the_folder(short_folder, capsys):
    assert main(["analyze", str(short_folder), "--mu", "0.8"]) == 0
    d = json.loads((short_folder / "analysis.json").read_text())
    assert d["mu"] == 0.8 and d["mu_source"] == "--mu"
    s = d["samples"][0]
    assert all(k in s for k in KEYS)
    assert np.asarray(s["grasp_matrix"]).shape == (6, 9)
    assert np.asarray(s["hand_jacobian"]).shape == (9, 13)
    summary = json.loads((short_folder / "summary.json").read_text())
    assert "analysis.json" in summary["files"] and "analysis.png" in summary["files"]
    assert main(["-q", "analyze", str(short_folder), "--every", "0.1"]) == 0
    d = json.loads((short_folder / "analysis.json").read_text())
    assert [s["time"] for s in d["samples"]] == pytest.approx([0.0, 0.1, 0.2, 0.3])


@pytest.mark.parametrize("args, words", [
    (["--mu", "-1"], "--mu"), (["--time", "5"], "--time"), (["--every", "0"], "--every"),
    (["--edges", "2"], "edges")])
def test_analyze_bad_input_is_one_line_exit_2(short_folder, capsys, args, words):
    assert main(["analyze", str(short_folder), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err and "Traceback" not in err


def test_analyze_missing_folder(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "none")]) == 2
    assert "no such result folder" in capsys.readouterr().err


# --- stiffness ---------------------------------------------------------------------------------

def second_difference(fun, model, x, i, j, h):
    """∂²fun/∂z_i∂z_j by central differences along configuration coordinates i, j."""
    from tripfinger.analysis.stiffness import displaced
    def at(si, sj):
        return fun(displaced(model, displaced(model, x, i, si), j, sj))
    return (at(h, h) - at(h, -h) - at(-h, h) + at(-h, -h)) / (4 * h * h)


def test_joint_stiffness_is_the_hessian_of_the_spring_potential(t1):
    """With N̂ = 0 the controller (34) is the virtual spring (1) alone, so −∂u/∂q must be the
    Hessian of the generated φ output (an energy, not the torque; h = 1e-4: O(h²) ≈ 1e-8 of
    the entries, rounding eps·φ/h² ≈ 1e-11)."""
    from tripfinger.analysis import stiffness as st
    res, m, p = t1
    x = st.at_rest(m, res.x[-1])
    for f in m.fingers:
        x[m.state[f"{f}.N_hat"].slice] = 0.0
    K = st.joint_stiffness(m, x, p)
    phi = lambda z: m.outputs_of(z, p)[m.outputs["phi"].slice][0]  # noqa: E731
    for i, j in [(0, 0), (1, 5), (4, 9), (12, 12), (8, 3)]:
        H = second_difference(phi, m, x, i, j, 1e-4)
        assert K[i, j] == pytest.approx(H, rel=1e-5, abs=1e-7 * np.abs(K).max())


def test_spring_and_geometric_stiffness_are_the_hessian_of_the_fingertip_potential(t1):
    """Σ k_n b bᵀ + K_g(f only) is the Hessian of P = Σ kΔr³/3 (24) in the joint angles and
    the object's position (true coordinates): the generated P output differenced twice."""
    from tripfinger.analysis import stiffness as st
    res, m, p = t1
    x = st.at_rest(m, res.x[-1])
    y = m.outputs_of(x, p)
    c = np.zeros(9)
    c[0::3] = [y[m.outputs[f"f_{f}"].slice][0] for f in m.fingers]   # kΔr² at rest
    parts = st.stiffness_parts(m, x, p, y, res.params)
    K = parts["b"].T @ np.diag(parts["k_n"]) @ parts["b"] + st.geometric_stiffness(m, x, p, c)
    P = lambda z: m.outputs_of(z, p)[m.outputs["P"].slice][0]  # noqa: E731
    for i, j in [(0, 0), (2, 7), (5, 14), (13, 13), (15, 10), (14, 15)]:
        H = second_difference(P, m, x, i, j, 1e-6)   # P ~ 1e-7 J, entries ~1e3 N/m
        assert K[i, j] == pytest.approx(H, rel=1e-4, abs=1e-6 * np.abs(K).max())


def test_a_rotation_displacement_turns_R_by_that_angle(t1):
    """displaced(θ_k, s) turns the object by s about its own axis k: R' = R exp(s [e_k×]),
    to first order (R' − R)/s = R [e_k×] (central difference: O(s²))."""
    from tripfinger.analysis import stiffness as st
    from tripfinger.config.state import R_from_quat
    res, m, p = t1
    x = res.x[-1]
    sq = m.state["object.quat"].slice
    R = R_from_quat(x[sq])
    s = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        Rp = R_from_quat(st.displaced(m, x, 16 + k, s)[sq])
        Rm = R_from_quat(st.displaced(m, x, 16 + k, -s)[sq])
        assert np.allclose((Rp - Rm) / (2 * s), R @ np.cross(np.eye(3), e), atol=1e-8)


def test_table1_stiffness_record(t1):
    res, m, p = t1
    k = len(res.t) - 1
    d = analyse_sample(m, res.x[k], p, res.y[k], res.params, 0.5)
    K = d["object_stiffness"]
    assert K.shape == (6, 6) and np.allclose(K, K.T)
    lam = d["constrained_stiffness_eigenvalues"]
    assert lam.size == 13 - 6 + 6   # 19 coordinates, 6 rolling rows
    assert 0 < d["soft_directions"] < lam.size
    mc = d["manifold_comparison"]
    assert mc["manifold_dim_N_hat_held"] >= 1 and mc["angles_to_softest_deg"].size == \
        mc["manifold_object_rank"]


# --- the sweep option --------------------------------------------------------------------------

def test_sweep_records_the_final_grasp_quality():
    from tripfinger import sweep
    from tripfinger.run.simulate import simulate
    from tripfinger.config.params import from_dict
    sw = sweep.parse_sweep({"t_end": 0.2, "axes": {"fingers": [2, 3]}})
    sw.analyze, sw.analyze_mu = True, 0.7
    df = sweep.run_serial(sw)
    f3 = df[df["fingers"] == 3].iloc[0]
    f2 = df[df["fingers"] == 2].iloc[0]
    assert bool(f3["grasp_force_closure"]) and f3["grasp_epsilon_L1"] > 0
    assert not bool(f2["grasp_force_closure"]) and f2["grasp_epsilon_L1"] == 0.0
    assert f3["grasp_mu"] == 0.7
    res = simulate(from_dict(None, {"t_end": 0.2}))
    k = len(res.t) - 1
    d = analyse_sample(res.model, res.x[k], pack(res.params, res.model.manifest), res.y[k],
                       res.params, 0.7, with_stiffness=False)
    assert f3["grasp_epsilon_L1"] == pytest.approx(d["epsilon_L1"], rel=1e-12)
    plain = sweep.run_serial(sweep.parse_sweep({"t_end": 0.2, "axes": {"fingers": [3]}}))
    assert plain["grasp_epsilon_L1"].isna().all()   # only when asked


def test_sweep_analyze_mu_bad_input(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "s"\n[axes]\nfingers = [3]\n')
    assert main(["sweep", "--config", str(spec), "--analyze", "--analyze-mu", "-1",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--analyze-mu" in err


# --- the docs' numbers ---------------------------------------------------------------------------

# The stiffnesses (and the manifold angles taken from them) are central differences at
# stiffness.H_Q = 1e-7: each entry carries rounding of about eps·|f|/H_Q ≈ 2e-9 of the forces
# differenced, which exceed the result by up to ~1e2 (k Δr against the preload's geometric
# term), so another build's rounding (portable C, NumPy's baseline kernels) moves them by
# ~1e-7 relative (measured: 2e-7 on Ko_min); 1e-6 leaves a factor 5.
def test_docs_table1_numbers_are_what_analyze_gives(t1):
    """docs/README-analysis.md's Table I numbers (docs/numbers/analysis.json, written by
    docsgen/sources/analysis.py from `tripfinger analyze` on a 10 s run) against the session's
    own 10 s run analysed now. Same run, deterministic numerics: rel 1e-9, except the
    rounding-level residuals, which must only stay at rounding level."""
    from docsgen import compare
    from docsgen.sources.analysis import final_numbers
    from tripfinger.commands.analyze_command import squeeze
    res, m, p = t1
    k = len(res.t) - 1
    mu = compare.stored("analysis")["mu"]
    d = analyse_sample(m, res.x[k], p, res.y[k], res.params, mu)
    d["squeeze"] = squeeze(m, res.y[k], d["internal_basis"], d["grasping_force"])
    fresh = final_numbers({"samples": [json.loads(results.dumps(d))]}, "t1")
    # the tolerances stored with the numbers (docsgen/sources/analysis.py TOLERANCE): rel 1e-9,
    # finite differences 1e-6, the rounding-level residuals only bounded
    compare.assert_matches("analysis", fresh)
