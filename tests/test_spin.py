"""Two fingers against three: spin ω0 about the opposition axis n of a settled grasp.

Tolerances. The runs use the default rtol = 1e-8, atol = 1e-10; the certificate lets the
global error grow to DRIFT_FACTOR = 100 times the local one, so the spin rate (R w)·n carries
at most ε = 100·(atol + rtol·ω_max) of integration error and θ over T = 5 s at most T·ε
(~1e-5 rad at ω0 = 2 rad/s). Every other tolerance below is about the physics, not the
numerics, and is justified where it is used.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from docsgen.compare import assert_matches, stored
from docsgen.sources import spin as spin_doc
from tripfinger.commands import spin_command
from tripfinger.commands import cli
from tripfinger.studies import spin
from tripfinger.base.errors import ConfigError
from tripfinger.compiled.model import load
from tripfinger.config.params import pack
from tripfinger.config.state import velocity_indices

ROOT = Path(__file__).resolve().parents[1]
OMEGAS = spin.OMEGAS
RATIO = OMEGAS[1] / OMEGAS[0]


@pytest.fixture(scope="module")
def settled():
    """Settled grasps: 10 s of Table I (three fingers) and of its middle and thumb (two)."""
    return {n: spin.settled_state(spin.base_params(n)) for n in spin.FINGER_COUNTS}


@pytest.fixture(scope="module")
def runs(settled):
    return {(r.fingers, r.twist_damping, r.omega0): r for r in spin.spin_runs(settled)}


@pytest.fixture(scope="module")
def undamped_pair(settled):
    """Two fingers with every damping off (η = ξ = 0, C = 0): nothing drains the spin."""
    b = spin.base_params(2)
    off = {}
    for f in b.hand:
        off |= {f"{f.name}.eta": 0.0, f"{f.name}.xi": 0.0, f"{f.name}.C": [0.0] * len(f.q0)}
    p = b.with_values(**off)
    return {w0: spin.run_spin(p, settled[2], w0) for w0 in OMEGAS}


def angle_noise(run) -> float:
    """T·100·(atol + rtol·max|θ̇|): the integration error θ may carry (module docstring)."""
    opts = run.result.params.integrator
    return run.t[-1] * 100 * (opts.atol + opts.rtol * np.abs(run.rate).max())


# ---------------------------------------------------------------- the starting states

@pytest.mark.parametrize("fingers", spin.FINGER_COUNTS)
def test_settled_and_spin_start_consistent(settled, fingers):
    """The settled grasp has |v| < 1e-3 (docs/model.md §9); the projected spin satisfies A v = 0
    and keeps most of the requested spin about n (the fingers must follow the rolling)."""
    params = spin.base_params(fingers)
    model = load(params.model_name)
    p = pack(params, model.manifest)
    x = settled[fingers]
    start = spin.spin_start(model, params, x, 1.0)
    kin = model.kinematics(start.x, p)
    v0 = start.x[velocity_indices(model)]
    assert np.abs(kin["A"] @ v0).max() <= 1e-12
    assert start.residual_requested > 1e-3      # the bare spin violates the constraints
    assert 0.5 < start.achieved_rate < 1.0      # the projection only takes energy away
    # the projection is linear: the added spin rate scales with ω0 (the settled state's own
    # creep, |v| ~ 3e-5, is the ω0 = 0 offset)
    base = spin.spin_start(model, params, x, 0.0).achieved_rate
    assert abs(base) < 1e-4
    assert np.isclose(spin.spin_start(model, params, x, 2.0).achieved_rate - base,
                      2 * (start.achieved_rate - base), rtol=1e-9)


# ---------------------------------------------------------------- every run

def test_every_run_certified_and_keeps_contacts(runs, undamped_pair):
    for key, r in list(runs.items()) + [(("undamped", w), r) for w, r in undamped_pair.items()]:
        assert r.status == "success", (key, r.result.message)
        assert r.certificate.passed, key
        assert r.certificate.balance_residual <= 1e-6, key
        assert r.t[-1] == pytest.approx(spin.SPIN_T)


# ---------------------------------------------------------------- three fingers

@pytest.mark.parametrize("damped", [True, False])
def test_three_fingers_stop_the_spin_quickly(runs, damped):
    """The spin is stopped within a fraction of a second: θ̇ reverses at the peak and stays
    below 5 % of the achieved rate after t_stop; both well under 0.5 s."""
    for w0 in OMEGAS:
        r = runs[(3, damped, w0)]
        assert r.peak_angle > 0
        assert r.t_peak < 0.5
        assert r.t_stop is not None and r.t_stop < 0.5
        assert abs(r.peak_angle) < 0.05 * r.achieved_rate    # small: < 0.05 s of free spin


@pytest.mark.parametrize("damped", [True, False])
def test_three_finger_peak_proportional_to_omega0(runs, damped):
    """Linear response: peak(2)/peak(0.5) = 4. The deviation is geometric nonlinearity, of
    the order of the larger peak angle itself (0.015 rad), so 2 % bounds it."""
    p_lo, p_hi = (runs[(3, damped, w)].peak_angle for w in OMEGAS)
    assert p_hi / p_lo == pytest.approx(RATIO, rel=0.02)


def test_three_fingers_hold_without_twist_damping(runs):
    """The third finger holds the spin, not the damping: switching η off changes the peak by
    < 10 % (for two fingers the same switch changes θ(5 s) by a factor > 10, see below)."""
    for w0 in OMEGAS:
        on, off = runs[(3, True, w0)], runs[(3, False, w0)]
        assert off.peak_angle == pytest.approx(on.peak_angle, rel=0.10)


@pytest.mark.parametrize("damped", [True, False])
def test_three_fingers_restore_orientation(runs, damped):
    for w0 in OMEGAS:
        r = runs[(3, damped, w0)]
        assert abs(r.final_angle) <= 0.10 * abs(r.peak_angle)


# ---------------------------------------------------------------- two fingers

@pytest.mark.parametrize("damped", [True, False])
def test_two_fingers_never_turn_back(runs, damped):
    """No restoring torque about n: θ is monotone up to integration noise."""
    for w0 in OMEGAS:
        r = runs[(2, damped, w0)]
        assert r.max_turn_back <= angle_noise(r)
        assert r.final_angle > 0 and r.peak_angle == pytest.approx(r.final_angle)


def test_two_fingers_without_twist_damping_keep_spinning(runs):
    """η = 0: the spin goes on for the whole run, close to the achieved rate. Only the joint
    and normal damping drain it; over 5 s they take < 25 % of the rate (docs/README-spin.md's
    table: final rate against achieved rate), so the mean rate θ(5)/5 stays within 20 % of it."""
    for w0 in OMEGAS:
        r = runs[(2, False, w0)]
        assert r.t_stop is None                          # never below 5 % of the rate
        assert r.final_rate >= 0.75 * r.achieved_rate
        assert r.final_angle / r.t[-1] == pytest.approx(r.achieved_rate, rel=0.20)
        assert r.final_angle > 1.0                        # more than a radian: a free spin


def test_two_fingers_with_all_damping_off_spin_at_the_achieved_rate(undamped_pair):
    """With η = ξ = C = 0 nothing drains the spin: the mean rate equals the achieved one up
    to the energy the spin trades with the fingers' motion (θ̇ swings by a few per cent about
    it, docs/README-spin.md; bounded here by 10 %); 5 % on the mean."""
    for w0, r in undamped_pair.items():
        assert r.max_turn_back <= angle_noise(r)
        assert r.final_angle / r.t[-1] == pytest.approx(r.achieved_rate, rel=0.05)
        assert np.abs(r.rate / r.achieved_rate - 1).max() < 0.1


def test_two_fingers_with_twist_damping_stop_at_a_permanent_angle(runs):
    """η on: the spin decays (time constant ~0.2 s, so e^-25 of it is left at 5 s) and the
    object stays at a permanent angle ∝ ω0 (2 %, as for three fingers), many times (> 10×)
    the three-finger peak."""
    finals = []
    for w0 in OMEGAS:
        r = runs[(2, True, w0)]
        assert abs(r.final_rate) <= 1e-6 * r.achieved_rate + 100 * r.result.params.integrator.atol
        last_s = r.t >= r.t[-1] - 1.0
        assert np.ptp(r.theta[last_s]) <= 1e-6 * r.final_angle + angle_noise(r)
        assert r.final_angle > 10 * abs(runs[(3, True, w0)].peak_angle)
        finals.append(r.final_angle)
    assert finals[1] / finals[0] == pytest.approx(RATIO, rel=0.02)


# ---------------------------------------------------------------- files and CLI

def test_spin_files(runs, tmp_path):
    ordered = list(runs.values())
    paths = spin.write_spin(ordered, tmp_path)
    lines = paths["spin.csv"].read_text().splitlines()
    assert lines[0].split(",") == list(spin.COLUMNS)
    assert len(lines) == 1 + 8
    md = paths["spin.md"].read_text()
    assert md.count("\n| ") == 1 + 8 and "peak_angle" in md
    assert paths["spin.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _parser():
    ap = argparse.ArgumentParser(prog="tripfinger")
    spin_command.register(ap.add_subparsers(dest="command"))
    return ap


def test_cli_refuses_to_overwrite(tmp_path):
    (tmp_path / "spin.csv").write_text("old\n")
    args = _parser().parse_args(["spin", "--out", str(tmp_path)])
    with pytest.raises(ConfigError, match="--overwrite"):
        args.func(args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spin.csv"]
    assert (tmp_path / "spin.csv").read_text() == "old\n"


def test_cli_out_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    args = _parser().parse_args(["spin", "--out", str(f)])
    with pytest.raises(ConfigError, match="not a directory"):
        args.func(args)


def test_bad_omega():
    with pytest.raises(ConfigError, match="omega0"):
        spin.run_spin(spin.base_params(2), np.zeros(1), float("nan"))


def test_spin_figures_in_the_format_asked(runs, tmp_path):
    from tripfinger.plotting.figures import FigureOutput
    paths = spin.write_spin(list(runs.values()), tmp_path, FigureOutput("svg", 72))
    assert "<svg" in paths["spin.svg"].read_text(encoding="utf-8")[:400]
    assert not (tmp_path / "spin.png").exists()


def test_spin_model_option(tmp_path, capsys):
    """--model replaces the three-finger side: a model without the pair's two fingers, or an
    unknown one, is bad input (exit 2, one line, nothing written); the polyhedral box (the same
    hand) is accepted and spins about the same middle-thumb axis."""
    out = tmp_path / "spin"
    for model, words in (("two_finger_nope", ["two_finger_nope"]),):
        assert cli.main(["spin", "--model", model, "--out", str(out), "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(w in err[0] for w in words), err
        assert not out.exists()
    P = spin.base_params(3, "three_finger_polyhedron")
    assert P.model == "three_finger_polyhedron" and set(spin.PAIR) <= {f.name for f in P.hand}
    assert spin.base_params(2, "three_finger_polyhedron").fingers == 2



def test_spin_on_a_model_folder_a_user_derived(settled, tmp_path, monkeypatch, capsys):
    """`spin --model DIR` on a folder outside the package (here a copy of three_finger with
    derive's trust record): the runs load that folder, from another working directory, and
    give the shipped model's numbers (the same C); a folder edited since is refused with one
    line before any run."""
    import shutil
    from tripfinger.compiled import trust
    folder = tmp_path / "models" / "mine"
    shutil.copytree(ROOT / "generated" / "three_finger", folder)
    trust.record(folder, "derived")
    monkeypatch.chdir(tmp_path)
    P = spin.base_params(3, str(folder))
    mine = spin.run_spin(P, settled[3], OMEGAS[0], t_end=0.05)
    shipped = spin.run_spin(spin.base_params(3), settled[3], OMEGAS[0], t_end=0.05)
    assert mine.result.model.dir == folder.resolve() and mine.status == "success"
    assert mine.achieved_rate == shipped.achieved_rate
    assert np.array_equal(mine.theta, shipped.theta)
    (folder / "model.c").write_text((folder / "model.c").read_text() + "\n")
    out = tmp_path / "spin"
    assert cli.main(["spin", "--model", str(folder), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "model.c changed" in err[0], err
    assert not out.exists()

# ---------------------------------------------------------------- the docs' numbers

# A fresh run against docs/numbers/spin.json, by the tolerances stored there (declared with
# their reasons in docsgen/sources/spin.py, TOLERANCE): they assume the runs' defaults below.
RTOL, ATOL, DT = 1e-8, 1e-10, 1e-3        # the runs' rtol, atol and output grid (checked)


def assert_matches_stored(fresh: dict) -> None:
    """Every number of `fresh` against docs/numbers/spin.json and its stored tolerances."""
    assert_matches("spin", fresh)


def test_docs_numbers_match_a_fresh_run(settled, runs, undamped_pair):
    """Every number docs/README-spin.md and the README show (docsgen/sources/spin.py computes
    them from the runs) recomputed from this module's runs, against docs/numbers/spin.json."""
    ordered = list(runs.values())
    opts = ordered[0].result.params.integrator
    assert (opts.rtol, opts.atol, opts.dt_out) == (RTOL, ATOL, DT)
    fresh = (spin_doc.table_numbers(ordered) | spin_doc.settle_numbers(settled)
             | spin_doc.physics_numbers(ordered, settled)
             | spin_doc.undamped_numbers(undamped_pair))
    old = stored("spin")
    assert set(old) - set(fresh) == {k for k in old if k.startswith("poly_")}
    assert_matches_stored(fresh)


@pytest.mark.slow
def test_docs_polyhedron_numbers_match_a_fresh_run(settled, runs):
    """`spin --model three_finger_polyhedron`: its angles and their difference from the box
    model's, against docs/numbers/spin.json (same tolerances)."""
    poly = spin.spin_runs({2: settled[2]}, model=spin_doc.POLYHEDRON)
    fresh = spin_doc.polyhedron_numbers(poly, list(runs.values()))
    assert set(fresh) == {k for k in stored("spin") if k.startswith("poly_")}
    # the largest relative difference of the two models is itself rounding-sized: its stored
    # tolerance compares its size (≤ 1e-4, far below the angles' display precision), not digits
    assert_matches_stored(fresh)
