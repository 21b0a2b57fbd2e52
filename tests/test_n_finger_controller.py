"""The `tahara` controller for n fingers, (1), (32)–(34), against a transcription written
here: for hands of 2, 4 and 5 fingers (random 1-2 joint chains, random fingertip radii,
gains, f_d), at random states, the derived joint torques u_j and adaptive law dN̂_j/dt equal

    u_j     = −(f_d/Σr) J_0jᵀ (x_0j − x_M) − C_j q̇_j − (r_j f_d/(nΣr)) J_Ωjᵀ N̂_j   (1), (32), (34)
    dN̂_j/dt = (r_j f_d/(nΣr)) Γ_Nj⁻¹ J_Ωj q̇_j                                         (33)

with x_M = (1/n) Σ_j x_0j the centroid of the n fingertip centres, Σr over the n fingers, and
x_0j, J_0j, J_Ωj taken from Pinocchio on the hand's exported URDF (nothing of derive/ on this
side). A controller that kept the paper's 1/3 or a three-finger centroid fails for n ≠ 3.
Tolerance: float64 evaluations of the same products in other orders, 1e-12 relative to the
largest term (the spring, damping or adaptive part) of each finger.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
sp = pytest.importorskip("sympy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive.contact import finger_contact  # noqa: E402
from derive.controller import control  # noqa: E402
from derive.kinematics import finger_kinematics  # noqa: E402
from derive.parameters import hand_parameters  # noqa: E402
from derive.state import make_state  # noqa: E402
from derive.urdf import hand_urdf, tip_link  # noqa: E402
from test_pinocchio import random_hand  # noqa: E402

TOL = 1e-12


def _pin_tips(model, data, hand, q):
    """x_0j, J_0j, J_Ωj of every finger (Pinocchio, world-aligned frame at the tip)."""
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    out = {}
    for f in hand.fingers:
        first = model.getJointId(f"{f.name}_{f.chain.joints[0].name}")
        s = slice(model.joints[first].idx_q, model.joints[first].idx_q + f.dof)
        fid = model.getFrameId(tip_link(f.name))
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        out[f.name] = (s, data.oMf[fid].translation.copy(), J[:3, s], J[3:, s])
    return out


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("n, seed", [(2, 21), (4, 22), (5, 23)])
def test_controller_for_n_fingers(n, seed):
    rng = np.random.default_rng(seed)
    hand = random_hand(rng, tuple(int(k) for k in rng.integers(1, 3, n)))
    P = hand_parameters(hand)
    s = make_state(hand)
    kins = [finger_kinematics(f, s.fingers[f.name].q, P) for f in hand.fingers]
    contacts = [finger_contact(k, s, P) for k in kins]
    ctrl = control(hand, kins, contacts, s, P)
    names = [f.name for f in hand.fingers]
    args = [*s.q_all, *s.qd_all, *[x for f in names for x in s.fingers[f].N_hat], *P.symbols]
    exprs = [ctrl.u[f] for f in names] + [ctrl.N_hat_dot[f] for f in names]
    fn = sp.lambdify(args, exprs, modules="numpy", cse=True)
    model = pin.buildModelFromXML(hand_urdf(hand))
    data = model.createData()
    for _ in range(3):
        # random parameters: radii, f_d, C_j (SPD), Γ_Nj (SPD); the others do not enter
        vals = {"control.f_d": rng.uniform(0.5, 2.0)}
        r = {f: rng.uniform(0.005, 0.02) for f in names}
        for f in hand.fingers:
            vals[f"{f.name}.r"] = r[f.name]
            vals[f"{f.name}.C"] = _spd(rng, f.dof) * 1e-3
            vals[f"{f.name}.Gamma_N"] = _spd(rng, 3) * 1e-4
        p = []
        for b in P.blocks:
            v = vals.get(b.name)
            p.extend(np.ravel(v) if v is not None else np.ones(b.size))
        q = {f.name: rng.uniform(-np.pi, np.pi, f.dof) for f in hand.fingers}
        qd = {f.name: rng.normal(size=f.dof) for f in hand.fingers}
        N_hat = {f: rng.normal(size=3) * 1e-3 for f in names}
        got = fn(*np.concatenate([q[f] for f in names]), *np.concatenate([qd[f] for f in names]),
                 *np.concatenate([N_hat[f] for f in names]), *p)
        q_pin = np.zeros(model.nq)
        tips = _pin_tips(model, data, hand, q_pin)   # slices only
        for f in names:
            q_pin[tips[f][0]] = q[f]
        tips = _pin_tips(model, data, hand, q_pin)
        x_M = sum(tips[f][1] for f in names) / n
        sum_r = sum(r.values())
        f_d = vals["control.f_d"]
        for i, f in enumerate(names):
            _, x0, J0, JW = tips[f]
            Q = r[f] * f_d / (n * sum_r)
            spring = -(f_d / sum_r) * J0.T @ (x0 - x_M)
            damping = -vals[f"{f}.C"] @ qd[f]
            adaptive = -Q * JW.T @ N_hat[f]
            want_u = spring + damping + adaptive
            want_N = Q * np.linalg.solve(vals[f"{f}.Gamma_N"], JW @ qd[f])
            scale = max(np.abs(t).max() for t in (spring, damping, adaptive))
            assert np.abs(np.ravel(got[i]) - want_u).max() <= TOL * scale, (n, f, "u")
            assert np.abs(np.ravel(got[n + i]) - want_N).max() <= TOL * np.abs(want_N).max(), \
                (n, f, "N_hat_dot")
