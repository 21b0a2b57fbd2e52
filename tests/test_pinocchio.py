"""The derived finger dynamics against Pinocchio (the `pin` package) on the URDF that
`tripfinger hand export --urdf` writes: mass matrix H_j, bias forces (Coriolis and
centrifugal: Ḣq̇ − ½∂(q̇ᵀHq̇)/∂q from the Lagrangian and the Newton–Euler recursion the
generated code uses), gravity torques ∂V_g/∂q, fingertip centres x_0j and their
Jacobians J_0j, J_Ωj, at random states.

- the shipped models: the compiled library (kinematics and terms functions), its parameter
  defaults written into the URDF;
- the example hands and random hands (1-3 joints with random origins, rotations, axes,
  masses, centres of mass, inertias and inertial frames; 4-8 joints in a slow test): the SymPy
  derivation (derive/kinematics.py) evaluated with lambdify.

Tolerance: both sides evaluate the same rigid-body quantities in float64 by different
operation orders (products of up to 8 rotations, sums over links), so they agree to a few
hundred ulps of the largest entry compared: 1e-12 relative to it. Where a term vanishes
(the bias of a 1-joint finger) its rounding is compared with the size it has elsewhere:
|H| |q̇|² for the bias (∂H/∂q ~ H per radian), |H| |g| / L for gravity (H ~ m L², L = 5 cm).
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

from derive import hand as hd  # noqa: E402
from derive.chain import Chain, Joint, Link  # noqa: E402
from derive.kinematics import bias_forces, finger_kinematics, newton_euler_bias  # noqa: E402
from derive.parameters import hand_parameters  # noqa: E402
from derive.handfile import finger_chain  # noqa: E402
from derive.urdf import hand_urdf, tip_link  # noqa: E402

TOL = 1e-12
G = np.array([0.3, -1.2, -9.81])   # a gravity vector with every component non-zero


def _close(a, b, what, floor=1e-300):
    """|a − b| <= TOL times the larger entry (or `floor`, the size such a term has where it
    happens to vanish: a 1-joint finger's bias is zero, its rounding is not)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(a).max(), np.abs(b).max(), floor)
    err = np.abs(a - b).max() / scale
    assert err <= TOL, f"{what}: relative difference {err:.3g} > {TOL:g}"


def _floors(H, v):
    h = np.abs(H).max()
    return {"bias": h * np.abs(v).max() ** 2, "gravity": h * np.linalg.norm(G) / 0.05}


def _pin_model(hand):
    model = pin.buildModelFromXML(hand_urdf(hand))
    return model, model.createData()


def _pin_finger(model, data, finger, q_all, v_all, dof_slice):
    """Pinocchio's H, bias, gravity torque, tip centre, J_0 and J_Ω for one finger."""
    M = pin.crba(model, data, q_all)
    M = np.triu(M) + np.triu(M, 1).T
    model.gravity.linear = np.zeros(3)
    bias = pin.rnea(model, data, q_all, v_all, np.zeros(model.nv))
    model.gravity.linear = G
    grav = pin.computeGeneralizedGravity(model, data, q_all)
    fid = model.getFrameId(tip_link(finger))
    pin.forwardKinematics(model, data, q_all)
    pin.updateFramePlacements(model, data)
    tip = data.oMf[fid].translation.copy()
    J = pin.computeFrameJacobian(model, data, q_all, fid, pin.LOCAL_WORLD_ALIGNED)
    s = dof_slice
    return M[s, s], bias[s], grav[s], tip, J[:3, s], J[3:, s]


def _slices(hand, model):
    """Each finger's slice of Pinocchio's q (its joints in the URDF tree's order)."""
    out = {}
    for f in hand.fingers:
        k = model.joints[model.getJointId(f"{f.name}_{finger_chain(f).joints[0].name}")].idx_q
        out[f.name] = slice(k, k + f.dof)
    return out


def _derived(finger, P, values):
    """The SymPy derivation of one finger as a numeric function of (q, q̇)."""
    q = sp.Matrix(sp.symbols(f"q0:{finger.dof}", real=True))
    qd = sp.Matrix(sp.symbols(f"qd0:{finger.dof}", real=True))
    kin = finger_kinematics(finger, q, P)
    g = sp.Matrix(sp.symbols("g0:3", real=True))
    V_g = -sum(((m * g.T * c)[0, 0] for m, c in zip(kin.masses, kin.mass_centres)),
               sp.Integer(0))
    grav = sp.Matrix([V_g]).jacobian(q).T
    exprs = [kin.H, bias_forces(kin.H, q, qd), grav, kin.x_0, kin.J_0, kin.J_Omega,
             newton_euler_bias(kin, qd)]
    syms = list(q) + list(qd) + list(g) + list(values)
    f = sp.lambdify(syms, exprs, modules="numpy", cse=True)
    return lambda qv, qdv: [np.array(v, float) for v in f(*qv, *qdv, *G, *values.values())]


def _defaults(P):
    out = {}
    for b in P.blocks:
        d = b.default
        if len(b.shape) == 2 and np.ndim(d) == 1:
            d = np.diag(d)
        out.update(zip(b.symbols, np.ravel(np.array(d, float))))
    return out


def _check_symbolic(hand, rng, n_states=3):
    """The SymPy derivation of every finger of `hand` against Pinocchio at random states."""
    P = hand_parameters(hand)
    values = _defaults(P)
    model, data = _pin_model(hand)
    assert model.nq == model.nv == sum(f.dof for f in hand.fingers)
    sl = _slices(hand, model)
    derived = {f.name: _derived(f, P, values) for f in hand.fingers}
    for _ in range(n_states):
        q = rng.uniform(-np.pi, np.pi, model.nq)
        v = rng.normal(size=model.nv)
        for f in hand.fingers:
            mine = derived[f.name](q[sl[f.name]], v[sl[f.name]])
            theirs = _pin_finger(model, data, f.name, q, v, sl[f.name])
            floors = _floors(theirs[0], v[sl[f.name]])
            # the bias twice: from the Lagrangian (Ḣq̇ − ½∂(q̇ᵀHq̇)/∂q) and by Newton–Euler
            # (what the generated code uses)
            for what, a, b in zip(("H", "bias", "gravity", "x_0", "J_0", "J_Omega",
                                   "Newton-Euler bias"), mine, theirs + (theirs[1],)):
                _close(a.reshape(np.shape(b)), b, f"{hand.name}.{f.name} {what}",
                       floors.get(what.split()[-1], 1e-300))


# ---------------------------------------------------------------- random hands

def _random_rpy(rng):
    """Random angles, with an exact quarter turn or a zero now and then."""
    choice = rng.integers(3)
    if choice == 0:
        return (0.0, 0.0, 0.0)
    if choice == 1:
        return tuple(float(x) for x in rng.choice([0.0, np.pi / 2, -np.pi / 2, np.pi], 3))
    return tuple(float(x) for x in rng.uniform(-np.pi, np.pi, 3))


def _random_inertia(rng, mass):
    A = rng.normal(size=(3, 3))
    I = mass * 1e-4 * (A @ A.T + 0.1 * np.eye(3))
    return tuple(tuple(float(x) for x in row) for row in I)


def _random_axis(rng):
    if rng.integers(2):
        a = np.zeros(3)
        a[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return tuple(float(x) for x in a)
    a = rng.normal(size=3)
    return tuple(float(x) for x in a / np.linalg.norm(a))


def random_chain(rng, n):
    joints = []
    for k in range(n):
        mass = 0.0 if rng.random() < 0.15 else float(rng.uniform(0.005, 0.1))
        link = Link(mass, tuple(float(x) for x in rng.uniform(-0.03, 0.03, 3)),
                    _random_inertia(rng, mass), _random_rpy(rng))
        joints.append(Joint(f"j{k + 1}", tuple(float(x) for x in rng.uniform(-0.05, 0.05, 3)),
                            _random_rpy(rng), _random_axis(rng), link))
    return Chain(tuple(float(x) for x in rng.uniform(-0.05, 0.05, 3)), _random_rpy(rng),
                 tuple(joints), tuple(float(x) for x in rng.uniform(-0.03, 0.03, 3)),
                 (1.0, 0.0, 0.0))


def random_hand(rng, dofs):
    fingers = tuple(hd.Finger(name=f"f{i}", joints=(), link_axis="", face=hd.BOX_FACES["+X"],
                              root=ch.root, q0=(0.0,) * ch.dof, chain=ch,
                              defaults={"r": 0.01, "k": 1.0, "xi": 1.0, "eta": 1.0,
                                        "C": [1.0] * ch.dof, "Gamma_N": [1.0] * 3})
                    for i, ch in enumerate(random_chain(rng, n) for n in dofs))
    obj = {"D_i": 0.02, "d": 0.02, "W_m": 0.01, "W_t": 0.01, "h": 0.03, "m": 0.05,
           "I": [1e-5] * 3, "x0": [0.0] * 3}
    return hd.Hand(name="random", fingers=fingers, controller="tahara",
                   defaults={"object": obj, "control": {"f_d": 1.0},
                             "model": {"alpha": 1.0, "gravity": [0.0] * 3}})


@pytest.mark.parametrize("seed, dofs", [(1, (1, 2)), (2, (3, 1))])
def test_random_hands_match_pinocchio(seed, dofs):
    _check_symbolic(random_hand(np.random.default_rng(seed), dofs), np.random.default_rng(seed))


@pytest.mark.slow
@pytest.mark.parametrize("seed, dofs", [(3, (4, 1)), (5, (8, 1))])
def test_long_random_fingers_match_pinocchio(seed, dofs):
    _check_symbolic(random_hand(np.random.default_rng(seed), dofs), np.random.default_rng(seed))


# ---------------------------------------------------------------- shipped and example hands

EXAMPLES = ["one_two"]
LARGE_EXAMPLES = ["four_finger", "three_finger_format2", "five_six"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_hands_match_pinocchio(name):
    """Every example hand; the fast one here, the others (30-60 s of SymPy each) in
    test_large_example_hands_match_pinocchio."""
    _check_symbolic(hd.load_hand(ROOT / "examples" / "hands" / f"{name}.toml"),
                    np.random.default_rng(11), n_states=2)


@pytest.mark.slow
@pytest.mark.parametrize("name", LARGE_EXAMPLES)
def test_large_example_hands_match_pinocchio(name):
    hand = hd.load_hand(ROOT / "examples" / "hands" / f"{name}.toml")
    _check_symbolic(hand, np.random.default_rng(11), n_states=2)


@pytest.mark.parametrize("name", ["three_finger", "two_finger", "three_finger_polyhedron"])
def test_shipped_models_match_pinocchio(name):
    """The compiled library of each shipped model at random finger states: kinematics H_j,
    x_0j, J_0j, J_Ωj; terms' bias and (the difference of potential_force with gravity G and
    without) the gravity torques."""
    from tripfinger.config import params as tp
    from tripfinger.compiled.model import load
    from tripfinger.config.paramtypes import pack
    from tripfinger.config.state import config_state
    hand = hd.shipped(name)
    model = load(name)
    # k → 1e-12: the contact potential's gradient (large at random joint angles, where Δr is
    # far from its range) would swamp the gravity torque taken as a difference.
    P = tp.from_dict({"model": {"name": name}})
    P = P.with_values(**{f"{f.name}.k": 1e-12 for f in hand.fingers})
    x = config_state(model, P)
    p0 = pack(P, model.manifest)
    pg = pack(P.with_values(**{"model.gravity": list(G)}), model.manifest)
    pm, data = _pin_model(hand)
    sl = _slices(hand, pm)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, pm.nq)
        v = rng.normal(size=pm.nv)
        for f in hand.fingers:
            x[model.state[f"{f.name}.q"].slice] = q[sl[f.name]]
            x[model.state[f"{f.name}.qd"].slice] = v[sl[f.name]]
        kin = model.kinematics(x, p0)
        t0 = {k: np.asarray(a) for k, a in model.function("terms").call({"x": x, "p": p0}).items()}
        tg = {k: np.asarray(a) for k, a in model.function("terms").call({"x": x, "p": pg}).items()}
        k = 0
        for f in hand.fingers:
            H, bias, grav, tip, J0, JW = _pin_finger(pm, data, f.name, q, v, sl[f.name])
            rows = slice(k, k + f.dof)
            k += f.dof
            _close(kin[f"H_{f.name}"], H, f"{name}.{f.name} H")
            floors = _floors(H, v[sl[f.name]])
            _close(t0["bias"].ravel()[rows], bias, f"{name}.{f.name} bias", floors["bias"])
            _close((tg["potential_force"] - t0["potential_force"]).ravel()[rows], grav,
                   f"{name}.{f.name} gravity", floors["gravity"])
            _close(kin[f"x0_{f.name}"].ravel(), tip, f"{name}.{f.name} x_0")
            _close(kin[f"J0_{f.name}"], J0, f"{name}.{f.name} J_0")
            _close(kin[f"JOmega_{f.name}"], JW, f"{name}.{f.name} J_Omega")
