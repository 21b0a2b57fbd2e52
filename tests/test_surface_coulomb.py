"""Coulomb contact on a smooth object (docs/model.md §15, §16): three_finger_surface/coulomb
against independent formulas. The fast checks evaluate the serialized right-hand sides in
CasADi's virtual machine (no compile of the Coulomb library, ~1 min of CPU on a fresh
machine); the runs that need it are `slow`."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from tripfinger.analysis.jacobians import rhs_function
from tripfinger.commands import cli
from tripfinger.compiled.model import load
from tripfinger.config import params as tp
from tripfinger.config.state import R_from_quat, mass_matrix, velocity_indices
from tripfinger.run.simulate import simulate

from test_surface import random_sphere_state, sphere_params

ROOT = Path(__file__).resolve().parents[1]
SURF = "three_finger_surface"
EXAMPLE = ROOT / "examples" / "objects" / "sphere_coulomb.toml"


@pytest.fixture(scope="module")
def models():
    rolling, coulomb = load(SURF), load(SURF, "coulomb")
    return rolling, coulomb, rhs_function(str(rolling.dir)), rhs_function(str(coulomb.dir))


def coulomb_state(rolling, coulomb, x, P, mu_s, mu_k, mode, align=1.0):
    """(x, p) of the Coulomb model for the rolling model's state x: ∫friction work 0, every
    contact in `mode` with the friction direction aligned with its slip (align = 1)."""
    P = tp.replace(P, contact=tp.from_dict(overrides={
        "contact.model": "coulomb", "contact.mu_static": mu_s,
        "contact.mu_kinetic": mu_k}).contact)
    p = tp.pack(P, coulomb.manifest)
    by = {e["name"]: e["offset"] for e in coulomb.manifest["mode_inputs"]["layout"]}
    for f in coulomb.fingers:
        p[by[f"{f}.mode"]] = mode
        p[by[f"{f}.align"]] = align
    return np.concatenate([x, np.zeros(coulomb.nx - rolling.nx)]), p


def rhs(f, x, p) -> np.ndarray:
    return np.asarray(f(x, p)).ravel()


def test_all_stick_is_the_rolling_model(models):
    """Every contact sticking: the Coulomb right-hand side is the rolling one, σ̇ included, to
    rounding (1e-9 of its scale: the graphs sum the same terms in another order), and no
    friction work accrues; on the sphere and on the superellipsoid."""
    rolling, coulomb, f_roll, f_coul = models
    rng = np.random.default_rng(3)
    for obj in ({"shape": "sphere", "radius": 0.0129},
                {"shape": "superellipsoid", "semi_axes": [0.0122, 0.011, 0.0125],
                 "exponents": [0.5, 0.5]}):
        P0 = tp.from_dict({"model": {"name": SURF}, "object": obj})
        for _ in range(3):
            x, p, P = random_sphere_state(rolling, P0, rng)
            xc, pc = coulomb_state(rolling, coulomb, x, P, 0.5, 0.5, mode=0)
            a, b = rhs(f_coul, xc, pc), rhs(f_roll, x, p)
            assert np.abs(a[:rolling.nx] - b).max() < 1e-9 * np.abs(b).max()
            assert np.all(a[rolling.nx:] == 0.0)


def test_kinetic_friction_on_the_sphere(models):
    """Every contact slipping, friction aligned: the friction's share of the accelerations,
    v̇(μ_k) − v̇(0), is M⁻¹ of the generalized force of −μ_k f û on each fingertip's material
    point at the contact centre and +μ_k f û on the sphere's there, û the unit tangential
    velocity of the tip's point relative to the sphere's — all from rigid-body kinematics and
    the sphere's closed form (n = (x_0 − x)/|x_0 − x|, contact centre x_0 − (r − Δr) n; f the
    rolling model's normal force). With no row sticking no multiplier acts, so the identity
    is exact up to rounding (1e-9 of the force)."""
    rolling, coulomb, _, f_coul = models
    rng = np.random.default_rng(7)
    mu_k = 0.4
    nq = sum(rolling.dof.values())
    for _ in range(3):
        x, p, P = random_sphere_state(rolling, sphere_params(0.0129), rng)
        xc, p_mu = coulomb_state(rolling, coulomb, x, P, 0.5, mu_k, mode=1)
        _, p_0 = coulomb_state(rolling, coulomb, x, P, 0.5, 0.0, mode=1)
        iv = velocity_indices(coulomb)
        dv = rhs(f_coul, xc, p_mu)[iv] - rhs(f_coul, xc, p_0)[iv]
        kin = rolling.kinematics(x, p)
        y = rolling.outputs_of(x, p)
        R = R_from_quat(x[rolling.state["object.quat"].slice])
        xo, xd = x[rolling.state["object.x"].slice], x[rolling.state["object.xd"].slice]
        w = R @ x[rolling.state["object.w"].slice]
        expected = np.zeros(len(iv))
        off = 0
        for f in rolling.fingers:
            x0 = kin[f"x0_{f}"].ravel()
            qd = x[rolling.state[f"{f}.qd"].slice]
            J0, JO = kin[f"J0_{f}"], kin[f"JOmega_{f}"]
            n = (x0 - xo) / np.linalg.norm(x0 - xo)
            r = p[rolling.parameters[f"{f}.r"]["offset"]]
            c = x0 - (r - (r + 0.0129 - np.linalg.norm(x0 - xo))) * n
            slip = J0 @ qd + np.cross(JO @ qd, c - x0) - (xd + np.cross(w, c - xo))
            u = slip - n * (n @ slip)
            F_tip = -mu_k * float(y[rolling.outputs[f"f_{f}"].slice][0]) * u / np.linalg.norm(u)
            expected[off:off + J0.shape[1]] = J0.T @ F_tip + JO.T @ np.cross(c - x0, F_tip)
            off += J0.shape[1]
            expected[nq:nq + 3] -= F_tip
            expected[nq + 3:] -= R.T @ np.cross(c - xo, F_tip)
        M = mass_matrix(rolling, kin, P)
        assert np.abs(M @ dv - expected).max() < 1e-9 * np.abs(expected).max()


# --- runs (compile the Coulomb library) --------------------------------------------------

T_SHORT = 0.3


@pytest.mark.slow
def test_friction_above_the_need_is_the_rolling_run():
    """μ_s twice the largest coefficient the rolling run needs (at t = 0, where the grasp
    starts from rest): no transition, and the trajectory is the rolling one within 100·rtol
    of the motion (the certificate's factor for global error growth; only rounding differs,
    as on the faces)."""
    P = tp.from_dict(tomllib.loads((ROOT / "examples/objects/sphere.toml").read_text()))
    roll = simulate(P, T_SHORT)
    need = max(float(roll.output(f"mu_{f}").max()) for f in roll.model.fingers)
    Pc = tp.replace(P, contact=tp.from_dict(overrides={
        "contact.model": "coulomb", "contact.mu_static": 2 * need}).contact)
    res = simulate(Pc, T_SHORT)
    assert res.ok and res.certificate.passed and res.contact["transitions"] == []
    rtol = P.integrator.rtol
    for name in ("object.x", "object.quat", "index.q", "thumb.q", "index.sigma", "thumb.sigma"):
        a, b = res.state(name), roll.state(name)
        assert np.abs(a - b).max() < 100 * rtol * np.abs(b - b[0]).max(), name
    assert res.state("friction_work")[-1].max() == 0


@pytest.mark.slow
def test_low_friction_slips_and_keeps_the_certificate():
    """examples/objects/sphere_coulomb.toml (μ_s = 0.3, below the start's need): fingers slip
    and stick again, the certificate (45) passes with the friction work in the balance, every
    slipping sample dissipates (φᵀu ≥ 0), and the generated slip speed is the rigid-body one
    (the tangential velocity of the tip's material point relative to the sphere's, sphere's
    closed-form normal; 1e-9 relative: rounding)."""
    res = simulate(tp.from_dict(tomllib.loads(EXAMPLE.read_text())), 1.0)
    assert res.ok and res.certificate.passed
    kinds = {(t["from"], t["to"]) for t in res.contact["transitions"]}
    assert ("stick", "slip") in kinds and ("slip", "stick") in kinds
    model = res.model
    slipped = 0
    for f in model.fingers:
        mode = np.ravel(res.output(f"mode_{f}"))
        k_slip = np.nonzero(mode == 1)[0]
        slipped += k_slip.size
        assert np.all(np.ravel(res.output(f"friction_power_{f}"))[k_slip] >= 0)
        for k in k_slip[:: max(1, k_slip.size // 5)]:
            x = res.x[k]
            kin = model.kinematics(x, res.p)
            R = R_from_quat(x[model.state["object.quat"].slice])
            xo, xd = x[model.state["object.x"].slice], x[model.state["object.xd"].slice]
            w = R @ x[model.state["object.w"].slice]
            x0 = kin[f"x0_{f}"].ravel()
            qd = x[model.state[f"{f}.qd"].slice]
            n = (x0 - xo) / np.linalg.norm(x0 - xo)
            dr = float(np.ravel(res.output(f"delta_r_{f}"))[k])
            c = x0 - (res.params.finger(f).r - dr) * n
            slip = kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, c - x0) \
                - (xd + np.cross(w, c - xo))
            speed = np.linalg.norm(slip - n * (n @ slip))
            assert float(np.ravel(res.output(f"slip_speed_{f}"))[k]) == \
                pytest.approx(speed, rel=1e-9)
    assert slipped > 0
    assert res.state("friction_work")[-1].max() > 0


@pytest.mark.slow
def test_cli_runs_the_coulomb_example(tmp_path, capsys):
    rc = cli.main(["simulate", "--config", str(EXAMPLE), "--t-end", "0.1", "--out",
                   str(tmp_path / "run")])
    assert rc == 0 and "contact transitions" in capsys.readouterr().out
