"""Hand-file format 2 (general serial chains, derive/chain.py): the paper's hand written as
one derives the same kinematics as its format-1 file, its numbers stay exact, and a chain that
cannot be a finger is refused with one line."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive import hand as hd  # noqa: E402
from derive.kinematics import finger_kinematics  # noqa: E402
from derive.parameters import hand_parameters  # noqa: E402

FORMAT2 = ROOT / "examples" / "hands" / "three_finger_format2.toml"


def _numeric(kin, q, subs):
    """x_0, J_0, J_Ω, H and the dome axis (world) of one finger at joint angles `q`."""
    exprs = [kin.x_0, kin.J_0, kin.J_Omega, kin.H, kin.frames[-1] * kin.dome]
    syms = list(q[0]) + list(subs)
    f = sp.lambdify(syms, exprs, modules="numpy", cse=True)
    return [np.array(v, dtype=float) for v in f(*q[1], *subs.values())]


def _defaults(P):
    """Each parameter symbol with its hand-file default."""
    out = {}
    for b in P.blocks:
        vals = np.ravel(np.array(b.default if len(b.shape) < 2 or np.ndim(b.default) == 2
                                 else np.diag(b.default), dtype=float))
        out.update(zip(b.symbols, vals))
    return out


@pytest.mark.parametrize("finger", ["index", "thumb"])
def test_format2_paper_hand_has_format1_kinematics(finger):
    """At random joint angles the format-2 paper hand's tip, Jacobians, inertia matrix and dome
    axis equal the format-1 hand's with Table I's parameters substituted (1e-13: the same
    products in float64, summed in another order)."""
    h1, h2 = hd.shipped("three_finger"), hd.load_hand(FORMAT2)
    f1 = next(f for f in h1.fingers if f.name == finger)
    f2 = next(f for f in h2.fingers if f.name == finger)
    assert f2.chain is not None and f1.chain is None and f1.dof == f2.dof
    P1, P2 = hand_parameters(h1), hand_parameters(h2)
    assert f"{finger}.l" not in P2.by_name and f"{finger}.I1" not in P2.by_name
    q = sp.Matrix(sp.symbols(f"q0:{f1.dof}", real=True))
    k1, k2 = finger_kinematics(f1, q, P1), finger_kinematics(f2, q, P2)
    # Exact: the format-2 expressions hold no floating-point number, only rationals.
    assert not any(e.atoms(sp.Float) for e in (k2.x_0, k2.H, k2.J_Omega))
    rng = np.random.default_rng(7)
    for _ in range(3):
        qv = rng.uniform(-np.pi, np.pi, f1.dof)
        a = _numeric(k1, (q, qv), _defaults(P1))
        b = _numeric(k2, (q, qv), {})
        for x, y in zip(a, b):
            assert np.allclose(x, y, rtol=1e-13, atol=1e-13 * np.abs(x).max()), (x, y)


def test_format2_rotations_are_exact():
    """A quarter-turn origin rotation and a unit axis like (3/5, 4/5, 0) give exact entries;
    other angles give floats (what the file wrote cannot be exact)."""
    from derive.kinematics import axis_rotation, rpy_matrix, unit_axis
    R = rpy_matrix((np.pi / 2, 0.0, -np.pi / 2))
    assert R is not None and not R.atoms(sp.Float)
    assert R == sp.Matrix([[0, 0, -1], [-1, 0, 0], [0, 1, 0]])
    assert rpy_matrix((0.0, 0.0, 0.0)) is None
    assert rpy_matrix((0.3, 0.0, 0.0)).atoms(sp.Float)
    a = unit_axis((0.6, 0.8, 0.0))
    assert a == sp.Matrix([sp.Rational(3, 5), sp.Rational(4, 5), 0])
    t = sp.Symbol("t", real=True)
    Ra = axis_rotation(a, t)
    assert sp.simplify(Ra.T * Ra - sp.eye(3)) == sp.zeros(3, 3)
    assert sp.simplify(Ra * a - a) == sp.zeros(3, 1)


BASE = ('format = 2\nname = "h"\ncontroller = "pair"\n'
        '[[finger]]\nname = "b"\nface = "-Y"\nq0 = [0.0]\ntip = [0, 0.02, 0]\n'
        '[[finger.joint]]\naxis = [1, 0, 0]\nmass = 0.01\ninertia = [1e-7, 1e-7, 1e-7]\n'
        '[[finger]]\nname = "a"\nface = "+Y"\n')
JOINT = '[[finger.joint]]\naxis = [1, 0, 0]\nmass = 0.01\ninertia = [1e-7, 1e-7, 1e-7]\n'


@pytest.mark.parametrize("text, words", [
    (BASE + "q0 = [0.0]\n" + JOINT, ["tip"]),
    (BASE + "q0 = []\ntip = [0, 0.02, 0]\n", ["1 to 8", "joint"]),
    (BASE + "q0 = [0.0]\ntip = [0, 0.02, 0]\n" + JOINT.replace("[1, 0, 0]", "[0, 0, 0]"),
     ["axis", "non-zero"]),
    (BASE + "q0 = [0.0]\ntip = [0, 0.02, 0]\n" + JOINT.replace("0.01", "-0.01"),
     ["mass", ">= 0"]),
    (BASE + "q0 = [0.0]\ntip = [0, 0.02, 0]\n" + JOINT.replace("[1e-7, 1e-7, 1e-7]",
                                                               "[1e-7, -1e-7, 1e-7]"),
     ["inertia", "semi-definite"]),
    (BASE + "q0 = [0.0]\ntip = [0, 0.02, 0]\n" + JOINT.replace("axis", "axes"),
     ["unknown key", "axes"]),
    (BASE + 'q0 = [0.0]\ntip = [0, 0.02, 0]\nlink_axis = "x"\n' + JOINT,
     ["link_axis", "format-1"]),
    (BASE + "q0 = [0.0, 0.0]\ntip = [0, 0.02, 0]\n" + JOINT, ["q0", "expected 1"]),
])
def test_bad_format2_finger_is_one_line(text, words):
    with pytest.raises(hd.HandError) as exc:
        hd.parse_hand(text)
    msg = str(exc.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_one_to_eight_joints():
    """1 and 8 joints parse; 9 are refused."""
    def finger(n):
        return f"q0 = {[0.0] * n}\ntip = [0, 0.02, 0]\n" + JOINT * n
    assert [f.dof for f in hd.parse_hand(BASE + finger(1)).fingers] == [1, 1]
    assert [f.dof for f in hd.parse_hand(BASE + finger(8)).fingers] == [1, 8]
    with pytest.raises(hd.HandError, match="1 to 8"):
        hd.parse_hand(BASE + finger(9))
