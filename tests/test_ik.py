"""Initial grasps by inverse kinematics (docs/model.md §9)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from docsgen.compare import assert_matches
from tripfinger.config import ik, params
from tripfinger.base.errors import ConfigError, InitialStateError, UnreachableGraspError
from tripfinger.compiled.model import load
from tripfinger.config.state import config_state

# Targets moved from Table I's contacts (≈ Y_i −6.2, Z_i 2.3, X_m −5.0, Z_m 5.9, X_t −5.0,
# Z_t −0.3 mm; Δr ≈ 0.2 mm): a few mm along the faces, Δr from 0.1 to 1 mm, the object
# turned by a few degrees and moved by a millimetre.
CASES = [
    dict(x=[0.005, 0.025, 0.085], rotvec=[0, 0, 0], index=[-0.004, 0.0], middle=[-0.002, 0.004],
         thumb=[-0.008, 0.002], delta_r=[1e-4, 5e-4, 1e-3]),
    dict(x=[0.006, 0.0245, 0.0855], rotvec=np.radians([3.0, -2.0, 4.0]).tolist(),
         index=[-0.007, 0.005], middle=[-0.006, 0.008], thumb=[-0.003, -0.003],
         delta_r=[1e-3, 1e-4, 3e-4]),
    dict(x=[0.004, 0.026, 0.084], rotvec=np.radians([-4.0, 3.0, -3.0]).tolist(),
         index=[-0.003, 0.006], middle=[-0.009, 0.001], thumb=[-0.001, 0.004],
         delta_r=[6e-4, 8e-4, 1e-4]),
]


def _contacts(model, P):
    """Δr_j and the contact coordinates of P's initial configuration, by the compiled outputs."""
    y = model.outputs_of(config_state(model, P), params.pack(P, model.manifest))
    out = {}
    for f in model.fingers:
        out[f] = (y[model.outputs[f"delta_r_{f}"].offset],
                  np.array([y[model.outputs[n].offset] for n in ik.faces(model)[f].coord_names]))
    return out


def _targets(model, P, case):
    R = Rotation.from_rotvec(case["rotvec"]).as_matrix()
    dr = dict(zip(("index", "middle", "thumb"), case["delta_r"]))
    face = ik.faces(model)
    return {f.name: ik.tip_target(face[f.name], case["x"], R,
                                  P.object.block(face[f.name].distance), f.r,
                                  np.array(case[f.name]), dr[f.name]) for f in P.hand}


@pytest.mark.parametrize("fingers", [3, 2])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_round_trip_reproduces_contacts_and_penetrations(case, fingers):
    c = CASES[case]
    P0 = params.from_dict(overrides={"fingers": fingers})
    model = load(P0.model_name)
    p = params.pack(P0, model.manifest)
    targets = _targets(model, P0, c)
    q_ref = {f.name: np.array(f.q0) for f in P0.hand}
    # A start that is not the answer: every joint 0.15 rad away from Table I's posture.
    start = {f: q + 0.15 for f, q in q_ref.items()}
    x = config_state(model, P0)
    for f, q in start.items():
        x[model.state[f"{f}.q"].slice] = q
    kin = model.kinematics(x, p)
    for f in targets:
        assert np.linalg.norm(kin[f"x0_{f}"].ravel() - targets[f]) > 5e-3
    sol = ik.solve(model, p, targets, q_ref, start)
    R = Rotation.from_rotvec(c["rotvec"]).as_matrix()
    P = params.replace(
        P0, hand=tuple(params.replace(f, q0=tuple(sol.q[f.name])) for f in P0.hand),
        object=params.replace(P0.object, x0=tuple(c["x"]), R0=tuple(map(tuple, R))))
    got = _contacts(model, P)
    dr = dict(zip(("index", "middle", "thumb"), c["delta_r"]))
    for f in model.fingers:
        assert abs(got[f][0] - dr[f]) < 1e-9, f
        np.testing.assert_allclose(got[f][1], c[f], rtol=0, atol=1e-9, err_msg=f)


@pytest.mark.parametrize("case", range(len(CASES)))
def test_config_grasp_round_trip(case):
    """The same through the configuration keys: params.with_values(**{"grasp.*": ...})."""
    c = CASES[case]
    P = params.table1().with_values(**{f"grasp.{k}": v for k, v in c.items()})
    model = load(P.model_name)
    got = _contacts(model, P)
    dr = dict(zip(("index", "middle", "thumb"), c["delta_r"]))
    for f in model.fingers:
        assert abs(got[f][0] - dr[f]) < 1e-9, f
        np.testing.assert_allclose(got[f][1], c[f], rtol=0, atol=1e-9, err_msg=f)
    np.testing.assert_allclose(P.object.x0, c["x"], rtol=0, atol=0)
    # the reference posture is recorded, and to_dict → from_dict reproduces the state exactly
    assert [g.q_ref for g in P.grasp.fingers] == [f.q0 for f in params.table1().hand]
    assert params.from_dict(P.to_dict()) == P


def test_solution_is_the_closest_posture():
    """min |q − q_ref|² s.t. x_0j(q) = target: compare with SLSQP on the compiled functions."""
    c = CASES[1]
    P0 = params.table1()
    model = load(P0.model_name)
    p = params.pack(P0, model.manifest)
    targets = _targets(model, P0, c)
    q_ref = {f.name: np.array(f.q0) for f in P0.hand}
    sol = ik.solve(model, p, targets, q_ref)
    x = config_state(model, P0)
    for f in targets:
        sl = model.state[f"{f}.q"].slice

        def tip(q, f=f, sl=sl):
            x[sl] = q
            k = model.kinematics(x, p)
            return k[f"x0_{f}"].ravel() - targets[f], k[f"J0_{f}"]

        ref = minimize(lambda q: np.sum((q - q_ref[f]) ** 2), q_ref[f] - 0.1,
                       jac=lambda q: 2 * (q - q_ref[f]), method="SLSQP",
                       constraints=[{"type": "eq", "fun": lambda q: tip(q)[0],
                                     "jac": lambda q: tip(q)[1]}],
                       options={"ftol": 1e-15, "maxiter": 500})
        assert ref.success, ref.message
        assert np.linalg.norm(tip(ref.x)[0]) < 1e-9
        ours = np.sum((sol.q[f] - q_ref[f]) ** 2)
        assert ours > 1e-4  # the target really moved the posture
        assert ours <= ref.fun * (1 + 1e-7), f
        np.testing.assert_allclose(sol.q[f], ref.x, atol=1e-5)
        assert sol.optimality[f] <= ik.TOL_Q


def test_table1_grasp_gives_table1_angles():
    """Asking for the grasp Table I already realises returns Table I's joint angles."""
    P0 = params.table1()
    g = ik.current_grasp(P0)
    P = P0.with_values(**{"grasp.delta_r": [g["delta_r"][f] for f in ("index", "middle",
                                                                      "thumb")]})
    for a, b in zip(P.hand, P0.hand):
        np.testing.assert_allclose(a.q0, b.q0, rtol=0, atol=1e-12)


def test_unreachable_names_finger_and_residual():
    with pytest.raises(UnreachableGraspError, match=r"index: fingertip centre misses its "
                       r"target by [0-9.]+ mm .*reaches 100 mm") as e:
        params.table1().with_values(**{"grasp.index": [0.0, 0.0],
                                       "grasp.x": [0.045, 0.02, 0.085],
                                       "grasp.R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    assert "\n" not in str(e.value)
    # the example message docs/README-sweep.md shows (docsgen/sources/sweeps.py, this grasp)
    assert_matches("sweeps", {"unreachable_message": str(e.value)})


def test_off_face_and_bad_penetration_are_initial_state_errors():
    with pytest.raises(InitialStateError, match="middle: contact centre off its face"):
        params.table1().with_values(**{"grasp.middle": [-0.03, 0.0]})
    with pytest.raises(InitialStateError, match="thumb: contact lost"):
        params.table1().with_values(**{"grasp.delta_r": [2e-4, 2e-4, -1e-4]})


@pytest.mark.parametrize("overrides, words", [
    ({"grasp.rotvex": [0, 0, 0]}, "did you mean 'grasp.rotvec'"),
    ({"grasp.R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "grasp.rotvec": [0, 0, 0]}, "both given"),
    ({"grasp.index": [0.0]}, "grasp.index = [0.0]: expected 2 numbers"),
    ({"grasp.delta_r": [1e-4, 2e-4]}, "expected one number (every finger) or 3"),
    ({"grasp.x": [0, 0, float("nan")]}, "grasp.x[2]"),
    ({"grasp.R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, "must be a rotation matrix"),
])
def test_bad_grasp_keys(overrides, words):
    with pytest.raises(ConfigError) as e:
        params.from_dict(overrides=overrides)
    assert words in str(e.value)


def test_toml_section_and_two_fingers_ignore_index():
    data = {"fingers": 2, "grasp": {"index": [0.0, 0.0], "delta_r": [1e-4, 3e-4, 4e-4],
                                    "rotvec": [0.0, 0.0, 0.03]}}
    P = params.from_dict(data)
    assert "two fingers: ignored grasp.index" in P.notes
    assert any("grasp.delta_r[0]" in n for n in P.notes)
    got = _contacts(load("two_finger"), P)
    assert abs(got["middle"][0] - 3e-4) < 1e-9 and abs(got["thumb"][0] - 4e-4) < 1e-9


def test_no_grasp_leaves_params_alone():
    P = params.table1()
    assert P.grasp is None and "grasp" not in P.to_dict()
    assert P.hand[0].q0 == (0.0, -0.91, -0.83, -0.25)


def test_grasp_state_is_consistent_and_simulates():
    from tripfinger.run.simulate import simulate
    P = params.table1().with_values(**{"grasp.x": [0.0055, 0.025, 0.085],
                                       "object.w0": [0.0, 0.0, 0.5]})
    x0 = ik.grasp_state(P)
    model = load(P.model_name)
    kin = model.kinematics(x0, params.pack(P, model.manifest))
    from tripfinger.config.state import velocity_indices
    v = x0[velocity_indices(model)]
    assert np.linalg.norm(v) > 0.1 and np.linalg.norm(kin["A"] @ v) < 1e-12
    r = simulate(P, t_end=0.05)
    assert r.status == "success", r.message
    np.testing.assert_allclose(r.state("object.x")[0], [0.0055, 0.025, 0.085], atol=0)


def test_nearly_stretched_finger_is_reached():
    """Object turned 0.4 rad about X: the middle finger nearly straight (docs/README-sweep.md).
    A plain nullspace-projected Newton step cycles here without reaching the target."""
    P = params.table1().with_values(**{"grasp.rotvec": [0.4, 0.0, 0.0]})
    model = load(P.model_name)
    want = ik.current_grasp(params.table1())
    got = _contacts(model, P)
    for f in model.fingers:
        assert abs(got[f][0] - want["delta_r"][f]) < 1e-9, f
        np.testing.assert_allclose(got[f][1], want[f], rtol=0, atol=1e-9, err_msg=f)
    root = np.array(P.finger("middle").root)
    kin = model.kinematics(config_state(model, P), params.pack(P, model.manifest))
    reach = float(np.linalg.norm(kin["x0_middle"].ravel() - root))
    assert reach > 0.95 * sum(P.finger("middle").l)   # nearly straight
    # docs/README-sweep.md's "stretches the middle finger to … mm" (docsgen/sources/sweeps.py,
    # this tilt): the same IK, deterministic, to its stored tolerance (sweeps.json: 1e-9 mm)
    assert_matches("sweeps", {"stretch_mm": reach * 1e3})
