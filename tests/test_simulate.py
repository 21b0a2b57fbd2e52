"""The closed loop and its certificate: Table I, no slip, conservation, equilibrium."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import static_finger_closure
from docsgen.compare import assert_matches, stored
from tripfinger.config import params as tp
from tripfinger.run.simulate import simulate
from tripfinger.config.state import R_from_quat, mass_matrix, project_velocity, velocity_indices

FINGERS = ("index", "middle", "thumb")


def _at(r, t):
    return int(np.searchsorted(r.t, t - 1e-9))


def test_table1_converges(table1_run):
    r = table1_run
    assert r.status == "success", r.message
    v1, v5, v10 = (r.speed[_at(r, t)] for t in (1.0, 5.0, 10.0))
    assert v5 < 2.5e-3 and v5 < 0.02 * v1
    assert v10 < 2e-4


def test_table1_stays_valid(table1_run, model3, table1):
    """0 < Δr_j < r and every contact centre on its face at every output sample."""
    r = table1_run
    p = tp.pack(table1, model3.manifest)
    g = np.asarray(model3.function("validity").map(len(r.t))(r.x.T, p))
    assert (g > 0).all()
    for f in FINGERS:
        dr = r[f"delta_r_{f}"]
        assert (dr > 0).all() and (dr < table1.finger(f).r).all()


def test_table1_certificate(table1_run):
    r = table1_run
    c = r.certificate
    E = r["E"]
    assert (E - np.minimum.accumulate(E)).max() <= 1e-9 * E[0]
    assert c.balance_residual <= 1e-6
    assert c.max_constraint_residual <= 1e-8
    assert c.max_dE_dt <= 1e-9 * E[0]
    assert c.passed


def test_no_slip_along_table1(table1_run, model3, table1):
    """Tangential velocities of fingertip and object material points at each contact centre,
    from rigid-body kinematics (not from A), agree to 1e-8 m/s along the run."""
    r = table1_run
    p = tp.pack(table1, model3.manifest)
    idx = np.arange(0, len(r.t), 10)
    kin_fn = model3.function("kinematics").map(len(idx))
    kin = {k: np.asarray(v) for k, v in kin_fn.call({"x": r.x[idx].T, "p": p}).items()}
    worst = 0.0
    for j, i in enumerate(idx):
        x = r.x[i]
        R = R_from_quat(x[model3.state["object.quat"].slice])
        xo, xd = x[model3.state["object.x"].slice], x[model3.state["object.xd"].slice]
        om = R @ x[model3.state["object.w"].slice]
        for f, fm in zip(model3.fingers, model3.manifest["fingers"]):
            fc = fm["face"]
            n = model3.dof[f]
            J0 = kin[f"J0_{f}"][:, j * n:(j + 1) * n]
            JO = kin[f"JOmega_{f}"][:, j * n:(j + 1) * n]
            x0 = kin[f"x0_{f}"][:, j]
            qd = x[model3.state[f"{f}.qd"].slice]
            n_out = fc["sign"] * R[:, "XYZ".index(fc["normal"])]
            c = x0 - (table1.finger(f).r - r[f"delta_r_{f}"][i]) * n_out
            slip = (J0 @ qd + np.cross(JO @ qd, c - x0)) - (xd + np.cross(om, c - xo))
            for a in fc["tangents"]:
                worst = max(worst, abs(R[:, "XYZ".index(a)] @ slip))
    assert worst <= 1e-8, worst


def _undamped(params, f_d=None):
    off = {f"{f}.{k}": 0.0 for f in FINGERS for k in ("xi", "eta")}
    off.update({f"{f}.C": [0.0] * len(params.finger(f).q0) for f in FINGERS})
    if f_d is not None:
        off["control.f_d"] = f_d
    return params.with_values(**off)


TIGHT = dict(rtol=1e-10, atol=1e-12)


def test_energy_conserved_without_damping(table1):
    """C, ξ, η zero: E conserved to 1e-7 (relative) for as long as every contact lasts."""
    r = simulate(_undamped(table1), t_end=0.2, **TIGHT)
    assert r.status == "contact_lost" and 0.02 < r.t[-1] < 0.08, r.message
    E = r["E"]
    assert np.abs(E - E[0]).max() <= 1e-7 * E[0]


def test_plant_energy_conserved_controller_off(table1):
    """f_d = 0 as well: K + P is conserved (φ and V_N stay zero)."""
    r = simulate(_undamped(table1, f_d=0.0), t_end=0.2, **TIGHT)
    assert r.status == "contact_lost" and 0.01 < r.t[-1] < 0.05, r.message
    KP = r["K"] + r["P"]
    assert np.abs(r["phi"]).max() == 0 and np.abs(r["V_N"]).max() == 0
    assert np.abs(KP - KP[0]).max() <= 1e-7 * KP[0]


def test_energy_conserved_from_settled_grasp_with_a_kick(table1_run, model3, table1):
    """0.5 s from the end of the damped Table I run, damping off, object given 0.05 m/s and
    1 rad/s, made constraint-consistent (docs/model.md §9)."""
    P0 = _undamped(table1)
    x = table1_run.x[-1].copy()
    p = tp.pack(P0, model3.manifest)
    kin = model3.kinematics(x, p)
    iv = velocity_indices(model3)
    v = np.zeros(len(iv))
    v[-6:-3] = (0.05, 0.0, 0.0)
    v[-3:] = (1.0, 0.0, 0.0)
    x[iv] = project_velocity(mass_matrix(model3, kin, P0), kin["A"], v)
    r = simulate(P0, t_end=0.5, x0=x, **TIGHT)
    assert r.status == "success", r.message
    assert np.linalg.norm(x[iv][-3:]) > 0.5   # the kick survived the projection
    E = r["E"]
    assert np.abs(E - E[0]).max() <= 1e-7 * E[0]


def test_equilibrium_at_end_of_table1(table1_run):
    """Force and torque balance on the object, and the static finger equations of docs/model.md §8
    (−J_0ᵀ n Δf + (rows_q)ᵀ Δλ + r Q ΔN = 0) close at the end of Table I."""
    r = table1_run
    for k in ("object_force", "object_torque"):
        assert np.abs(r[k][-1]).max() <= 1e-4 * np.abs(r[k]).max()
    for f, rel in static_finger_closure(r).items():
        assert rel <= 1e-6, (f, rel)


def test_delta_D_components(table1_run):
    """ΔD∞ along the run (README, "What Fig. 6 shows"): Δf and the index's Δλ vanish; the
    middle's and thumb's Δλ_X and ΔN_m,1, ΔN_t,1–2 settle at non-zero values (the paper's
    (51) claims all vanish)."""
    r = table1_run
    end = {n: np.abs(r[n][-1]).max() for n in r.model.outputs if n.startswith("Delta_")}
    peak = {n: np.abs(r[n]).max() for n in end}
    for n in ("Delta_f_index", "Delta_lambda_Y_index", "Delta_lambda_Z_index", "Delta_N_index"):
        assert end[n] <= 1e-3 * peak[n], n
    for n in ("Delta_lambda_X_middle", "Delta_lambda_X_thumb", "Delta_N_middle", "Delta_N_thumb"):
        assert end[n] >= 0.05 * peak[n], n


# --- the README's Table I numbers (docs/numbers/table1.json, written by `make docs`) ---------

# How far a re-run may move each number is stored with the numbers: docsgen/sources/table1.py
# declares it (TOLERANCE, with the reasons), table1.json carries it, assert_matches reads it.


def test_readme_table1_numbers_match_the_run(table1_run, table1):
    """Every number README and docs/model.md show from the 10 s run, re-measured on the session
    run by the source's own code (docsgen/sources/table1.py::from_run)."""
    from docsgen.output import Output
    from docsgen.sources import table1 as source
    out = Output("table1", Path("."), Path("."))
    source.from_run(out, table1_run, table1)
    assert len(out.numbers) > 90
    assert_matches("table1", out.numbers)


@pytest.mark.slow
def test_readme_table1_numbers_from_all_its_runs(tmp_path):
    """The whole source: its 10 s, 20 s and DOPRI5 runs, every number."""
    from docsgen.output import Output
    from docsgen.sources import table1 as source
    out = Output("table1", tmp_path, tmp_path)
    source.produce(out)
    assert_matches("table1", out.numbers)
    assert set(out.numbers) == set(stored("table1"))


# Table I at 10 s, rtol 1e-8 (this machine); rtol 1e-11 differs from these by < 1e-11.
FINAL_X = [0.004836094971957971, 0.02525223440209409, 0.08572839787059529]
FINAL_QUAT = [0.9836997014567417, 0.17753285924790496, 0.02808495586163982, -0.005311920126508182]
FINAL_F = [0.6884609668333527, 0.6836196972511518, 0.5558977880342321]


@pytest.mark.pin
def test_regression_table1_final_pose_and_forces(table1_run):
    """Pinned to 100·rtol relative: far above the measured global error (< 1e-11) and the
    rounding differences between machines, far below any modelling change."""
    r = table1_run
    tol = 100 * r.params.integrator.rtol
    np.testing.assert_allclose(r["object.x"][-1], FINAL_X, rtol=tol, atol=tol * 1e-2)
    np.testing.assert_allclose(r.state("object.quat")[-1], FINAL_QUAT, rtol=0, atol=tol)
    np.testing.assert_allclose([r[f"f_{f}"][-1] for f in FINGERS], FINAL_F, rtol=tol)


def test_convergence_as_rtol_shrinks(table1):
    """Over 1 s the error against an rtol 1e-12 reference shrinks with rtol, roughly ∝ rtol."""
    ref = simulate(table1, t_end=1.0, rtol=1e-12, atol=1e-14)
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        r = simulate(table1, t_end=1.0, rtol=rtol, atol=rtol * 1e-2)
        assert r.status == "success"
        errs.append(max(np.abs(r["object.x"] - ref["object.x"]).max() / 1e-2,
                        max(np.abs(r[f"f_{f}"] - ref[f"f_{f}"]).max() for f in FINGERS)))
    assert errs[0] > errs[1] > errs[2]
    for rtol, e in zip((1e-6, 1e-8, 1e-10), errs):
        assert e < 100 * rtol


def test_result_accessors_and_lossless_arrays(table1_run, model3):
    r = table1_run
    assert r.state("object.x").shape == (len(r.t), 3)
    assert np.array_equal(r["E"], r.y[:, model3.outputs["E"].offset])
    assert r.rotation().shape == (len(r.t), 3, 3)
    assert abs(r.t[1] - r.t[0] - 1e-3) < 1e-15 and r.t[-1] == 10.0


def test_identical_runs_are_bit_identical(table1):
    a = simulate(table1, t_end=0.3)
    b = simulate(table1, t_end=0.3)
    assert a.x.tobytes() == b.x.tobytes() and a.y.tobytes() == b.y.tobytes()


def test_initial_velocity_made_consistent(model3, table1):
    """A requested spin is replaced by the closest consistent velocity (M metric), reported."""
    P = table1.with_values(**{"object.w0": [0.0, 0.0, 1.0]})
    r = simulate(P, t_end=0.01)
    x = r.x[0]
    p = tp.pack(P, model3.manifest)
    A = model3.kinematics(x, p)["A"]
    assert np.abs(A @ x[velocity_indices(model3)]).max() < 1e-12
    assert "made consistent" in r.initial


def test_contact_loss_is_located_and_named(table1):
    """The run stops at the violation's time with the finger named; Δr there is zero to the
    integrator's tolerance (dense output error ~ atol) and the samples before are kept."""
    r = simulate(_undamped(table1), t_end=0.2)
    assert r.status == "contact_lost"
    assert r.event["finger"] == "middle" and "middle" in r.message
    assert abs(r["delta_r_middle"][-1]) < 1e3 * r.params.integrator.atol
    assert r.t[-1] == r.event["t"] and (r["delta_r_middle"][:-1] > 0).all()
    assert len(r.t) == int(r.t[-2] / 1e-3 + 0.5) + 2


def test_inconsistent_initial_state_fails_the_certificate(model3, table1):
    """A state whose velocities break A v = 0 (passed in directly, not projected) is caught
    by the certificate's constraint-residual check at the first sample."""
    from tripfinger.config.state import initial_state
    x = initial_state(model3, table1).x
    x[model3.state["object.w"].slice] = (0.0, 0.0, 1.0)
    r = simulate(table1, t_end=0.1, x0=x)
    assert r.status == "certificate_failed" and "constraint residual" in r.message
    assert len(r.t) == 1


def test_step_budget_is_for_the_whole_run(table1):
    """integrator.max_steps bounds the run's steps (not each chunk's): the run stops as
    integrator_failed with the samples so far kept."""
    r = simulate(table1.with_values(**{"integrator.max_steps": 500}), t_end=1.0)
    assert r.status == "integrator_failed" and r.stats["steps"] == 500
    assert 0.05 < r.t[-1] < 1.0 and "max_steps" in r.message
