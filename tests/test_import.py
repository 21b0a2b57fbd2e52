"""URDF in and out: `tripfinger hand export --urdf` writes a hand's fingers, a format-2 hand
file with `urdf = "..."` reads them back through Pinocchio (derive/importer.py), and the
round trip gives the same chains and the same derived kinematics; joints a finger cannot have
are refused with one line naming them; `tripfinger hand show` prints the chain."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
sp = pytest.importorskip("sympy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive import hand as hd  # noqa: E402
from derive.handfile import finger_chain  # noqa: E402
from derive.urdf import hand_urdf  # noqa: E402
from tripfinger.commands import cli  # noqa: E402

EXAMPLES = ROOT / "examples" / "hands"


def _same_chain(a, b):
    """Equal chains up to joint names, the dome axis by direction; the link-frame inertia
    R I Rᵀ, as the importer has it, to 1e-13 relative (the importer rounds to 13 digits,
    5e-14 relative)."""
    from derive.chain import _rpy_np
    assert np.allclose(a.root, b.root, rtol=0, atol=1e-15) and a.tip == b.tip
    np.testing.assert_allclose(np.array(a.dome) / np.linalg.norm(a.dome),
                               np.array(b.dome) / np.linalg.norm(b.dome), rtol=0, atol=1e-15)
    assert len(a.joints) == len(b.joints)
    for x, y in zip(a.joints, b.joints):
        np.testing.assert_allclose(_rpy_np(x.rpy), _rpy_np(y.rpy), rtol=0, atol=1e-15)
        assert x.axis == y.axis and x.link.mass == y.link.mass
        np.testing.assert_allclose(x.xyz, y.xyz, rtol=0, atol=1e-17)
        np.testing.assert_allclose(x.link.com, y.link.com, rtol=0, atol=1e-17)
        R = _rpy_np(x.link.inertia_rpy)
        Ix = R @ np.array(x.link.inertia) @ R.T
        np.testing.assert_allclose(Ix, y.link.inertia, rtol=1e-13,
                                   atol=1e-13 * np.abs(Ix).max() + 1e-300)


def _roundtrip(hand, tmp_path):
    """The hand's URDF, and a hand file that imports every finger from it."""
    (tmp_path / "hand.urdf").write_text(hand_urdf(hand))
    fingers = "".join(
        f'[[finger]]\nname = "{f.name}"\ntip_link = "{f.name}_tip"\nface = "+Y"\n'
        f"q0 = {list(f.q0)}\nC = {[1.0] * f.dof}\n"
        f"dome = {list(finger_chain(f).dome)}\n" for f in hand.fingers)
    text = ('format = 2\nname = "back"\ncontroller = "tahara"\nurdf = "hand.urdf"\n'
            "[finger_defaults]\nr = 0.01\nk = 1.0\nxi = 1.0\neta = 1.0\nGamma_N = [1.0, 1.0, 1.0]\n"
            + fingers)
    (tmp_path / "back.toml").write_text(text)
    return hd.load_hand(tmp_path / "back.toml")


@pytest.mark.parametrize("name", ["hands/three_finger", "examples/hands/five_six",
                                  "examples/hands/two_five", "examples/hands/one_two_z"])
def test_export_then_import_gives_the_same_chains(name, tmp_path):
    hand = hd.load_hand(ROOT / f"{name}.toml")
    back = _roundtrip(hand, tmp_path)
    for f, g in zip(hand.fingers, back.fingers):
        _same_chain(finger_chain(f), g.chain)


def test_urdf_paper_hand_derives_the_paper_kinematics():
    """examples/hands/three_finger_urdf.toml (the paper's hand from its URDF) has the format-1
    hand's chains exactly, so the derivation gives it the same tip, Jacobians and H
    (tests/test_chain.py's comparison)."""
    paper = hd.shipped("three_finger")
    urdf = hd.load_hand(EXAMPLES / "three_finger_urdf.toml")
    for f, g in zip(paper.fingers, urdf.fingers):
        a, b = finger_chain(f), g.chain
        assert [(j.xyz, j.rpy, j.axis, j.link) for j in a.joints] == \
               [(j.xyz, j.rpy, j.axis, j.link) for j in b.joints]
        assert (a.root, a.root_rpy, a.tip) == (b.root, b.root_rpy, b.tip)
    assert [f.defaults for f in urdf.fingers] == [
        {k: v for k, v in f.defaults.items() if k not in ("l", "lg", "m", "I1", "I2", "I3")}
        for f in paper.fingers]


BAD_JOINT = """<?xml version="1.0"?>
<robot name="bad">
  <link name="world"/>
  <joint name="slide" type="{kind}">
    <parent link="world"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0 0 0"/><mass value="0.1"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="tipj" type="fixed"><parent link="l1"/><child link="tip"/>
    <origin xyz="0 0 0.02"/></joint>
  <link name="tip"/>
</robot>
"""
HAND = ('format = 2\nname = "h"\ncontroller = "pair"\nurdf = "bad.urdf"\n'
        '[finger_defaults]\nr = 0.01\nk = 1.0\nxi = 1.0\neta = 1.0\n'
        '[[finger]]\nname = "a"\ntip_link = "{tip}"\nface = "+Y"\nq0 = [0.0]\nC = [1.0]\n'
        '[[finger]]\nname = "b"\ntip_link = "tip"\nface = "-Y"\nq0 = [0.0]\nC = [1.0]\n')


@pytest.mark.parametrize("kind, tip, words", [
    ("prismatic", "tip", ["joint 'slide'", "prismatic", "revolute"]),
    ("continuous", "tip", ["joint 'slide'", "continuous", "revolute"]),
    ("revolute", "nowhere", ["no link", "nowhere"]),
])
def test_bad_urdf_is_one_line(tmp_path, capsys, kind, tip, words):
    (tmp_path / "bad.urdf").write_text(BAD_JOINT.format(kind=kind))
    (tmp_path / "h.toml").write_text(HAND.format(tip=tip))
    assert cli.main(["hand", "show", str(tmp_path / "h.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and all(w in err for w in words), err
    assert cli.main(["derive", "--hand", str(tmp_path / "h.toml"),
                     "--out", str(tmp_path / "m")]) == 2
    assert not (tmp_path / "m").exists()


def test_hand_show_and_export(tmp_path, capsys):
    """`hand show` prints every finger's DOF count and its tip at q0 (the hand file's q0 put
    through derive/chain.py's tip_pose, the same point Pinocchio finds on the exported URDF);
    `hand export --urdf` writes the URDF that Pinocchio loads with the hand's joint count."""
    import pinocchio as pin
    assert cli.main(["hand", "show", str(EXAMPLES / "one_two.toml")]) == 0
    out = capsys.readouterr().out
    assert "one: 1 DOF" in out and "two: 2 DOF" in out
    urdf = tmp_path / "one_two.urdf"
    assert cli.main(["hand", "export", "--urdf", str(EXAMPLES / "one_two.toml"),
                     "--out", str(urdf), "-q"]) == 0
    model = pin.buildModelFromUrdf(str(urdf))
    assert model.nq == 3
    hand = hd.load_hand(EXAMPLES / "one_two.toml")
    q = np.concatenate([f.q0 for f in hand.fingers])
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    from derive.chain import tip_pose
    for f in hand.fingers:
        tip = data.oMf[model.getFrameId(f"{f.name}_tip")].translation
        np.testing.assert_allclose(tip_pose(f.chain, f.q0)[0], tip, rtol=0, atol=1e-15)
        assert f"tip at q0 [{', '.join(f'{x:.6g}' for x in tip)}]" in out
    assert cli.main(["hand", "export", "--urdf", str(EXAMPLES / "one_two.toml"),
                     "--out", str(urdf)]) == 2   # exists, no --overwrite


@pytest.mark.slow
def test_urdf_paper_hand_reproduces_table1(tmp_path):
    """The paper's hand from examples/hands/three_finger.urdf + three_finger_urdf.toml, derived
    (about 1.5 min) and run: its right-hand side equals the shipped three_finger's at random
    states to 1e-12 relative (the same products, its numbers folded in as constants instead of
    parameters: rounding only), and Table I's 5 s state to 1e-9 (two runs at rtol 1e-8 whose
    right-hand sides differ by rounding take the same steps to within that rounding's growth,
    far below the 1e-8 a different step sequence could give)."""
    from conftest import random_state
    from tripfinger.config import params as tp
    from tripfinger.compiled.model import load
    from tripfinger.config.paramtypes import pack
    from tripfinger.run.simulate import simulate
    out = tmp_path / "urdf_model"
    assert cli.main(["derive", "--hand", str(EXAMPLES / "three_finger_urdf.toml"),
                     "--out", str(out), "-q"]) == 0
    mine, ref = load(out), load("three_finger")
    assert mine.nx == ref.nx
    P_mine = tp.from_dict({"model": {"name": str(out)}})
    P_ref = tp.table1()
    rng = np.random.default_rng(3)
    for _ in range(5):   # Table I's parameters (the URDF's are Table I's), random states
        x, _ = random_state(ref, P_ref, rng, consistent=False)
        a = ref.c_rhs(x, pack(P_ref, ref.manifest))
        b = mine.c_rhs(x, pack(P_mine, mine.manifest))
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    ra, rb = simulate(P_ref, t_end=5.0), simulate(P_mine, t_end=5.0)
    assert rb.status == "success" and rb.certificate.passed
    assert np.abs(ra.x[-1] - rb.x[-1]).max() <= 1e-9 * np.abs(ra.x[-1]).max()
