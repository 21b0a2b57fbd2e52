"""`stability` on a Coulomb run linearises in the modes of its sample: a separated contact's
rolling rows are released and it exerts nothing; a slipping one is refused.

- Every contact separated (the box moved out of reach): the loop is then three free fingers
  under the controller and a free box. Its linearisation must equal the one of a reference
  written here with nothing of derive/: the finger dynamics by Pinocchio's articulated-body
  algorithm on the hand's exported URDF, the joint torques (34) and the adaptive law (33)
  transcribed (as in tests/test_n_finger_controller.py), the box falling freely.
- Two contacts separated and one sticking, in a run (a push): the tangent space has the 19
  velocities less the sticking contact's 2 rows, the modes are recorded, and the equilibrium
  Newton finds in those modes is reported as not one of them (the free tips' springs pull
  them into the box).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from tripfinger.analysis.stability import linearise, stability, summary_lines
from tripfinger.compiled.model import load
from tripfinger.config import params as tf_params
from tripfinger.config.state import config_state, velocity_indices
from tripfinger.run.modes import with_modes
from tripfinger.run.simulate import simulate
from tripfinger.storage import results

pin = pytest.importorskip("pinocchio")
pytest.importorskip("sympy")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from derive import hand as hd  # noqa: E402
from derive.handfile import finger_chain  # noqa: E402
from derive.urdf import hand_urdf, tip_link  # noqa: E402

FINGERS = ("index", "middle", "thumb")
G = np.array([0.3, -1.2, -9.81])   # every component non-zero: gravity is not lost when free


def _block(model, p, name):
    b = next(e for e in model.manifest["parameters"]["layout"] if e["name"] == name)
    v = p[b["offset"]:b["offset"] + b["size"]]
    return v.reshape(b["shape"]) if b["shape"] else float(v[0])


def _reference(model, p):
    """f_ref(q, q̇, N̂) of the free fingers: (q̇, ABA(q, q̇, u), dN̂/dt) with
    u_j = −(f_d/Σr) J_0jᵀ (x_0j − x_M) − C_j q̇_j − (r_j f_d/(nΣr)) J_Ωjᵀ N̂_j   (34)
    dN̂_j/dt = (r_j f_d/(nΣr)) Γ_Nj⁻¹ J_Ωj q̇_j                                   (33)."""
    hand = hd.shipped("three_finger")
    pm = pin.buildModelFromXML(hand_urdf(hand))
    pm.gravity.linear = G
    data = pm.createData()
    n = len(FINGERS)
    sl = {}
    for f in hand.fingers:
        k = pm.joints[pm.getJointId(f"{f.name}_{finger_chain(f).joints[0].name}")].idx_q
        sl[f.name] = slice(k, k + f.dof)
    r = {f: _block(model, p, f"{f}.r") for f in FINGERS}
    f_d, sum_r = _block(model, p, "control.f_d"), sum(r.values())
    nq = pm.nq

    def f_ref(z):
        q, qd, N_hat = z[:nq], z[nq:2 * nq], z[2 * nq:].reshape(n, 3)
        pin.computeJointJacobians(pm, data, q)
        pin.framesForwardKinematics(pm, data, q)
        tips = {}
        for f in FINGERS:
            fid = pm.getFrameId(tip_link(f))
            J = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
            tips[f] = (data.oMf[fid].translation.copy(), J[:3, sl[f]], J[3:, sl[f]])
        x_M = sum(t[0] for t in tips.values()) / n
        tau, N_dot = np.zeros(nq), []
        for j, f in enumerate(FINGERS):
            x0, J0, JW = tips[f]
            Q = r[f] * f_d / (n * sum_r)
            tau[sl[f]] = (-(f_d / sum_r) * J0.T @ (x0 - x_M) - _block(model, p, f"{f}.C") @ qd[sl[f]]
                          - Q * JW.T @ N_hat[j])
            N_dot.append(Q * np.linalg.solve(_block(model, p, f"{f}.Gamma_N"), JW @ qd[sl[f]]))
        qdd = pin.aba(pm, data, q, qd, tau)
        return np.concatenate([qd, qdd, np.concatenate(N_dot)])

    return f_ref, sl


def test_every_contact_separated_is_free_fingers_and_a_free_box():
    """J_r of the Coulomb model with every mode input "separated", at a state where the
    box's half-widths are a third of Table I's (no tip reaches a face; the fingers at random joint velocities, the box at rest), equals
    the central-difference Jacobian of the reference, entry by entry. The differences: step
    h = 1e-6 leaves a truncation error of h²|f'''|/6 ~ 1e-12 and a rounding error of
    eps|f|/h ~ 2e-10 of each row's scale; 1e-7 of the largest entry of the compared block is
    500 times the larger. The box block is ẋ = v, d(v_o)/dt = (g, 0) (no contact force, no
    torque at ω = 0), uncoupled from the fingers (the controller is blind)."""
    coulomb = load("three_finger", "coulomb")
    prm = tf_params.from_dict(overrides={"contact.model": "coulomb", "contact.mu_static": 0.5,
                                         "model.gravity": list(G)})
    p = with_modes(coulomb, tf_params.pack(prm, coulomb.manifest),
                   dict.fromkeys(FINGERS, "separated"))
    x = np.concatenate([config_state(load("three_finger"), prm), np.zeros(len(FINGERS))])
    for name in ("object.D_i", "object.d", "object.W_m", "object.W_t"):   # a box 3× smaller
        b = next(e for e in coulomb.manifest["parameters"]["layout"] if e["name"] == name)
        p[b["offset"]] /= 3
    rng = np.random.default_rng(11)
    for f in FINGERS:
        s = coulomb.state[f"{f}.qd"].slice
        x[s] = rng.normal(size=s.stop - s.start)
        x[coulomb.state[f"{f}.N_hat"].slice] = rng.normal(size=3) * 1e-3
    y = coulomb.outputs_of(x, p)
    assert all(float(y[coulomb.outputs[f"delta_r_{f}"].slice][0]) < 0 for f in FINGERS)

    lin = linearise(coulomb, x, p)
    tan = lin.tangent
    nv = 13 + 6
    assert tan.blocks["velocity"].stop - tan.blocks["velocity"].start == nv   # no row holds
    # z = (q, x_o, θ, v, N̂) with v's basis the identity: the indices of each state entry
    iq = np.arange(tan.blocks["q"].start, tan.blocks["q"].stop)
    iv = np.arange(tan.blocks["velocity"].start, tan.blocks["velocity"].stop)
    assert np.array_equal(tan.T[np.ix_(velocity_indices(coulomb), iv)], np.eye(nv))
    iN = np.arange(tan.blocks["N_hat"].start, tan.blocks["N_hat"].stop)
    fingers_z = np.concatenate([iq, iv[:13], iN])

    f_ref, sl = _reference(coulomb, p)
    order = np.concatenate([np.arange(13)[sl[f]] for f in FINGERS])  # ours → the URDF's
    m2u = np.concatenate([order, 13 + order, 26 + np.arange(9)])
    z0 = np.concatenate([x[coulomb.state[f"{f}.{b}"].slice] for b in ("q", "qd", "N_hat")
                         for f in FINGERS])
    zp = np.empty(35)
    zp[m2u] = z0
    h = 1e-6
    J_ref = np.empty((35, 35))
    for k in range(35):
        e = np.zeros(35)
        e[k] = h * max(1.0, abs(zp[k]))
        J_ref[:, k] = (f_ref(zp + e) - f_ref(zp - e)) / (2 * e[k])
    J_ref = J_ref[np.ix_(m2u, m2u)]   # in the model's order
    J_got = lin.J[np.ix_(fingers_z, fingers_z)]
    for rows in (slice(0, 13), slice(13, 26), slice(26, 35)):
        scale = np.abs(J_ref[rows]).max()
        err = np.abs(J_got[rows] - J_ref[rows]).max()
        assert err <= 1e-7 * scale, (rows, err, scale)
    io = np.arange(tan.blocks["object"].start, tan.blocks["object"].stop)
    J_obj = lin.J[np.ix_(np.concatenate([io, iv[13:]]), np.concatenate([io, iv[13:]]))]
    want = np.block([[np.zeros((6, 6)), np.eye(6)], [np.zeros((6, 12))]])
    assert np.abs(J_obj - want).max() <= 1e-12
    assert np.abs(lin.J[np.ix_(fingers_z, np.concatenate([io, iv[13:]]))]).max() == 0.0


def test_a_separated_sample_is_linearised_in_its_modes(tmp_path):
    """A push of 0.5 m/s along +Y under μ = 2: at 4 ms the index and the thumb are off the
    box and the middle sticks (the run's own modes, checked). stability linearises there with
    those two contacts' rows released: nz = 13 joints + 6 box + (19 − 2) velocities + 9 N̂
    = 45 (41 when all stick). Newton's equilibrium in those modes is not one: with nothing
    to press on, each free tip's spring (34) pulls it into the box (Δr > 0), which the report
    says."""
    over = {"contact.model": "coulomb", "contact.mu_static": 2.0, "object.xd0": [0.0, 0.5, 0.0]}
    res = simulate(tf_params.from_dict(overrides=over), 0.006)
    k = int(np.argmin(np.abs(res.t - 0.004)))
    modes = {f: int(res.output(f"mode_{f}")[k]) for f in FINGERS}
    assert modes == {"index": 2, "middle": 0, "thumb": 2}
    results.write(res, tmp_path / "c", plots=False)
    d = stability(tmp_path / "c", time=0.004)
    assert d["contact"]["modes"] == {"index": "separated", "middle": "stick",
                                     "thumb": "separated"}
    assert len(d["eigenvalues"]) == 45 and len(d["blocks"]["velocity"]) == 17
    held = d["equilibrium"]["modes_hold"]
    assert not d["equilibrium"]["is_in_these_modes"]
    assert held["index"]["delta_r_m"] > 0 and held["thumb"]["delta_r_m"] > 0
    assert any("no equilibrium in these modes" in line and "index would penetrate" in line
               for line in summary_lines(d))
    assert (tmp_path / "c" / "stability.json").exists()
