"""Fingers of any joint count through the whole runtime: examples/hands/one_two.toml (a
1-joint and a 2-joint finger, format 2) derives, simulates, and is analysed by `stability`
and `tune`, with nothing about its links typed in tripfinger/ (its parameters are the
manifest's blocks). Deriving and compiling the 1-/2-joint hand takes about 15 s (30 s on a
loaded machine): its run is the fast check; stability and tune on it (another minute) and
the 5- and 6-joint hand (examples/hands/five_six.toml, two to three minutes to derive) are
`slow`.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tripfinger.commands import cli
from tripfinger.config import params as tp
from tripfinger.compiled.model import load
from tripfinger.run.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


def _derive(tmp_path_factory, name):
    out = tmp_path_factory.mktemp("models") / name
    assert cli.main(["derive", "--hand", str(ROOT / "examples" / "hands" / f"{name}.toml"),
                     "--out", str(out), "-q"]) == 0
    return load(out)


@pytest.fixture(scope="module")
def one_two(tmp_path_factory):
    return _derive(tmp_path_factory, "one_two")


def _at_rest_checks(model, res):
    """A settled grasp of two opposed fingers: the certificate passes, and the object, at rest
    without gravity, is in force balance, so the two normal forces along ±r_Y are equal and the
    net contact force (normals and the rolling rows' tangential forces) vanishes."""
    assert res.status == "success" and res.certificate.passed
    assert res.speed[-1] < 1e-6
    y = res.y[-1]
    f = {n: y[model.outputs[f"f_{n}"].offset] for n in model.fingers}
    a, b = model.fingers
    # |v| < 1e-6: the object's acceleration m|ẍ| is far below f·1e-6; the balance holds to
    # the integrator's tolerance (rtol 1e-8) times the force.
    assert f[a] > 0.1 and f[a] == pytest.approx(f[b], rel=1e-6)
    return f


def test_one_and_two_joint_fingers_derive_and_simulate(one_two):
    """The manifest has the chain's DOFs and no link parameters; the run settles."""
    assert one_two.dof == {"one": 1, "two": 2}
    names = {b["name"] for b in one_two.manifest["parameters"]["layout"]}
    assert not any(n.split(".")[1] in ("l", "lg", "m", "root") or n.split(".")[1][:1] == "I"
                   for n in names if n.split(".")[0] in ("one", "two"))
    P = tp.from_dict({"model": {"name": str(one_two.dir)}})
    assert P.finger("one").C == ((1.5e-3,),) and P.finger("two").q0 == (0.55156453, -0.76193731)
    res = simulate(P, t_end=3.0)
    _at_rest_checks(one_two, res)


@pytest.mark.slow
def test_one_two_stability_and_tune(one_two, tmp_path):
    """`tripfinger stability` on the settled run: the equilibrium manifold's zero eigenvalues as
    predicted and a positive slowest decay rate; `tripfinger tune` runs on the same model and
    moves the damping scale inside its bounds."""
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(one_two.dir), "--t-end", "3", "--out", str(run),
                     "-q"]) == 0
    assert cli.main(["stability", str(run), "-q"]) == 0
    st = json.loads((run / "stability.json").read_text())
    assert st["model"] == "one_two" and st["n_zero"] == st["n_zero_predicted"]
    assert st["slowest_decay_rate"] > 0 and st["equilibrium"]["converged"]
    out = tmp_path / "tune"
    assert cli.main(["tune", "--set", f"model.name={one_two.dir}", "--param", "scale.C=0.5:2",
                     "--t-settle", "4", "--out", str(out), "-q"]) == 0
    tn = json.loads((out / "tune.json").read_text())
    theta = tn["tuned"]["theta"]["scale.C"]
    assert 0.5 <= theta <= 2 and tn["tuned"]["status"] == "success"
    assert tn["base"]["rate"] == pytest.approx(st["slowest_decay_rate"], rel=1e-6)


@pytest.mark.slow
def test_five_and_six_joint_fingers(tmp_path_factory, tmp_path):
    """A 5- and a 6-joint finger (joints about x, y and z, a quarter-turn origin rotation, a
    full inertia tensor) derive, simulate to rest, and `stability` analyses the end state.
    This grasp settles slowly: |v| = 2.0e-3 at 3 s, falling about e-fold per 1.9 s (0.52 1/s),
    so |v| < 1e-6 (the rest the balance checks need) comes after about 18 s: 20 s are run."""
    model = _derive(tmp_path_factory, "five_six")
    assert model.dof == {"five": 5, "six": 6}
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(model.dir), "--t-end", "20", "--out", str(run),
                     "-q"]) == 0
    from tripfinger.storage import results
    _at_rest_checks(model, results.load(run))
    assert cli.main(["stability", str(run), "-q"]) == 0
    st = json.loads((run / "stability.json").read_text())
    assert st["n_zero"] == st["n_zero_predicted"] and st["slowest_decay_rate"] > 0
    # the initial grasp by inverse kinematics: a contact moved on the face, deeper Δr
    P = tp.from_dict({"model": {"name": str(model.dir)}},
                     {"grasp.delta_r": 8e-4, "grasp.five": [1e-3, 2e-3]})
    assert all(g.residual < 1e-12 for g in P.grasp.fingers)
    assert simulate(P, t_end=0.2).status == "success"


# ---------------------------------------------------------------- the top and bottom faces

def _skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def rolling_by_hand(R, x, x0, J0, JO, r, n_obj, tangents_obj, D, cols, nq, nv):
    """A fingertip sphere (centre x0, radius r) pressed into the box face whose object-frame
    outward normal is n_obj, at distance D from the centre x (orientation R), written here
    from the geometry: the penetration Δr = r − (nᵀ(x0 − x) − D), n = R n_obj (the centre's
    height over the face plane is r − Δr); the contact centre p = x0 − (r − Δr) n, on the
    plane; and pure rolling, the tangential velocity of the fingertip's material point at p,
    J_0 q̇ + Ω × (p − x0) with Ω = J_Ω q̇, equal to the object's, ẋ + (R w) × (p − x), along
    each face tangent t = R t_obj. Returns (Δr, p, rows of v = (q̇..., ẋ, w)); the finger's
    q̇ are v[cols]."""
    n = R @ n_obj
    dr = r - (n @ (x0 - x) - D)
    rho = r - dr
    p = x0 - rho * n
    rows = np.zeros((2, nv))
    for k, t_obj in enumerate(tangents_obj):
        t = R @ t_obj
        rows[k, cols] = t @ (J0 + rho * _skew(n) @ JO)
        rows[k, nq:nq + 3] = -t
        rows[k, nq + 3:nq + 6] = t @ _skew(p - x) @ R
    return dr, p, rows


def box_face(P, name):
    """A box face by name: (outward normal, tangents in the hand file's order, distance from
    the centre), object frame (docs/model.md §1: the top and bottom at ±h/2)."""
    e_x, e_y, e_z = np.eye(3)
    D = {k: float(P.object.block(k)) for k in ("D_i", "d", "W_m", "W_t", "h")}
    return {"+X": (e_x, (e_y, e_z), D["D_i"]), "-X": (-e_x, (e_y, e_z), D["d"]),
            "+Y": (e_y, (e_x, e_z), D["W_m"]), "-Y": (-e_y, (e_x, e_z), D["W_t"]),
            "+Z": (e_z, (e_x, e_y), D["h"] / 2), "-Z": (-e_z, (e_x, e_y), D["h"] / 2)}[name]


def _check_faces_by_hand(model, P, x, p):
    """The model's A, contact centres, frames and Δr outputs against rolling_by_hand. 1e-12
    relative: the same products in float64 in another order (A's entries ~ |J_0| ~ 0.1)."""
    from tripfinger.analysis.grasp import grasp_at
    kin = model.kinematics(x, p)
    g = grasp_at(model, x, p)
    y = model.outputs_of(x, p)
    R, xo = kin["R"], x[model.state["object.x"].slice]
    nq = sum(model.dof.values())
    col = 0
    for i, rec in enumerate(model.manifest["fingers"]):
        f, face = rec["name"], rec["face"]
        n_obj, (t_u, t_v), D = box_face(P, ("+" if face["sign"] > 0 else "-") + face["normal"])
        cols = slice(col, col + model.dof[f])
        col += model.dof[f]
        dr, pt, rows = rolling_by_hand(R, xo, kin[f"x0_{f}"].ravel(), kin[f"J0_{f}"],
                                       kin[f"JOmega_{f}"], P.finger(f).r, n_obj, (t_u, t_v), D,
                                       cols, nq, kin["A"].shape[1])
        A = kin["A"][2 * i:2 * i + 2]
        assert np.abs(A - rows).max() <= 1e-12 * np.abs(A).max(), f
        assert y[model.outputs[f"delta_r_{f}"].offset] == pytest.approx(dr, rel=0, abs=1e-15)
        np.testing.assert_allclose(g.points[i], pt, rtol=0, atol=1e-15)
        np.testing.assert_allclose(g.frames[i], np.column_stack([-R @ n_obj, R @ t_u, R @ t_v]),
                                   rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def one_two_z(tmp_path_factory):
    return _derive(tmp_path_factory, "one_two_z")


TURN = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])   # Rx(90°): +Y → +Z


def test_top_and_bottom_faces_by_hand(one_two, one_two_z):
    """examples/hands/one_two_z.toml's fingers on the box's +Z and −Z faces (at ±h/2), and
    one_two's on ±Y (the same formula, pinning its conventions): Δr, the contact centre, the
    contact frame and the rolling constraint rows A at random states against
    rolling_by_hand."""
    from conftest import random_state
    assert [f["face"]["normal"] + str(f["face"]["sign"]) for f in
            one_two_z.manifest["fingers"]] == ["Z1", "Z-1"]
    rng = np.random.default_rng(8)
    for model in (one_two, one_two_z):
        P = tp.from_dict({"model": {"name": str(model.dir)}})
        for _ in range(3):
            _check_faces_by_hand(model, P, *random_state(model, P, rng, consistent=False))


def test_top_and_bottom_faces_run_one_two_turned(one_two, one_two_z):
    """one_two_z is one_two turned a quarter turn about x around the box's centre c, box and
    all (no gravity): its run is one_two's, turned. The joint angles and contact forces equal
    one_two's, the object's centre is c + T (x − c) and its orientation T R Tᵀ, over 1 s of
    the grasp settling. Tolerance 1e-6 of each quantity's range: both runs are integrated to
    rtol 1e-8 with right-hand sides that differ by rounding (the turned coordinates), so
    their step sequences drift apart by about the local tolerance per step; a wrong face
    distance (h instead of h/2) or sign changes them at order one."""
    from tripfinger.config.state import R_from_quat
    P = tp.from_dict({"model": {"name": str(one_two.dir)}})
    Pz = tp.from_dict({"model": {"name": str(one_two_z.dir)}})
    a, b = simulate(P, t_end=1.0), simulate(Pz, t_end=1.0)
    assert a.status == b.status == "success" and b.certificate.passed
    assert np.array_equal(a.t, b.t)
    f_one = b.y[:, one_two_z.outputs["f_one"].offset]
    assert f_one[-1] > 10 * f_one[0]       # the grasp tightens: a real motion, not a rest
    c = np.asarray(P.object.x0)

    def close(u, v, what):
        assert np.abs(u - v).max() <= 1e-6 * max(np.abs(u).max(), 1e-3), what
    for f in one_two.fingers:
        sl = one_two.state[f"{f}.q"].slice
        close(a.x[:, sl], b.x[:, one_two_z.state[f"{f}.q"].slice], f"{f}.q")
        close(a.y[:, one_two.outputs[f"f_{f}"].offset],
              b.y[:, one_two_z.outputs[f"f_{f}"].offset], f"f_{f}")
    xs = one_two.state["object.x"].slice
    close(c + (a.x[:, xs] - c) @ TURN.T, b.x[:, one_two_z.state["object.x"].slice], "x")
    qs = one_two.state["object.quat"].slice
    for xa, xb in zip(a.x[::10], b.x[::10]):
        close(TURN @ R_from_quat(xa[qs]) @ TURN.T, R_from_quat(xb[qs]), "R")


SHARED = """format = 2
name = "shared"
controller = "tahara"
[finger_defaults]
r = 0.01
k = 3.0e5
xi = 500.0
eta = 0.1
Gamma_N = [1.0e-4, 1.0e-4, 1.0e-4]
C = [1.0e-3]
[[finger]]
name = "front"
q0 = [0.5]
tip = [0.0, 0.035, 0.0]
face = "+Z"
root = [0.008, -0.03, 0.095]
[[finger.joint]]
axis = [1.0, 0.0, 0.0]
mass = 0.03
com = [0.0, 0.02, 0.0]
inertia = [4e-6, 1e-6, 4e-6]
[[finger]]
name = "back"
q0 = [0.5]
tip = [0.0, 0.035, 0.0]
face = "+Z"
root = [-0.008, -0.03, 0.095]
root_rpy = [0.0, 0.0, 0.3]
[[finger.joint]]
axis = [0.6, 0.8, 0.0]
mass = 0.02
com = [0.0, 0.015, 0.001]
inertia = [3e-6, 1e-6, 3e-6]
[[finger]]
name = "below"
q0 = [0.5]
tip = [0.0, -0.03, 0.018]
face = "-Z"
root = [0.0, 0.03, 0.005]
[[finger.joint]]
axis = [0.0, 1.0, 0.0]
mass = 0.03
com = [0.0, 0.0, 0.02]
inertia = [4e-6, 4e-6, 1e-6]
[object]
D_i = 0.0175
d = 0.0175
W_m = 0.01
W_t = 0.01
h = 0.035
m = 0.05
I = [6.8e-6, 1.02e-5, 6.8e-6]
x0 = [0.0, 0.0, 0.05]
[control]
f_d = 1.0
[model]
alpha = 100.0
gravity = [0.0, 0.0, 0.0]
"""


def test_fingers_sharing_the_top_face_by_hand():
    """Two fingers on the +Z face and one on −Z (one joint each, general axes): the derived
    (SymPy, derive/contact.py and derive/constraints.py) penetrations and rolling rows of
    each finger are rolling_by_hand's at random configurations, each finger with its own
    contact on the shared face. 1e-12 relative, as above."""
    import sympy as sp
    from derive import hand as hd
    from derive.constraints import pfaffian, rolling_rows
    from derive.contact import face_frame, finger_contact
    from derive.kinematics import finger_kinematics
    from derive.parameters import hand_parameters
    from derive.state import make_state
    from scipy.spatial.transform import Rotation
    from test_pinocchio import _defaults
    hand = hd.parse_hand(SHARED)
    assert [f.face for f in hand.fingers[:2]] == [hd.BOX_FACES["+Z"]] * 2
    P, s = hand_parameters(hand), make_state(hand)
    values = _defaults(P)
    kins = [finger_kinematics(f, s.fingers[f.name].q, P) for f in hand.fingers]
    cons = [finger_contact(k, s, P) for k in kins]
    A = pfaffian([row for k, c in zip(kins, cons) for row in rolling_rows(k, c, s)], s)
    exprs = [A] + [e for k, c in zip(kins, cons) for e in (c.delta_r, k.x_0, k.J_0, k.J_Omega)]
    fn = sp.lambdify(s.config + list(values), exprs, modules="numpy")
    frames = [face_frame(f, P) for f in hand.fingers]
    h = values[P["object.h"].scalar]
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-1, 1, 3)
        x = np.array([0.0, 0.0, 0.05]) + rng.uniform(-1e-3, 1e-3, 3)
        R = Rotation.from_rotvec(rng.normal(0, 0.1, 3)).as_matrix()
        A_num, *rest = fn(*q, *x, *R.ravel(), *values.values())
        for i, f in enumerate(hand.fingers):
            dr, x0, J0, JO = (np.array(v, float) for v in rest[4 * i:4 * i + 4])
            n_obj = np.array(frames[i].normal, float).ravel()
            t_obj = [np.array(t, float).ravel() for t in frames[i].tangents]
            mine, _, rows = rolling_by_hand(R, x, x0.ravel(), J0, JO, 0.01, n_obj, t_obj,
                                            h / 2, slice(i, i + 1), 3, 9)
            assert float(dr) == pytest.approx(mine, rel=0, abs=1e-15)
            block = np.array(A_num, float)[2 * i:2 * i + 2]
            assert np.abs(block - rows).max() <= 1e-12 * np.abs(block).max(), f.name


def test_initial_grasp_on_the_top_and_bottom_faces(one_two_z):
    """[grasp] by inverse kinematics on ±Z: finger two's contact centre moved 2 mm along
    the bottom face's Y (its joints turn about x: it cannot move along X) at q0's 0.5 mm
    penetration, finger one (one joint) left at q0; reached (the model's Δr output, the tip
    centre, and rolling_by_hand's rows at that state)."""
    from tripfinger.config.state import initial_state
    P = tp.from_dict({"model": {"name": str(one_two_z.dir)}},
                     {"grasp.two": [0.0, 2e-3]})
    assert all(g.residual < 1e-12 for g in P.grasp.fingers)
    from tripfinger.config.paramtypes import pack
    x = initial_state(one_two_z, P).x
    p = pack(P, one_two_z.manifest)
    y = one_two_z.outputs_of(x, p)
    P0 = tp.from_dict({"model": {"name": str(one_two_z.dir)}})
    y0 = one_two_z.outputs_of(initial_state(one_two_z, P0).x, p)
    assert y0[one_two_z.outputs["delta_r_two"].offset] == pytest.approx(5e-4, rel=1e-6)
    for f in one_two_z.fingers:          # the penetrations q0 gives, kept
        k = one_two_z.outputs[f"delta_r_{f}"].offset
        assert y[k] == pytest.approx(y0[k], rel=0, abs=1e-12)
    kin = one_two_z.kinematics(x, p)
    assert (kin["x0_two"].ravel() - x[one_two_z.state["object.x"].slice])[1] == pytest.approx(
        2e-3, abs=1e-12)                 # R = I at the start: the tip centre is 2 mm along Y
    _check_faces_by_hand(one_two_z, P, x, p)


def test_top_and_bottom_faces_from_the_cli(one_two_z, tmp_path):
    """`simulate` and `animate` on the ±Z hand (1- and 2-joint fingers: the scene draws a
    finger's tip from its last link point, whatever its link count)."""
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(one_two_z.dir), "--t-end", "0.3", "--out",
                     str(run), "-q"]) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "success"
    assert cli.main(["animate", str(run), "--every", "100", "-q"]) == 0
    assert (run / "fig5_poses.png").stat().st_size > 0


# ---------------------------------------------------------------- sweeps on any hand

def _sweep(model, tmp_path, axes: str, name="sweep"):
    """`tripfinger sweep` of `model` over `axes` (TOML lines of [axes]), 0.2 s runs; its runs
    table."""
    import pandas as pd
    spec = tmp_path / f"{name}.toml"
    spec.write_text(f"t_end = 0.2\n[axes]\n{axes}\n")
    out = tmp_path / name
    assert cli.main(["sweep", "--config", str(spec), "--model", str(model.dir), "--out",
                     str(out), "--workers", "1", "-q"]) == 0
    return pd.read_parquet(out / "runs.parquet")


def test_sweep_over_a_derived_hands_own_keys(one_two, tmp_path):
    """A sweep of a derived hand may vary its own fingers' parameters (`two.k`: a key no
    shipped model has): two runs, each with its value, both succeed. A box-size axis keeps
    the grasp by inverse kinematics for the hand's own fingers: one_two's one-joint finger
    cannot follow a wider box, which is a row classified unreachable naming it."""
    runs = _sweep(one_two, tmp_path, '"two.k" = [2.0e5, 3.0e5]')
    assert list(runs["status"]) == ["success"] * 2
    assert list(runs["two.k"]) == [2.0e5, 3.0e5]
    # a stiffer fingertip two presses less deep: a run of its own each
    assert runs["delta_r_two_final"][0] > runs["delta_r_two_final"][1]
    wider = _sweep(one_two, tmp_path, '"box.width" = [0.021]', "wider")
    assert list(wider["class"]) == ["unreachable"] and "one:" in wider["message"][0]


@pytest.mark.slow
def test_two_and_five_joint_fingers_from_the_cli(tmp_path_factory, tmp_path):
    """examples/hands/two_five.toml (a 2- and a 5-joint finger) derives, and `simulate`,
    `stability`, `tune` and a two-run `sweep` (a finger's own key, a geometry axis) run on it
    from the command line."""
    model = _derive(tmp_path_factory, "two_five")
    assert model.dof == {"five": 5, "two": 2}
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(model.dir), "--t-end", "3", "--out", str(run),
                     "-q"]) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "success" and summary["certificate"]["passed"]
    # Still settling at 3 s (its slowest mode decays at about 0.2 /s): stability finds the
    # equilibrium by Newton from there.
    assert cli.main(["stability", str(run), "-q"]) == 0
    st = json.loads((run / "stability.json").read_text())
    assert st["model"] == "two_five" and st["equilibrium"]["converged"]
    assert st["equilibrium"]["residual_max_vdot"] < 1e-6
    out = tmp_path / "tune"
    assert cli.main(["tune", "--set", f"model.name={model.dir}", "--param", "scale.C=0.5:2",
                     "--t-settle", "4", "--out", str(out), "-q"]) == 0
    tn = json.loads((out / "tune.json").read_text())
    assert tn["tuned"]["status"] == "success" and 0.5 <= tn["tuned"]["theta"]["scale.C"] <= 2
    runs = _sweep(model, tmp_path, '"five.k" = [2.0e5, 3.0e5]\n"box.width" = [0.021]')
    assert list(runs["status"]) == ["success"] * 2       # five and two both follow the box
    assert runs["delta_r_five_initial"].tolist() == pytest.approx([5e-4] * 2, rel=1e-6)
    assert {"f_five_final", "f_two_final", "delta_r_five_final"} <= set(runs.columns)
