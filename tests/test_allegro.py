"""The Allegro hand (examples/hands/allegro/): its MJCF imported as the hand file names it,
checked against MuJoCo reading the same file (fast), and its grasp of a box derived, run and
certified end to end (slow: about a minute to derive and compile)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive import hand as hd  # noqa: E402
from derive.chain import tip_pose  # noqa: E402
from tripfinger.commands import cli  # noqa: E402

FOLDER = ROOT / "examples" / "hands" / "allegro"
TIPS = {"index": "ff", "middle": "mf", "ring": "rf", "thumb": "th"}
LINKS = ("base", "proximal", "medial", "distal")


@pytest.fixture(scope="module")
def allegro():
    hand = hd.load_hand(FOLDER / "allegro.toml")
    m = mujoco.MjModel.from_xml_path(str(FOLDER / "allegro_right.xml"))
    return hand, m


def _body(m, name):
    return m.body(name).id


def test_allegro_import_has_the_mjcf_numbers(allegro):
    """Four fingers of four hinges each, in the file's order; each link's mass is its body's
    (the tip body, jointless, merged into the distal link), each finger's mass its subtree's."""
    hand, m = allegro
    assert [f.name for f in hand.fingers] == list(TIPS) and [f.dof for f in hand.fingers] == [4] * 4
    for f in hand.fingers:
        p = TIPS[f.name]
        assert [j.name for j in f.chain.joints] == [f"{p}j{k}" for k in range(4)]
        mass = [float(m.body_mass[_body(m, f"{p}_{lk}")]) for lk in LINKS]
        mass[-1] += float(m.body_mass[_body(m, f"{p}_tip")])
        assert [j.link.mass for j in f.chain.joints] == pytest.approx(mass, rel=1e-12)
        assert sum(j.link.mass for j in f.chain.joints) == pytest.approx(
            m.body_subtreemass[_body(m, f"{p}_base")], rel=1e-12)


def test_allegro_tips_at_q0_are_mujocos_and_touch_their_faces(allegro):
    """The hand file's q0 put through the imported chains gives the tip bodies' positions
    MuJoCo's forward kinematics finds (1e-12 m: float64 products of four rotations on 0.1 m
    arms, and the importer's 13-digit rounding); each tip centre is 0.5 mm into its face of
    the box (1e-6 m: q0 is written to six decimals of a radian on ~0.1 m arms)."""
    hand, m = allegro
    d = mujoco.MjData(m)
    for f in hand.fingers:
        for j, q in zip(f.chain.joints, f.q0):
            d.qpos[m.jnt_qposadr[m.joint(j.name).id]] = q
    mujoco.mj_kinematics(m, d)
    o = hand.defaults["object"]
    c = np.array(o["x0"])
    for f in hand.fingers:
        tip = tip_pose(f.chain, f.q0)[0]
        np.testing.assert_allclose(tip, d.xpos[_body(m, f"{TIPS[f.name]}_tip")], rtol=0,
                                   atol=1e-12)
        n = np.array([0.0, 0.0, 1.0 if f.face.sign > 0 else -1.0])
        delta_r = f.defaults["r"] + o["h"] / 2 - n @ (tip - c)
        assert delta_r == pytest.approx(5e-4, abs=1e-6), f.name


@pytest.mark.slow
def test_allegro_grasps_the_box(tmp_path):
    """Derived, run for 20 s and certified: the grasp settles, the thumb's normal force
    balances the three fingers' (the box at rest, no gravity; |v| ~ 1e-5 leaves m|ẍ| far below
    1e-5 of the forces), every contact stays on its hemisphere, and `tripfinger stability`
    finds the predicted zero eigenvalues and decaying modes at the end."""
    sys.path.insert(0, str(FOLDER))
    import study
    model = study.derive(tmp_path / "allegro")
    m = study.measure(model)
    assert m["status"] == "success" and m["certificate"] and m["settle"] is not None
    fingers = sum(v for f, v in m["forces"].items() if f != "thumb")
    assert fingers == pytest.approx(m["forces"]["thumb"], rel=1e-5)
    assert max(m["rim_deg"].values()) < 90
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(model), "--t-end", "20", "--out", str(run),
                     "-q"]) == 0
    assert cli.main(["stability", str(run), "-q"]) == 0
    st = json.loads((run / "stability.json").read_text())
    assert st["n_zero"] == st["n_zero_predicted"] and st["slowest_decay_rate"] > 0
