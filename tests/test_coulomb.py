"""Coulomb contact (docs/model.md §15): the mode-dependent equations against independent
formulas, and runs whose outcome physics fixes in advance."""
from __future__ import annotations

import numpy as np
import pytest

from tripfinger.plotting import camera as tf_camera
from tripfinger.plotting import scene as tf_scene
from tripfinger.config import params as tf_params
from tripfinger.config import state as tf_state
from tripfinger.base.errors import ConfigError
from tripfinger.compiled.model import load
from tripfinger.run.simulate import simulate

from conftest import random_params, valid_state

FINGERS = ("index", "middle", "thumb")


@pytest.fixture(scope="module")
def coulomb3():
    return load("three_finger", "coulomb")


def coulomb_params(mu_s, mu_k=None, **more):
    over = {"contact.model": "coulomb", "contact.mu_static": mu_s, **more}
    if mu_k is not None:
        over["contact.mu_kinetic"] = mu_k
    return tf_params.from_dict(overrides=over)


def with_modes(model, p, modes, d=None):
    """p with the mode inputs set: modes per finger (0 stick, 1 slip, 2 separated)."""
    p = p.copy()
    by = {e["name"]: e["offset"] for e in model.manifest["mode_inputs"]["layout"]}
    for f, m in modes.items():
        p[by[f"{f}.mode"]] = m
        if d is not None and f in d:
            p[by[f"{f}.slip_direction"]:by[f"{f}.slip_direction"] + 2] = d[f]
    return p


def out(model, y, name):
    return y[model.outputs[name].slice]


# --- configuration ---------------------------------------------------------------------------

@pytest.mark.parametrize("over, words", [
    ({"contact.model": "sliding"}, "contact.model"),
    ({"contact.model": "coulomb"}, "needs contact.mu_static"),
    ({"contact.model": "coulomb", "contact.mu_static": -0.1}, "contact.mu_static"),
    ({"contact.model": "coulomb", "contact.mu_static": 0.5, "contact.mu_kinetic": 0.6},
     "must not exceed"),
    ({"contact.model": "coulomb", "contact.mu_static": 0.5, "thumb.mu_kinetic": 0.7},
     "thumb.mu_kinetic"),
    ({"contact.model": "coulomb", "contact.mu_static": "high"}, "contact.mu_static"),
])
def test_bad_contact_configuration(over, words):
    with pytest.raises(ConfigError) as exc:
        tf_params.from_dict(overrides=over)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_coefficients_and_overrides():
    prm = coulomb_params(0.8, 0.6, **{"thumb.mu_static": 1.2, "index.mu_kinetic": 0.3})
    assert prm.contact.mu("middle") == (0.8, 0.6)
    assert prm.contact.mu("thumb") == (1.2, 0.6)
    assert prm.contact.mu("index") == (0.8, 0.3)
    assert coulomb_params(0.5).contact.mu("index") == (0.5, 0.5)   # μ_k defaults to μ_s
    back = tf_params.from_dict(prm.to_dict())
    assert back.contact == prm.contact
    rolling = tf_params.from_dict(overrides={"contact.mu_static": 0.5})
    assert not rolling.contact.coulomb and any("not used" in n for n in rolling.notes)


# --- the equations ---------------------------------------------------------------------------

def test_all_stick_is_the_rolling_model(model3, coulomb3):
    """With every contact sticking the Coulomb functions are the rolling ones: the state
    derivative agrees to rounding (1e-9 of its scale: the two graphs sum the same terms in
    another order) and no friction work accrues."""
    rng = np.random.default_rng(5)
    for _ in range(4):
        prm, x, p = valid_state(model3, random_params(rng), rng)
        prm = tf_params.replace(prm, contact=coulomb_params(1.0).contact)
        pc = tf_params.pack(prm, coulomb3.manifest)
        xc = np.concatenate([x, np.zeros(3)])
        f_roll = np.asarray(model3.function("rhs")(x, p)).ravel()
        f_c = np.asarray(coulomb3.function("rhs")(xc, pc)).ravel()
        scale = np.abs(f_roll).max()
        assert np.abs(f_c[:model3.nx] - f_roll).max() < 1e-9 * scale
        assert np.all(f_c[model3.nx:] == 0.0)


def contact_points(model, x, p, prm, y):
    """Contact centre c_j = x_0j − (r − Δr_j) n_j and the face tangents (world) per finger,
    from the kinematics function alone."""
    kin = model.kinematics(x, p)
    R = tf_state.R_from_quat(x[model.state["object.quat"].slice])
    pts = {}
    for f, rec in zip(model.fingers, model.manifest["fingers"]):
        face = rec["face"]
        n = face["sign"] * R[:, "XYZ".index(face["normal"])]
        dr = float(out(model, y, f"delta_r_{f}")[0])
        x0 = kin[f"x0_{f}"].ravel()
        c = x0 - (prm.finger(f).r - dr) * n
        t = np.array([R[:, "XYZ".index(a)] for a in face["tangents"]])
        pts[f] = (c, n, t, x0, kin)
    return pts, R


def slip_velocities(model, x, p, prm, y):
    """u_j: the tangential velocity of the fingertip's material point at the contact centre
    minus the object's there, along the face tangents, from rigid-body kinematics alone; and
    the contact geometry."""
    pts, R = contact_points(model, x, p, prm, y)
    xo = x[model.state["object.x"].slice]
    v_obj = x[model.state["object.xd"].slice]
    omega = R @ x[model.state["object.w"].slice]
    us = {}
    for f in model.fingers:
        c, n, t, x0, kin = pts[f]
        qd = x[model.state[f"{f}.qd"].slice]
        v_tip = kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, c - x0)
        us[f] = t @ (v_tip - (v_obj + np.cross(omega, c - xo)))
    return us, pts, R


def test_kinetic_friction_force_sign_magnitude_and_point(coulomb3):
    """A slipping contact whose friction direction is aligned with its slip: the generated
    generalized friction force equals that of −μ_k f û on the fingertip's material point at the
    contact centre and +μ_k f û on the object's there (û the unit slip velocity of the tip
    relative to the object, from rigid-body kinematics), mapped by J_tipᵀ and J_objectᵀ; its
    power is −μ_k f |u|."""
    rng = np.random.default_rng(8)
    model = coulomb3
    nq = sum(model.dof.values())
    for trial in range(3):
        prm, x, _ = valid_state(load("three_finger"), random_params(rng), rng)
        prm = tf_params.replace(prm, contact=coulomb_params(0.7, 0.4).contact)
        x = np.concatenate([x, np.zeros(3)])
        iv = tf_state.velocity_indices(model)
        x[iv] += rng.normal(0, 0.3, len(iv))       # slipping: A v ≠ 0
        p = tf_params.pack(prm, model.manifest)
        us, pts, R = slip_velocities(model, x, p, prm, model.outputs_of(x, p))
        p = with_modes(model, p, dict.fromkeys(FINGERS, 1),
                       {f: u / np.linalg.norm(u) for f, u in us.items()})
        y = model.outputs_of(x, p)
        terms = {k: np.asarray(v) for k, v in model.function("terms").call(
            {"x": x, "p": p}).items()}
        xo = x[model.state["object.x"].slice]
        expected = np.zeros(len(iv))
        off = 0
        for f in model.fingers:
            c, n, t, x0, kin = pts[f]
            J0, JO = kin[f"J0_{f}"], kin[f"JOmega_{f}"]
            u = us[f]
            fn = float(out(model, y, f"f_{f}")[0])
            mu_k = prm.contact.mu(f)[1]
            F_tip = -mu_k * fn * (t.T @ u) / np.linalg.norm(u)   # world force on the tip
            expected[off:off + J0.shape[1]] = J0.T @ F_tip + JO.T @ np.cross(c - x0, F_tip)
            off += J0.shape[1]
            expected[nq:nq + 3] -= F_tip
            expected[nq + 3:] -= R.T @ np.cross(c - xo, F_tip)
            power = float(out(model, y, f"friction_power_{f}")[0])
            assert power == pytest.approx(mu_k * fn * np.linalg.norm(u), rel=1e-9)
        generated = -(terms["A"].T @ terms["phi"].ravel())
        assert np.abs(generated - expected).max() < 1e-9 * np.abs(expected).max()


def test_separated_contact_exerts_nothing(coulomb3):
    """A separated contact: no normal force, no tangential force, no rows; the energy keeps
    k max(Δr, 0)³/3 and its clipped-force power is counted as dissipation."""
    rng = np.random.default_rng(2)
    model = coulomb3
    prm, x, _ = valid_state(load("three_finger"), random_params(rng), rng)
    prm = tf_params.replace(prm, contact=coulomb_params(0.5).contact)
    x = np.concatenate([x, np.zeros(3)])
    p_all = with_modes(model, tf_params.pack(prm, model.manifest), dict.fromkeys(FINGERS, 0))
    p_sep = with_modes(model, p_all, {"thumb": 2})
    y = model.outputs_of(x, p_sep)
    assert out(model, y, "f_thumb")[0] == 0.0
    assert out(model, y, "lambda_X_thumb")[0] == 0.0 and out(model, y, "lambda_Z_thumb")[0] == 0.0
    assert out(model, y, "Av_X_thumb")[0] == 0.0
    # dE/dt = −dissipation in every mode combination (E's gradient times the state derivative)
    for p in (p_all, p_sep, with_modes(model, p_all, {"index": 1, "middle": 2})):
        y = model.outputs_of(x, p)
        dE, diss = float(out(model, y, "dE_dt")[0]), float(out(model, y, "dissipation")[0])
        cp = float(out(model, y, "constraint_power")[0])
        assert dE == pytest.approx(-diss + cp, rel=1e-7, abs=1e-12)


# --- runs ------------------------------------------------------------------------------------

T_SHORT = 0.3


@pytest.fixture(scope="module")
def rolling_short():
    return simulate(tf_params.table1(), T_SHORT)


def test_friction_above_the_need_is_the_rolling_run(rolling_short):
    """μ_s above every coefficient the rolling run needs (`mu_<finger>` over the whole run):
    no transition, and the trajectory is the rolling one to the integrator's tolerance. Both
    integrate the same equations at rtol 1e-8; only rounding differs (the two graphs sum in
    another order), so they agree far inside 100·rtol of the motion, the certificate's
    factor for global error growth."""
    need = max(float(rolling_short.output(f"mu_{f}").max()) for f in FINGERS)
    mu = 2 * need
    res = simulate(coulomb_params(mu), T_SHORT)
    assert res.ok and res.certificate.passed
    assert res.contact["transitions"] == []
    for name in ("object.x", "thumb.q", "index.q", "middle.q"):
        a, b = res.state(name), rolling_short.state(name)
        span = np.abs(b - b[0]).max()
        assert np.abs(a - b).max() < 100 * 1e-8 * span, name
    assert np.all(res.output("mode_index") == 0) and res.state("friction_work")[-1].max() == 0


def test_first_slip_where_the_rolling_need_first_exceeds_mu(rolling_short):
    """μ_s between two fingers' needs at t = 0 (the rolling run needs 30 / 44 / 23 there, index
    / middle / thumb): the first stick→slip is on the finger whose `mu_<finger>` first exceeds
    μ_s, at that time (here the first sample, t = 0), and only there."""
    mu0 = {f: float(rolling_short.output(f"mu_{f}")[0]) for f in FINGERS}
    ordered = sorted(mu0, key=mu0.get)
    mu_s = (mu0[ordered[1]] + mu0[ordered[2]]) / 2       # between the two largest needs
    res = simulate(coulomb_params(mu_s), 0.01)
    first = res.contact["transitions"][0]
    assert (first["finger"], first["from"], first["to"], first["t"]) == \
        (ordered[2], "stick", "slip", 0.0)
    assert [tr["finger"] for tr in res.contact["transitions"] if tr["t"] == 0.0] == [ordered[2]]
    assert res.certificate.passed


def test_sliding_box_obeys_coulomb_and_newton():
    """The analytic case. Table I under gravity with μ = 0.05, far below what the grasp needs,
    and the twist damping off: every contact slips. At every sample where all three slip, the
    box's acceleration is Newton's and Euler's law with Coulomb's forces, written here from
    the contact geometry alone:

        m ẍ = m g + Σ_j f_j (−n_j + μ_k û_j),
        I ẇ + w × I w = Σ_j r_jᵒ × Rᵀ f_j (−n_j + μ_k û_j),

    n_j the face's outward normal, û_j the unit slip velocity of the tip relative to the box
    (its friction on the box is along +û_j), r_jᵒ the contact centre x_0j − (r − Δr_j) n_j
    relative to the box centre in box axes. Only samples where every slip is faster than
    twice derive/friction.py's HOLD_SPEED count: there the friction follows u/|u| exactly, and
    the law holds to rounding (1e-9 of the largest force)."""
    g = (0.0, 0.0, -9.81)
    prm = tf_params.from_dict(overrides={
        "contact.model": "coulomb", "contact.mu_static": 0.05, "model.gravity": list(g),
        **{f"{f}.eta": 0.0 for f in FINGERS}})
    res = simulate(prm, 0.02)
    assert res.certificate.passed, res.message
    model = res.model
    m, I = prm.object.m, np.array(prm.object.I)
    checked = 0
    for i in range(0, len(res.t), 2):
        x, y = res.x[i], res.y[i]
        if not all(out(model, y, f"mode_{f}")[0] == 1 for f in FINGERS):
            continue
        p = tf_params.pack(prm, model.manifest)
        us, pts, R = slip_velocities(model, x, p, prm, y)
        if min(np.linalg.norm(u) for u in us.values()) < 2e-4:
            continue                                    # the direction may be held
        xdot = np.asarray(model.function("rhs")(x, _modes_of(model, prm, y, us))).ravel()
        a = xdot[model.state["object.xd"].slice]
        wdot = xdot[model.state["object.w"].slice]
        w = x[model.state["object.w"].slice]
        force, torque, fsum = m * np.array(g), np.zeros(3), 0.0
        xo = x[model.state["object.x"].slice]
        for f in FINGERS:
            c, n, t, x0, kin = pts[f]
            fn = float(out(model, y, f"f_{f}")[0])
            F = fn * (-n + 0.05 * (t.T @ us[f]) / np.linalg.norm(us[f]))
            force += F
            torque += np.cross(R.T @ (c - xo), R.T @ F)
            fsum += fn
        tol = 1e-9 * fsum
        assert np.abs(m * a - force).max() < tol
        lever = max(np.linalg.norm(pts[f][0] - xo) for f in FINGERS)
        assert np.abs(I @ wdot + np.cross(w, I @ w) - torque).max() < tol * lever
        checked += 1
    assert checked >= 3


def _modes_of(model, prm, y, us):
    """p with the sample's modes and, held, the friction direction the run used (read back
    from the friction force λ_j = μ_k f_j e_j: the same force whether e_j was held or u/|u|)."""
    p = tf_params.pack(prm, model.manifest)
    modes = {f: int(out(model, y, f"mode_{f}")[0]) for f in FINGERS}
    labels = model.manifest["constraints"]
    d = {}
    for f in FINGERS:
        lam = np.array([out(model, y, f"lambda_{lab}")[0] for lab in labels
                        if lab.endswith(f"_{f}")])
        d[f] = lam / np.linalg.norm(lam)
    return with_modes(model, p, modes, d)


def test_push_that_loses_a_contact_goes_on_under_coulomb():
    """A push of the box at 1 m/s along +X ends the rolling run in contact_lost within
    milliseconds (the index loses its face). Under Coulomb contact the same push goes on:
    the index separates and touches again, the certificate passes, and the energy never
    rises (separation and re-contact never gain energy: E at every sample is at most its
    running minimum plus the certificate's 100·rtol·E(0))."""
    push = {"object.xd0": [1.0, 0.0, 0.0]}
    rolling = simulate(tf_params.from_dict(overrides=push), 0.05)
    assert rolling.status == "contact_lost"
    res = simulate(coulomb_params(1.0, **push), 0.05)
    assert res.status not in ("contact_lost", "chattering", "certificate_failed"), res.message
    assert res.t[-1] > rolling.t[-1]
    assert res.certificate.passed
    kinds = {(tr["finger"], tr["to"]) for tr in res.contact["transitions"]}
    assert any(to == "separated" for _, to in kinds)
    sep_fingers = {f for f, to in kinds if to == "separated"}
    assert any(tr["from"] == "separated" and tr["finger"] in sep_fingers
               for tr in res.contact["transitions"])
    E = res.output("E")
    rise = E - np.minimum.accumulate(E)
    assert rise.max() <= 100 * 1e-8 * abs(E[0])
    assert np.all(res.output("dE_dt") <= 1e-12 * abs(E[0]) / 1e-3)


def test_inelastic_stop_removes_relative_velocity_and_counts_its_energy(coulomb3):
    """A contact that sticks with a residual slip below HOLD_SPEED: its velocity is projected
    onto the sticking rows (A v = 0 there), the kinetic energy K never rises, and what K
    loses is added to ∫dissipation (so E − E(0) + ∫dissipation is unchanged)."""
    from tripfinger.run import modes
    rng = np.random.default_rng(4)
    prm, x, _ = valid_state(load("three_finger"), random_params(rng), rng)
    prm = tf_params.replace(prm, contact=coulomb_params(0.5).contact)
    x = np.concatenate([x, np.zeros(3)])
    iv = tf_state.velocity_indices(coulomb3)
    x[iv] += rng.normal(0, 1e-4, len(iv))      # a small slip everywhere
    p = tf_params.pack(prm, coulomb3.manifest)
    sw = modes.Switcher(coulomb3, prm, p, 1e-8, 1e-10)
    before = coulomb3.outputs_of(x, p)
    balance0 = float(out(coulomb3, before, "E")[0]) + x[coulomb3.state["dissipated"].offset]
    x1 = x.copy()
    sw._stick_velocity(x1)
    after = coulomb3.outputs_of(x1, p)
    assert max(abs(out(coulomb3, after, f"Av_{c}")[0]) for c in coulomb3.manifest["constraints"]) \
        < 1e-15
    K0, K1 = float(out(coulomb3, before, "K")[0]), float(out(coulomb3, after, "K")[0])
    assert K1 <= K0 and K0 - K1 > 0
    balance1 = float(out(coulomb3, after, "E")[0]) + x1[coulomb3.state["dissipated"].offset]
    assert balance1 == pytest.approx(balance0, rel=1e-13, abs=1e-16)
    assert sw.kinetic_loss == pytest.approx(K0 - K1, rel=1e-9)


def test_an_energy_injecting_switch_fails_the_certificate(monkeypatch):
    """The certificate sees the switches: a switch that gives the box about 1e-6 J (a push
    along Z, projected onto the rows that hold) at each stick→slip, 40 times the balance tolerance
    100·rtol·E(0) = 2.5e-8 J, fails the run as certificate_failed; without it the same run
    passes."""
    from tripfinger.run import modes
    base = simulate(coulomb_params(0.5), 0.02)
    assert base.certificate.passed and any(
        tr["cause"] == "stick_slip" for tr in base.contact["transitions"])
    original = modes.Switcher.on_event

    def kick(self, t, x, check):
        r = original(self, t, x, check)
        if check["kind"] == "stick_slip":     # +1e-6 J of box motion, kept consistent
            iv = tf_state.velocity_indices(self.model)
            kin = self.model.kinematics(x, self.p)
            M = tf_state.mass_matrix(self.model, kin, self.params)
            v = x[iv].copy()
            v[sum(self.model.dof.values()) + 2] += np.sqrt(2e-6 / self.params.object.m)
            labels = self.model.manifest["constraints"]
            keep = [k for k, lab in enumerate(labels)
                    if self.modes()[lab.rsplit("_", 1)[1]] == modes.STICK]
            x[iv] = tf_state.project_velocity(M, kin["A"][keep], v)
        return r

    monkeypatch.setattr(modes.Switcher, "on_event", kick)
    res = simulate(coulomb_params(0.5), 0.02)
    assert res.status == "certificate_failed" and "energy" in res.message


def test_first_slip_under_gravity_where_the_rolling_need_first_exceeds_mu(table1_run):
    """From Table I's settled grasp, gravity switched on: the friction the rolling contacts
    need grows (the middle's from 0.47 first). With μ_s = 0.7, above every need at t = 0, the
    first stick→slip is on the finger whose rolling `mu_<finger>` first exceeds 0.7, within
    one output interval of where it does (the Coulomb run is the rolling run until then, and
    its guard is that very crossing, located between samples)."""
    x0 = table1_run.x[-1]
    over = {"model.gravity": [0.0, 0.0, -9.81]}
    rolling = simulate(tf_params.from_dict(overrides=over), 0.1, x0=x0)
    mu_s = 0.7
    crossing = {}
    for f in FINGERS:
        mu = rolling.output(f"mu_{f}")
        assert mu[0] < mu_s
        above = np.nonzero(mu > mu_s)[0]
        if len(above):
            crossing[f] = float(rolling.t[above[0]])
    first = min(crossing, key=crossing.get)
    res = simulate(coulomb_params(mu_s, **over), 0.1, x0=np.concatenate([x0, np.zeros(3)]))
    tr = res.contact["transitions"][0]
    assert (tr["finger"], tr["from"], tr["to"]) == (first, "stick", "slip")
    dt = res.params.integrator.dt_out
    assert crossing[first] - dt <= tr["t"] <= crossing[first]
    assert res.certificate.passed


def test_cli_coulomb_run_reports_transitions(tmp_path, monkeypatch, capsys):
    """`tripfinger simulate --set contact.model=coulomb --set contact.mu_static=0.5`: the
    terminal lists the transitions; summary.json has transitions, mode_time (summing to the
    time simulated per finger), final modes, friction work; the mode timeline is drawn; the
    folder loads back with the same contact record."""
    import json

    from tripfinger.commands import cli
    from tripfinger.storage import results
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["simulate", "--set", "contact.model=coulomb", "--set",
                   "contact.mu_static=0.5", "--t-end", "0.05", "--out", "run"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "contact transitions:" in text and "stick -> slip" in text
    summ = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summ["transitions"][0]["t"] == 0.0 and summ["certificate"]["passed"]
    for f, times in summ["mode_time"].items():
        assert sum(times.values()) == pytest.approx(summ["t_reached"], rel=1e-12)
    assert set(summ["final_modes"]) == set(FINGERS)
    assert all(w > 0 for w in summ["friction_work"].values())
    assert (tmp_path / "run" / "contact_modes.png").is_file()
    back = results.load(tmp_path / "run")
    assert back.contact["transitions"] == summ["transitions"]
    assert back.params.contact.mu("thumb") == (0.5, 0.5)


def test_sweep_over_friction_records_transitions_and_final_modes():
    """A sweep axis over contact.mu_static under Coulomb contact: each run's row has its
    number of transitions and final modes; above the rolling need (μ = 100) there are none."""
    from tripfinger import sweep
    sw = sweep.parse_sweep({"t_end": 0.02, "base": {"contact": {"model": "coulomb", "mu_static": 1.0}},
                            "axes": {"contact.mu_static": [0.5, 100.0]}})
    df = sweep.run_serial(sw)
    assert list(df["transitions"])[1] == 0 and df["transitions"][0] > 0
    assert df["mode_index_final"][1] == "stick"
    assert set(df["mode_middle_final"]) <= {"stick", "slip", "separated"}


def test_friction_study_numbers_are_current():
    """docs/README-friction.md's μ = 1 row against a fresh run (docs/numbers/friction.json,
    written by `python -m docsgen --only friction`): the same code and tolerances give the
    same run, so text agrees exactly and numbers to the tolerance stored with them
    (docsgen/sources/friction.py: 1e-6, rounding across machines, far below the digits shown)."""
    from docsgen import compare
    from docsgen.sources import friction
    res = simulate(tf_params.table1().with_values(**{"contact.model": "coulomb",
                                                      "contact.mu_static": 1.0}), friction.T_END)
    fresh = {k: v for k, v in friction.numbers({"mu1": res}).items() if k.startswith("mu1")}
    compare.assert_matches("friction", fresh)


def test_animation_marks_slipping_and_separated_tips():
    """animate's poses carry each finger's mode; the contact patch is drawn in the mode's
    colour (sticking black as under rolling contact) and the slipping fingers are named."""
    from matplotlib.colors import to_rgba

    res = simulate(coulomb_params(0.5), 0.003)
    pose = tf_scene.poses(res, [1])[0]
    assert pose.modes == {f: "slip" for f in FINGERS}       # all slip in the first ms
    fig = tf_scene._figure()
    ax = fig.subplots()
    scene = tf_scene.Scene(ax, tf_camera.Camera(), res.model, tf_scene.limits([pose], tf_camera.Camera()))
    scene.draw(pose)
    assert scene.patches["thumb"].get_edgecolor() == to_rgba(tf_scene.PATCH_COLORS["slip"])
    assert "thumb slip" in scene.text.get_text()
    rolling = tf_scene.poses(simulate(tf_params.table1(), 0.003), [1])[0]
    assert rolling.modes is None


def _spectrum(d):
    lam = np.array([complex(re, im) for re, im in d["eigenvalues"]])
    return lam[np.lexsort((lam.imag, lam.real))]


def test_stability_of_a_stuck_coulomb_grasp_is_the_rolling_models(rolling_short, tmp_path):
    """`stability` on a Coulomb run at a sample where every contact sticks linearises the
    rolling model's equations (the Coulomb model's in stick mode:
    test_all_stick_is_the_rolling_model) at the Coulomb state's rolling blocks. With μ_s above
    every need the two runs are one motion to the integrator's tolerance (the states differ by
    less than 100·rtol of their motion: test_friction_above_the_need_is_the_rolling_run), and
    the Jacobian is smooth in the state, so the spectra agree to that order relative to the
    largest |λ|; the zero count is the same."""
    from tripfinger.analysis.stability import stability
    from tripfinger.storage import results
    need = max(float(rolling_short.output(f"mu_{f}").max()) for f in FINGERS)
    res = simulate(coulomb_params(2 * need), T_SHORT)
    results.write(res, tmp_path / "c", plots=False)
    results.write(rolling_short, tmp_path / "r", plots=False)
    dc, dr = stability(tmp_path / "c", write=False), stability(tmp_path / "r", write=False)
    assert dc["contact"]["modes"] == {f: "stick" for f in FINGERS} and "contact" not in dr
    a, b = _spectrum(dc), _spectrum(dr)
    assert len(a) == len(b) and dc["n_zero"] == dr["n_zero"]
    assert np.abs(a - b).max() < 100 * 1e-8 * np.abs(b).max()


def test_stability_refuses_a_sample_where_a_contact_slips(tmp_path):
    """μ_s = 0.5: Table I's fingers slip in the first milliseconds (the rolling run needs
    23–44 there). At a sample where a finger slips there is no smooth linearisation in the
    modes: one line naming the finger and its mode, nothing written."""
    from tripfinger.analysis.stability import stability
    from tripfinger.storage import results
    res = simulate(coulomb_params(0.5), 0.02)
    modes = np.array([res.output(f"mode_{f}") for f in FINGERS])
    k = int(np.nonzero((modes == 1).any(axis=0))[0][0])
    results.write(res, tmp_path / "c", plots=False)
    finger = FINGERS[int(np.nonzero(modes[:, k] == 1)[0][0])]
    with pytest.raises(ConfigError, match=f"{finger} slips") as err:
        stability(tmp_path / "c", time=float(res.t[k]), write=False)
    assert "\n" not in str(err.value) and not (tmp_path / "c" / "stability.json").exists()


def test_tune_and_spin_take_a_stuck_coulomb_grasp():
    """tune and spin with contact.model = "coulomb": σ is tuned on the stuck grasp's equations
    (the rolling model's) and the tuned run is Coulomb's again; a spin starts from the settled
    Coulomb state with the rolling rows' projection (A v = 0 there) and runs under Coulomb
    friction with its certificate."""
    from tripfinger.analysis import tune
    from tripfinger.studies import spin
    contact = {"contact.model": "coulomb", "contact.mu_static": 1.0}
    base = tf_params.from_dict(overrides=contact)
    t = tune.tune(base, {"control.f_d": (0.8, 1.2)}, t_settle=tune.T0 + 1.5, iterations=1)
    assert t.base_run.params.contact.coulomb and t.tuned_run.params.contact.coulomb
    assert t.tuned_run.status == "success" and t.path[0].rate > 0
    assert t.path[-1].rate >= t.path[0].rate
    P = spin.base_params(3, contact=contact)
    x = spin.settled_state(P)
    run = spin.run_spin(P, x, 0.5, t_end=0.2)
    assert run.result.params.contact.coulomb and run.status == "success"
    assert run.result.certificate.passed and run.achieved_rate > 0
    rolling = load("three_finger")
    coulomb = load("three_finger", "coulomb")
    from tripfinger.run import stick
    x0 = stick.rolling_state(coulomb, rolling, run.result.x[0])
    p = tf_params.pack(P, rolling.manifest)
    A = np.asarray(rolling.kinematics(x0, p)["A"])
    v0 = x0[tf_state.velocity_indices(rolling)]
    assert np.abs(A @ v0).max() < 1e-9 * np.abs(v0).max()
    with pytest.raises(ConfigError, match="contact"):
        spin.base_params(3, contact={"object.m": 0.1})


@pytest.mark.parametrize("model_name", ["two_finger", "three_finger_polyhedron"])
def test_every_model_has_coulomb_functions_equal_to_rolling_above_the_need(model_name):
    """The other shipped hands: with μ_s twice the largest `mu_<finger>` their rolling run
    needs, the Coulomb run has no transition and is the rolling run, to the same 100·rtol of
    the motion as for Table I."""
    over = {"model.name": model_name}
    rolling = simulate(tf_params.from_dict(overrides=over), 0.05)
    need = max(float(rolling.output(f"mu_{f}").max()) for f in rolling.model.fingers)
    res = simulate(coulomb_params(2 * need, **over), 0.05)
    assert res.ok and res.certificate.passed and res.contact["transitions"] == []
    a, b = res.state("object.x"), rolling.state("object.x")
    assert np.abs(a - b).max() < 100 * 1e-8 * np.abs(b - b[0]).max()


def test_a_slip_from_rest_starts_along_its_own_friction_direction(coulomb3):
    """Table I at t = 0 with μ = 0.5: every contact starts slipping, and the held direction
    d_j the switching gives each is the consistent one: the slip accelerates along d_j
    (u̇_j = c d_j with c > 0, from the generated terms), so friction opposes the slip that
    actually develops. 1e-9 of |u̇|: the bisection's and the Gauss–Seidel rounds' accuracy."""
    from tripfinger.run import modes
    prm = coulomb_params(0.5)
    x = tf_state.initial_state(coulomb3, prm).x
    p = tf_params.pack(prm, coulomb3.manifest)
    sw = modes.Switcher(coulomb3, prm, p, 1e-8, 1e-10)
    sw.start(x)
    assert sw.modes() == dict.fromkeys(FINGERS, modes.SLIP)
    u_dot = np.asarray(coulomb3.function("terms").call({"x": x, "p": p})["u_dot"]).ravel()
    for f in FINGERS:
        a = u_dot[sw._row_index(f)]
        d = p[sw.i_d[f]:sw.i_d[f] + 2]
        assert abs(a[0] * d[1] - a[1] * d[0]) < 1e-9 * np.linalg.norm(a)
        assert a @ d > 0


def test_a_fast_separation_is_not_jumped_over():
    """Two fingers, the box pushed at (−1, 0, 1) m/s: a contact unloads so fast that the
    normal force law kΔr² + ξ_jΔṙ crosses 0 at Δr* = −ξπ2rΔṙ/k and again at Δr = 0 within
    one step; the separation guard min(Δr, f/(kr)) sees the pair, so the contact separates
    instead of touching on with Δr < 0 (before the guard had Δr, this run failed its
    certificate at t = 1 ms with a balance residual of 1.3e-5)."""
    res = simulate(coulomb_params(0.5, fingers=2, **{"object.xd0": [-1.0, 0.0, 1.0]}), 0.01)
    assert res.certificate.passed, res.message
    touching = res.output("mode_thumb") < 2
    assert np.all(res.output("delta_r_thumb")[touching] > 0)
    assert np.all(res.output("delta_r_middle")[res.output("mode_middle") < 2] > 0)


@pytest.mark.slow
def test_push_study_numbers_are_current():
    """docs/README-friction.md's push counts against fresh runs (150 runs of up to 10 s, hence
    slow): the same code gives the same outcomes, so the counts agree exactly."""
    from docsgen import compare
    from docsgen.sources import push_friction
    compare.assert_matches("push_friction", push_friction.numbers(push_friction.runs()))
