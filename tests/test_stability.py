"""tripfinger stability: the spectrum on the tangent space, the equilibrium, the files."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from docsgen.compare import assert_matches
from tripfinger.commands import cli
from tripfinger.config import params
from tripfinger.storage import results
from tripfinger.analysis import equilibrium as eqm
from tripfinger.analysis import stability as st
from tripfinger.analysis.jacobians import derivatives
from tripfinger.analysis.linearize import Tangent, modes

KEYS = ("eigenvalues", "n_zero", "zero_tolerance", "n_zero_predicted", "slowest_decay_rate",
        "fastest_mode", "modes", "equilibrium", "creep")


def test_known_spectrum_through_the_same_code_path():
    """Three masses: two damped springs and one free; plus one estimate with no dynamics.

    c̈ = −K c − D ċ, K = diag(4, 2, 0), D = diag(1, 3, 0): eigenvalues −½ ± i√3.75, −1, −2
    and a 2×2 Jordan block at 0 (the free mass); the estimate adds a simple 0. The static
    equations' Jacobian [K 0] has rank 2 of 4 unknowns: a manifold of dimension 2, plus one
    Jordan partner, so 3 zeros."""
    K, D = np.diag([4.0, 2.0, 0.0]), np.diag([1.0, 3.0, 0.0])
    J = np.zeros((7, 7))
    J[0:3, 3:6] = np.eye(3)
    J[3:6, 0:3] = -K
    J[3:6, 3:6] = -D
    tan = Tangent(np.eye(7), np.eye(7), {"q": slice(0, 3), "object": slice(3, 3),
                                         "velocity": slice(3, 6), "N_hat": slice(6, 7)},
                  [f"z{k}" for k in range(7)])
    lin = st.Linearisation(None, np.zeros(7), np.zeros(0), tan, J, modes(J))
    out = st.spectrum(lin, lin)
    lam = np.array([complex(*e) for e in out["eigenvalues"]])
    nonzero = np.sort_complex(lam[np.abs(lam) > 1e-6])
    expected = np.sort_complex(np.array([-0.5 + 1j * np.sqrt(3.75), -0.5 - 1j * np.sqrt(3.75),
                                         -1.0, -2.0]))
    np.testing.assert_allclose(nonzero, expected, rtol=1e-12)
    assert out["n_zero"] == 3
    manifold = out["n_zero_predicted_terms"]["equilibrium_manifold"]
    # 4 static unknowns (3 positions, the estimate); [K 0] has rank 2 (the docstring)
    assert (manifold["value"], manifold["unknowns"], manifold["static_rank"]) == (2, 4, 2)
    kept, dropped = manifold["singular_values_at_gap"]
    assert kept > manifold["rank_threshold"] > dropped
    assert out["n_zero_predicted_terms"]["jordan_partners"]["value"] == 1
    assert out["n_zero_predicted"] == 3
    assert out["slowest_decay_rate"] == pytest.approx(0.5, rel=1e-12)
    assert out["fastest_mode"]["im"] == pytest.approx(np.sqrt(3.75), rel=1e-12)
    # the −1 and −2 modes live on mass 2 alone: its position and velocity
    for rec in out["modes"]:
        if abs(rec["re"] + 1.0) < 1e-9:
            assert rec["participation"]["N_hat"] < 1e-12
            assert rec["participation"]["q"] + rec["participation"]["velocity"] == \
                pytest.approx(1.0)


@pytest.fixture(scope="module")
def settled(table1_run):
    r = table1_run
    return r.model, r.x[-1], params.pack(r.params, r.model.manifest)


def test_eigenvalues_match_a_finite_difference_jacobian(settled):
    model, x, p = settled
    lin = st.linearise(model, x, p)
    # central differences of the compiled rhs, h_k = 1e-7·max(|x_k|, 1e-2) (test_jacobians)
    h = 1e-7 * np.maximum(np.abs(x), 1e-2)
    Jfd = np.stack([(model.c_rhs(x + e, p) - model.c_rhs(x - e, p)) / (2 * hk)
                    for e, hk in zip(np.diag(h), h)], axis=1)
    Jr_fd = lin.tangent.P @ Jfd @ lin.tangent.T
    dJ = np.linalg.norm(Jr_fd - lin.J, 2)
    # FD rounding ~eps·|terms|/h ≈ 2e-9 of the Jacobian's scale (test_jacobians' analysis);
    # 1e-7 allows a factor 50 of cancellation inside v̇; a wrong term is O(1)
    assert dJ < 1e-7 * np.linalg.norm(lin.J, 2)
    lam_fd = np.linalg.eigvals(Jr_fd)
    tol = st.zero_tolerance(lin.J)
    lam = lin.modes.eigenvalues
    # first-order perturbation bound for a simple eigenvalue: |Δλ_i| ≤ κ_i ‖ΔJ‖₂, with
    # κ_i = |l_i| |r_i| / |l_iᴴ r_i| (modes() normalises l_iᴴ r_i = 1)
    kappa = np.linalg.norm(lin.modes.left, axis=0) * np.linalg.norm(lin.modes.right, axis=0)
    for i in np.where(np.abs(lam) >= tol)[0]:
        assert np.min(np.abs(lam_fd - lam[i])) <= kappa[i] * dJ
    assert np.sum(np.abs(lam_fd) < tol) == np.sum(np.abs(lam) < tol)


def test_newton_equilibrium(settled):
    model, x, p = settled
    eq = eqm.find(model, derivatives(model.name), x, p)
    assert eq.converged and eq.residual < eqm.TOL
    # the nearest equilibrium is close (the creep keeps |v| ~ 3e-5, see the docs) but not x
    assert 1e-7 < eq.distance["joints_rad"] < 1e-3
    assert np.abs(model.c_rhs(eq.x, p)).max() < eqm.TOL  # every rate vanishes, not just v̇


@pytest.fixture(scope="module")
def table1_folder(table1_run, tmp_path_factory):
    """The session's Table I run as a result folder with `tripfinger stability` at 10 s."""
    folder = tmp_path_factory.mktemp("table1")
    results.write(table1_run, folder, plots=False)
    assert cli.main(["-q", "stability", str(folder)]) == 0
    return folder


def test_table1_decay_and_files(table1_run, table1_folder):
    """`tripfinger stability R` on Table I 10 s: keys, files, and the slowest decay rate
    against a least-squares fit of ln|v| over 2–6 s within 5 %. The fit is biased by the
    next mode (5.7/s, relative weight e^{-4.5·2} ≈ 1e-4 at 2 s) and by the creep
    (2.8e-5, ≤ 5 % of |v| at 6 s: ≈ 1 % on the slope); rtol 1e-8 adds nothing visible."""
    d = json.loads((table1_folder / st.STABILITY_JSON).read_text())
    assert (table1_folder / st.EIGENVALUES_PNG).stat().st_size > 10_000
    for k in KEYS:
        assert k in d
    t, v = table1_run.t, table1_run.speed
    m = (t >= 2.0) & (t <= 6.0)
    fit = -np.polyfit(t[m], np.log(v[m]), 1)[0]
    assert d["slowest_decay_rate"] == pytest.approx(fit, rel=0.05)
    assert d["n_zero"] == d["n_zero_predicted"]
    assert d["fastest_mode"]["re"] < 0 and abs(d["fastest_mode"]["im"]) > 1e3
    assert all(e[0] < d["zero_tolerance"] for e in d["eigenvalues"])  # nothing unstable
    # at 10 s the creep flattens the tail: ln|v| falls slower than the slowest mode
    trend = d["creep"]["trend"]
    assert -d["slowest_decay_rate"] < trend["ln_speed_slope"] < 0
    # the energy rates balance the dissipation over the window (mean of 1 ms samples
    # against the endpoint differences: ~dt/window ≈ 5e-4 of the largest term)
    pw = trend["mean_power_W"]
    rates = sum(v for k, v in pw.items() if k != "dissipation")
    assert abs(rates + pw["dissipation"]) < 1e-2 * max(abs(v) for v in pw.values())
    assert cli.main(["stability", str(table1_folder), "--time", "99"]) == 2
    assert cli.main(["stability", str(table1_folder / "nothing")]) == 2


def test_a_moving_sample_is_flagged(table1_run, table1_folder):
    """At rest means |v| below the settling threshold, 1e-3 (docs/model.md §9): Table I's
    10 s sample is (|v| ≈ 3e-5), its 1 s sample is not (|v| ≈ 0.16), and only the moving one
    carries the warning."""
    at_end = json.loads((table1_folder / st.STABILITY_JSON).read_text())
    assert at_end["at_rest"] is True and st.not_at_rest(at_end) is None
    moving = st.stability(table1_folder, time=1.0, write=False)
    k = int(np.argmin(np.abs(table1_run.t - 1.0)))
    assert moving["speed_at_time"] == table1_run.speed[k] > 1e-3
    assert moving["at_rest"] is False
    assert f"|v| = {table1_run.speed[k]:.3g}" in st.not_at_rest(moving)


# --- the docs' numbers (docs/numbers/stability.json, written by `make docs`) ----------------

# How far a re-run may move each number is stored with the numbers: docsgen/sources/stability.py
# declares it (TOLERANCE, with the reasons), stability.json carries it.


@pytest.mark.pin
def test_docs_spectrum_numbers_match_the_session_run(table1_run, table1_folder):
    """The numbers docs/README-stability.md and the README show from Table I's spectrum at 10 s
    and at 4 s, re-measured on the session run by the source's own code."""
    from docsgen.output import Output
    from docsgen.sources import stability as source
    out = Output("stability", Path("."), Path("."))
    source.from_spectrum(out, json.loads((table1_folder / st.STABILITY_JSON).read_text()),
                         json.loads((table1_folder / "summary.json").read_text()), table1_run)
    source.from_sample_4s(out, st.stability(table1_folder, time=4.0, write=False))
    assert len(out.numbers) > 50
    assert_matches("stability", out.numbers)


@pytest.mark.slow
def test_docs_creep_and_manifold_numbers_from_their_runs(table1_run, tmp_path):
    """The creep (25 s and rtol 1e-10 runs), the ΔD∞ table and the opposition-axis table,
    re-run by the source."""
    from docsgen.output import Output
    from docsgen.sources import stability as source
    out = Output("stability", tmp_path, tmp_path)
    source.creep(out, tmp_path)
    source.manifold_tables(out, table1_run)
    assert_matches("stability", out.numbers)


def test_two_fingers_rotation_about_the_opposition_axis_is_an_equilibrium_direction():
    from tripfinger.studies.spin import base_params, opposition_axis
    from tripfinger.run.simulate import simulate
    out = {}
    for fingers in (2, 3):
        P = base_params(fingers)
        r = simulate(P, t_end=6.0)
        m = r.model
        p = params.pack(P, m.manifest)
        eq = eqm.find(m, derivatives(m.name), r.x[-1], p)
        lin = st.linearise(m, eq.x, p)
        out[fingers] = st.rotation_about(lin, opposition_axis(m.kinematics(eq.x, p)))
    assert out[2]["static_residual"] < 1e-12 and out[2]["angle_to_manifold"] < 1e-6
    assert out[3]["static_residual"] > 1e-4 and out[3]["angle_to_manifold"] > 0.1


def test_stability_files_join_the_result_folder(tmp_path, capsys):
    """stability.json and the eigenvalues figure (in --fig-format) are added to the folder's
    own file list, so `simulate --overwrite` may replace the folder afterwards; a folder
    that is no result is one line, exit 2, nothing written."""
    out = tmp_path / "r"
    assert cli.main(["-q", "simulate", "--t-end", "0.2", "--out", str(out)]) == 0
    capsys.readouterr()   # the run's own rim warning
    assert cli.main(["-q", "stability", str(out), "--fig-format", "svg"]) == 0
    err = capsys.readouterr().err   # 0.2 s into Table I the grasp is still moving: one warning
    assert err.count("\n") == 1 and err.startswith("tripfinger: warning: not at rest: "), err
    listed = json.loads((out / "summary.json").read_text())["files"]
    assert {st.STABILITY_JSON, "eigenvalues.svg"} <= set(listed)
    assert (out / "eigenvalues.svg").read_text().lstrip().startswith("<?xml")
    assert not (out / st.EIGENVALUES_PNG).exists()
    assert cli.main(["-q", "stability", str(out), "--dpi", "0"]) == 2
    assert cli.main(["-q", "simulate", "--t-end", "0.2", "--out", str(out), "--overwrite"]) == 0
    assert not (out / "eigenvalues.svg").exists()   # the folder was replaced as a unit
    capsys.readouterr()
    other = tmp_path / "other"
    other.mkdir()
    assert cli.main(["stability", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tripfinger: error:"), err
    assert list(other.iterdir()) == []
