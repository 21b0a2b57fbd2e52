"""Generated terms against hand-written ones (docs/model.md §3–§7), at random configurations.

Everything on the "hand" side is written from docs/model.md in NumPy from the kinematic
primitives (x_0j, J_0j, J_Ωj, R); the "generated" side is the compiled library.
Agreement is to rounding: 1e-12 relative to the size of the terms compared.
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import random_params, random_state
from tripfinger.config.state import R_from_quat

N_CONFIGS = 20
TOL = 1e-12


def _close(a, b, scale=None, tol=TOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = scale if scale is not None else max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    err = np.abs(a - b).max() / s
    assert err <= tol, f"relative difference {err:.3g} > {tol:g}"


@pytest.fixture(scope="module", params=["three_finger", "two_finger"])
def model_samples(request, model3, model2):
    """(model, samples) for each shipped model: random parameters and states."""
    model = model3 if request.param == "three_finger" else model2
    rng = np.random.default_rng(7 if model.adaptive else 8)
    out = []
    for _ in range(N_CONFIGS):
        prm = random_params(rng, fingers=len(model.fingers))
        x, p = random_state(model, prm, rng, consistent=False)
        kin = model.kinematics(x, p)
        terms = {k: np.asarray(v) for k, v in model.function("terms").call({"x": x, "p": p}).items()}
        y = model.outputs_of(x, p)
        out.append((prm, x, p, kin, terms, y))
    return model, out


def _out(model, y, name):
    return y[model.outputs[name].slice]


def hand_rows(model, prm, x, kin, y):
    """docs/model.md §4's six rows, typed in from the document (the generated ones are derived)."""
    R = R_from_quat(x[model.state["object.quat"].slice])
    rX, rY, rZ = R[:, 0], R[:, 1], R[:, 2]
    o = prm.object.shape
    nv = sum(model.dof.values()) + 6
    rows = []
    col = 0
    cols = {}
    for f in model.fingers:
        cols[f] = slice(col, col + model.dof[f])
        col += model.dof[f]
    g = lambda n: float(_out(model, y, n)[0])  # noqa: E731
    spec = {
        "index": lambda: [(-1, rZ, rY, -rY, (g("Z_index"), 0, -o.D_i)),
                          (+1, rY, rZ, -rZ, (-g("Y_index"), o.D_i, 0))],
        "middle": lambda: [(+1, rZ, rX, -rX, (0, -g("Z_middle"), o.W_m)),
                           (-1, rX, rZ, -rZ, (-o.W_m, g("X_middle"), 0))],
        "thumb": lambda: [(-1, rZ, rX, -rX, (0, -g("Z_thumb"), -o.W_t)),
                          (+1, rX, rZ, -rZ, (o.W_t, g("X_thumb"), 0))],
    }
    for f in model.fingers:
        r = prm.finger(f).r
        dr = g(f"delta_r_{f}")
        for sign, a_Omega, a_0, row_x, row_w in spec[f]():
            row = np.zeros(nv)
            row[cols[f]] = sign * (r - dr) * a_Omega @ kin[f"JOmega_{f}"] + a_0 @ kin[f"J0_{f}"]
            row[nv - 6:nv - 3] = row_x
            row[nv - 3:] = row_w
            rows.append(row)
    return np.array(rows)


def test_pfaffian_rows_match_design(model_samples):
    """Each rolling row of both models (three fingers: six; the pair: four)."""
    model, samples = model_samples
    for prm, x, p, kin, terms, y in samples:
        A = kin["A"]
        hand = hand_rows(model, prm, x, kin, y)
        for i, name in enumerate(model.manifest["constraints"]):
            _close(A[i], hand[i], scale=np.abs(A).max())


def test_rows_mean_no_slip(model_samples):
    """A·v = tangential velocity of the fingertip's material point at the contact centre minus
    the object's material point there, from rigid-body kinematics alone."""
    from tripfinger.config.state import velocity_indices
    model3, samples = model_samples
    for prm, x, p, kin, terms, y in samples:
        R = R_from_quat(x[model3.state["object.quat"].slice])
        xo = x[model3.state["object.x"].slice]
        v_obj = x[model3.state["object.xd"].slice]
        omega_obj = R @ x[model3.state["object.w"].slice]
        slips = []
        for f, face in zip(model3.fingers, model3.manifest["fingers"]):
            fc = face["face"]
            n_out = fc["sign"] * R[:, "XYZ".index(fc["normal"])]
            x0 = kin[f"x0_{f}"].ravel()
            qd = x[model3.state[f"{f}.qd"].slice]
            dr = float(_out(model3, y, f"delta_r_{f}")[0])
            c = x0 - (prm.finger(f).r - dr) * n_out
            v_tip = kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, c - x0)
            v_body = v_obj + np.cross(omega_obj, c - xo)
            for a in fc["tangents"]:
                slips.append(R[:, "XYZ".index(a)] @ (v_tip - v_body))
        Av = kin["A"] @ x[velocity_indices(model3)]
        _close(Av, slips, scale=np.abs(x[velocity_indices(model3)]).max() * 0.1)


def test_object_force_directions_and_moment_arms(model3):
    """(29) and (30): with twist damping off, the object's generalized contact force is
    Σ f_j (outward normal) in world axes and Σ f_j × (docs/model.md §5's arms) in object axes."""
    rng = np.random.default_rng(11)
    for _ in range(N_CONFIGS):
        prm = random_params(rng)
        prm = prm.with_values(**{f"{f}.eta": 0.0 for f in ("index", "middle", "thumb")})
        x, p = random_state(model3, prm, rng, consistent=False)
        t = {k: np.asarray(v) for k, v in model3.function("terms").call({"x": x, "p": p}).items()}
        y = model3.outputs_of(x, p)
        R = R_from_quat(x[model3.state["object.quat"].slice])
        nq = sum(model3.dof.values())
        gen = (t["potential_force"] + t["damping"]).ravel()[nq:]
        # remove gravity's share: −m g on x, nothing on w
        gen[:3] += prm.object.m * np.asarray(prm.block("model.gravity"))
        f = {n: float(_out(model3, y, f"f_{n}")[0]) for n in model3.fingers}
        g = lambda n: float(_out(model3, y, n)[0])  # noqa: E731
        force = f["index"] * R[:, 0] + f["middle"] * R[:, 1] - f["thumb"] * R[:, 1]
        torque = (np.array([0, g("Z_index"), -g("Y_index")]) * f["index"]
                  + np.array([-g("Z_middle"), 0, g("X_middle")]) * f["middle"]
                  + np.array([g("Z_thumb"), 0, -g("X_thumb")]) * f["thumb"])
        _close(gen[:3], force)
        _close(gen[3:], torque, scale=np.abs(torque).max())


def test_spring_potential_gradient(model_samples):
    """∂φ/∂q_j = (f_d/Σr) J_0jᵀ (x_0j − x_M) (three fingers; the pair: x_M → the other
    fingertip's centre), and the controller's (1) is its negative."""
    model3, samples = model_samples
    for prm, x, p, kin, terms, y in samples:
        x_M = sum(kin[f"x0_{f}"].ravel() for f in model3.fingers) / 3
        gain = prm.block("control.f_d") / sum(prm.finger(f).r for f in model3.fingers)
        for f in model3.fingers:
            if not model3.adaptive:
                x_M = next(kin[f"x0_{g}"].ravel() for g in model3.fingers if g != f)
            hand = gain * kin[f"J0_{f}"].T @ (kin[f"x0_{f}"].ravel() - x_M)
            _close(terms[f"grad_phi_{f}"].ravel(), hand)
            _close(terms[f"u_spring_{f}"].ravel(), -hand)


def test_inertia_matrices_spd(model_samples):
    model3, samples = model_samples
    for prm, x, p, kin, terms, y in samples:
        for f in model3.fingers:
            H = kin[f"H_{f}"]
            _close(H, H.T)
            assert np.linalg.eigvalsh(H).min() > 0


def test_coriolis_skew_symmetry(model_samples):
    """Ḣ_j − 2 Cor_j is skew-symmetric for the Christoffel-symbol Coriolis matrix, and
    Cor_j q̇_j is the generated bias force."""
    model3, samples = model_samples
    for prm, x, p, kin, terms, y in samples:
        nq = 0
        for f in model3.fingers:
            n = model3.dof[f]
            S = terms[f"dH_dt_{f}"] - 2 * terms[f"Cor_{f}"]
            scale = np.abs(terms[f"dH_dt_{f}"]).max()
            _close(S + S.T, np.zeros_like(S), scale=scale)
            qd = x[model3.state[f"{f}.qd"].slice]
            _close(terms[f"Cor_{f}"] @ qd, terms["bias"].ravel()[nq:nq + n])
            nq += n


@pytest.mark.pin
def test_table1_initial_contacts(model3, table1):
    """docs/model.md §2: 0 < Δr_j < r with (0.205, 0.219, 0.188) mm and contact coordinates
    (−6.20, 2.32, −5.00, 5.95, −5.00, −0.26) mm (printed to 3 digits: compared to ±0.5 in
    the last printed digit)."""
    from tripfinger.config import params as tp
    from tripfinger.config.state import config_state
    x = config_state(model3, table1)
    p = tp.pack(table1, model3.manifest)
    y = model3.outputs_of(x, p)
    dr = [float(_out(model3, y, f"delta_r_{f}")[0]) for f in ("index", "middle", "thumb")]
    np.testing.assert_allclose(np.array(dr) * 1e3, [0.205, 0.219, 0.188], atol=0.0005)
    assert all(0 < d < table1.finger(f).r for d, f in zip(dr, ("index", "middle", "thumb")))
    coords = [float(_out(model3, y, n)[0]) * 1e3 for n in
              ("Y_index", "Z_index", "X_middle", "Z_middle", "X_thumb", "Z_thumb")]
    np.testing.assert_allclose(coords, [-6.20, 2.32, -5.00, 5.95, -5.00, -0.26], atol=0.005)
    g = np.asarray(model3.function("validity")(x, p)).ravel()
    assert (g > 0).all()
