"""MJCF in and out: `tripfinger hand export --mjcf` writes a hand's fingers, a format-2 hand
file with `mjcf = "..."` reads them back through MuJoCo's compiler (derive/mjcf_import.py).

- the paper's hand written as MJCF imports to the paper's chains exactly (and to the chains
  the URDF import gives), other hands to the same chains to the importer's 13-digit rounding;
- an MJCF with what the writer never produces (joints away from the body origin, two hinges
  in one body, rotated bodies and inertial frames, a full inertia tensor, jointless bodies
  with mass above, beside and at the tip) imports to a chain whose derived mass matrix, bias,
  gravity torques, tip and Jacobians are MuJoCo's own on the same file, and an exported hand
  imported back derives Pinocchio's dynamics of the original (tests/test_pinocchio.py);
- joints a finger cannot have, a missing body and an unreadable file are one line, exit 2.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")
sp = pytest.importorskip("sympy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive import hand as hd  # noqa: E402
from derive.handfile import finger_chain  # noqa: E402
from derive.mjcf import hand_mjcf  # noqa: E402
from derive.parameters import hand_parameters  # noqa: E402
from tripfinger.commands import cli  # noqa: E402

from test_import import _same_chain  # noqa: E402
from test_pinocchio import (G, _close, _defaults, _derived, _floors, _pin_finger,  # noqa: E402
                            _pin_model, _slices)

EXAMPLES = ROOT / "examples" / "hands"


def _import_back(hand, tmp_path, name="back"):
    """The hand's MJCF, and a hand file that imports every finger from it."""
    (tmp_path / f"{name}.xml").write_text(hand_mjcf(hand))
    fingers = "".join(
        f'[[finger]]\nname = "{f.name}"\ntip_link = "{f.name}_tip"\nface = "+Y"\n'
        f"q0 = {list(f.q0)}\nC = {[1.0] * f.dof}\n"
        f"dome = {list(finger_chain(f).dome)}\n" for f in hand.fingers)
    sections = "".join(f"[{sec}]\n" + "".join(f"{k} = {v!r}\n" for k, v in t.items())
                       for sec, t in hand.defaults.items())
    text = (f'format = 2\nname = "{name}"\ncontroller = "tahara"\nmjcf = "{name}.xml"\n'
            "[finger_defaults]\nr = 0.01\nk = 1.0\nxi = 1.0\neta = 1.0\n"
            "Gamma_N = [1.0, 1.0, 1.0]\n" + fingers + sections)
    (tmp_path / f"{name}.toml").write_text(text)
    return hd.load_hand(tmp_path / f"{name}.toml")


def test_paper_hand_as_mjcf_has_the_paper_chains(tmp_path):
    """hands/three_finger.toml exported with `hand export --mjcf` and read back by
    examples/hands/three_finger_urdf.toml with its `urdf` key turned into `mjcf`: every
    joint's origin, axis and link, the roots and tips are the format-1 hand's numbers exactly
    (the writer puts each massless link of a two-axis joint into the next link's body), and
    they equal the URDF import's."""
    xml = tmp_path / "three_finger.xml"
    assert cli.main(["hand", "export", "--mjcf", str(ROOT / "hands" / "three_finger.toml"),
                     "--out", str(xml), "-q"]) == 0
    text = (EXAMPLES / "three_finger_urdf.toml").read_text()
    assert text.count('urdf = "three_finger.urdf"') == 1
    (tmp_path / "h.toml").write_text(text.replace('urdf = "three_finger.urdf"',
                                                  'mjcf = "three_finger.xml"'))
    paper, mine = hd.shipped("three_finger"), hd.load_hand(tmp_path / "h.toml")
    urdf = hd.load_hand(EXAMPLES / "three_finger_urdf.toml")
    for f, g, u in zip(paper.fingers, mine.fingers, urdf.fingers):
        a, b = finger_chain(f), g.chain
        assert [(j.xyz, j.rpy, j.axis, j.link) for j in a.joints] == \
               [(j.xyz, j.rpy, j.axis, j.link) for j in b.joints]
        assert (a.root, a.root_rpy, a.tip) == (b.root, b.root_rpy, b.tip)
        assert [j.link for j in u.chain.joints] == [j.link for j in b.joints]
        assert g.defaults == u.defaults and g.q0 == u.q0


def _rotated_hand(rng):
    """test_pinocchio's random hand with every link massive (MuJoCo needs mass on a moving
    body): random origins, rotations, centres, inertias and inertial frames, its numbers to 12
    digits as a file has them."""
    from dataclasses import replace
    from test_pinocchio import random_hand
    from derive.chain import _rpy_np
    from derive.mjcf_import import matrix_rpy
    hand = random_hand(rng, (3, 2))

    def massive(j, k):
        """Mass on every link, and an inertia a body can have (MuJoCo checks the triangle
        inequality A + B >= C): I = tr(S) E - S of a positive definite second moment S."""
        m = short([j.link.mass or 0.02])[0]
        A = rng.normal(size=(3, 3))
        S = m * 1e-4 * (A @ A.T + 0.1 * np.eye(3))
        inertia = tuple(tuple(float(x) for x in r) for r in np.trace(S) * np.eye(3) - S)
        link = replace(j.link, mass=m, inertia=inertia, com=short(j.link.com))
        # A signed coordinate axis: a general one MuJoCo normalises again, which moves its
        # 13th digit (test_mjcf_reader_derives_mujocos_dynamics has general axes).
        axis = tuple(float(x) for x in np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0]))
        return replace(j, link=link, axis=axis, **(
            {"xyz": (0.0,) * 3, "rpy": (0.0,) * 3} if k == 0 else {"xyz": short(j.xyz)}))

    def short(v):
        """12 significant digits, as a file would write them (the importer keeps 13)."""
        return tuple(float(f"{x:.12g}") for x in v)

    def chain(c):
        """The first joint's origin folded into the root pose (where an import puts it)."""
        R0 = _rpy_np(c.root_rpy)
        root = short(np.asarray(c.root) + R0 @ np.asarray(c.joints[0].xyz))
        return replace(c, root=root, tip=short(c.tip),
                       root_rpy=matrix_rpy(R0 @ _rpy_np(c.joints[0].rpy)),
                       joints=tuple(massive(j, k) for k, j in enumerate(c.joints)))
    fingers = tuple(replace(f, chain=chain(f.chain), root=chain(f.chain).root)
                    for f in hand.fingers)
    return replace(hand, fingers=fingers)


MASSLESS_OLD = ("mass = 0.03\n", "inertia = [2.3e-6, 2.3e-6, 0.4e-6]",
                "com = [0.0, 0.0, -0.015]")
MASSLESS_NEW = ("mass = 0.0\n", "inertia = [0.0, 0.0, 0.0]", "com = [0.0, 0.0, 0.0]")


def _one_two_massless(tmp_path, extra=""):
    """examples/hands/one_two.toml with finger two's first link massless (its second joint
    3 cm down it; `extra` added to that joint's table)."""
    text = (EXAMPLES / "one_two.toml").read_text()
    old = "[[finger.joint]]\nxyz = [0.0, 0.0, -0.03]\n"
    assert text.count(old) == 1 and all(text.count(o) == 1 for o in MASSLESS_OLD)
    for o, n in zip(MASSLESS_OLD, MASSLESS_NEW):
        text = text.replace(o, n)
    (tmp_path / "h.toml").write_text(text.replace(old, old + extra))
    return tmp_path / "h.toml"


@pytest.mark.parametrize("which", ["five_six", "rotated", "massless"])
def test_export_then_import_gives_the_same_chains(which, tmp_path):
    """Written as MJCF and read back: random rotations and inertial frames, and a massless
    link (its body shared with the next link's, that joint at its anchor 3 cm down)."""
    hand = (_rotated_hand(np.random.default_rng(4)) if which == "rotated"
            else hd.load_hand(_one_two_massless(tmp_path)) if which == "massless"
            else hd.load_hand(EXAMPLES / f"{which}.toml"))
    back = _import_back(hand, tmp_path)
    for f, g in zip(hand.fingers, back.fingers):
        _same_chain(finger_chain(f), g.chain)


def _against(hand, nq, dofs, reference, rng, n_states):
    """The SymPy derivation of each finger of `hand` (H, bias, gravity torque, x_0, J_0,
    J_Ω; test_pinocchio's lambdified functions) against `reference(finger, q, v, dofs)` at
    random states; `dofs[finger]` indexes the reference's q (nq entries). Tolerance:
    test_pinocchio's, 1e-12 of the largest entry (or of the size a vanishing term has
    elsewhere)."""
    P = hand_parameters(hand)
    values = _defaults(P)
    derived = {f.name: _derived(f, P, values) for f in hand.fingers}
    for _ in range(n_states):
        q, v = rng.uniform(-np.pi, np.pi, nq), rng.normal(size=nq)
        for f in hand.fingers:
            k = dofs[f.name]
            mine = derived[f.name](q[k], v[k])
            theirs = reference(f.name, q, v, k)
            floors = _floors(theirs[0], v[k])
            # the bias twice: from the Lagrangian and by Newton-Euler (the generated code's)
            for what, a, b in zip(("H", "bias", "gravity", "x_0", "J_0", "J_Omega",
                                   "Newton-Euler bias"), mine, tuple(theirs) + (theirs[1],)):
                _close(a.reshape(np.shape(b)), b, f"{f.name} {what}",
                       floors.get(what.split()[-1], 1e-300))


def test_imported_mjcf_derives_pinocchios_dynamics(tmp_path):
    """examples/hands/one_two.toml written as MJCF and imported: the derivation of the
    imported chains against Pinocchio on the original hand's URDF."""
    hand = hd.load_hand(EXAMPLES / "one_two.toml")
    model, data = _pin_model(hand)
    assert model.nq == 3
    _against(_import_back(hand, tmp_path), model.nq, _slices(hand, model),
             lambda name, q, v, k: _pin_finger(model, data, name, q, v, k),
             np.random.default_rng(7), 2)


ODD = """<mujoco model="odd">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="palm" pos="0.01 -0.02 0.03" quat="0.9 0.1 -0.3 0.2">
      <inertial pos="0 0 0" mass="0.3" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="knuckle" pos="0.02 0.01 0" euler="0.3 -0.2 0.5">
        <body name="prox" pos="0.005 0 0.01" quat="0.8 0.0 0.6 0.0">
          <joint name="abd" type="{kind}" pos="0.001 0.002 -0.003" axis="0 0 1"/>
          <joint name="flex" pos="0.004 -0.001 0.002" axis="0.6 0.8 0"/>
          <inertial pos="0.02 0.001 -0.002" quat="0.7 0.1 0.7 -0.1" mass="0.04"
                    diaginertia="4e-6 3e-6 2e-6"/>
          <body name="dist" pos="0.045 0.003 0.001" quat="0.95 0.05 0.1 0.2">
            <joint name="dip" type="{dipkind}" pos="-0.002 0 0.001" axis="0 1 0" ref="{ref}"/>
            <inertial pos="0.012 -0.001 0.002" mass="0.02"
                      fullinertia="2e-6 1.5e-6 1.2e-6 1e-7 -2e-7 5e-8"/>
            <body name="pad" pos="0.01 0.004 0">
              <inertial pos="0.001 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>
            </body>
            <body name="tip" pos="0.028 0.002 -0.001" quat="0.9 0 0.3 0.1">
              <inertial pos="0.002 0.001 0" mass="0.008" diaginertia="3e-7 2e-7 2e-7"/>
            </body>
          </body>
        </body>
      </body>
      <body name="opp" pos="-0.03 0 0.0">
        <joint name="opp1" axis="0 1 0"/>
        <inertial pos="0.0 0 0.02" mass="0.03" diaginertia="3e-6 3e-6 1e-6"/>
        <body name="opp_tip" pos="0 0 0.04"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
ODD_HAND = """format = 2
name = "odd"
controller = "pair"
mjcf = "odd.xml"
[finger_defaults]
r = 0.01
k = 1.0
xi = 1.0
eta = 1.0
[[finger]]
name = "a"
tip_link = "{tip}"
face = "+Y"
q0 = [0.0, 0.0, 0.0]
C = [1.0, 1.0, 1.0]
[[finger]]
name = "b"
tip_link = "opp_tip"
base_link = "palm"
face = "-Y"
q0 = [0.0]
C = [1.0]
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


def _odd(tmp_path, kind="hinge", ref="0", tip="tip", dipkind="hinge"):
    (tmp_path / "odd.xml").write_text(ODD.replace("{kind}", kind).replace("{ref}", ref)
                                      .replace("{dipkind}", dipkind))
    (tmp_path / "odd.toml").write_text(ODD_HAND.replace("{tip}", tip))
    return tmp_path / "odd.toml"


def _mujoco_finger(m, d, tip: str, q, v, dofs):
    """MuJoCo's H, bias (gravity off), gravity torque (v = 0), tip centre, J_0 and J_Ω."""
    def run(qpos, qvel, g):
        m.opt.gravity[:] = g
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
    run(q, v, 0.0)
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)               # MuJoCo 4
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)            # MuJoCo 3
    bias = d.qfrc_bias.copy()
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, tip)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacBody(m, d, jp, jr, b)
    x = d.xpos[b].copy()
    run(q, 0 * v, G)
    return M[np.ix_(dofs, dofs)], bias[dofs], d.qfrc_bias[dofs].copy(), x, jp[:, dofs], jr[:, dofs]


def test_mjcf_reader_derives_mujocos_dynamics(tmp_path):
    """The odd MJCF's fingers, imported and derived, against MuJoCo's own kinematics and
    dynamics of the same file at random states: mass matrix (mj_fullM), bias forces and
    gravity torques (qfrc_bias without gravity, and with it at rest), the tip body's centre
    and its Jacobians (mj_jacBody). Tolerance 1e-12 of the largest entry, as against
    Pinocchio: the same float64 quantities by other operation orders, and the importer's
    13-digit rounding (5e-14 relative) of MuJoCo's normalised quaternions and axes."""
    hand = hd.load_hand(_odd(tmp_path))
    assert [f.dof for f in hand.fingers] == [3, 1]
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "odd.xml"))
    d = mujoco.MjData(m)
    # The tip and pad bodies' masses belong to the distal link (MuJoCo's subtree masses).
    dist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "dist")
    assert hand.fingers[0].chain.joints[-1].link.mass == pytest.approx(
        m.body_subtreemass[dist], rel=1e-15)
    dofs = {"a": [m.jnt_dofadr[m.joint(n).id] for n in ("abd", "flex", "dip")],
            "b": [m.jnt_dofadr[m.joint("opp1").id]]}
    assert m.nq == m.nv == 4
    tips = {"a": "tip", "b": "opp_tip"}
    _against(hand, m.nq, dofs, lambda name, q, v, k: _mujoco_finger(m, d, tips[name], q, v, k),
             np.random.default_rng(2), 3)



@pytest.mark.parametrize("kind, dipkind, ref, tip, words", [
    ("slide", "hinge", "0", "tip", ["joint 'abd'", "slide", "hinge"]),
    ("hinge", "ball", "0", "tip", ["joint 'dip'", "ball", "hinge"]),
    ("hinge", "hinge", "0.1", "tip", ["joint 'dip'", "ref"]),
    ("hinge", "hinge", "0", "nowhere", ["no body", "'nowhere'"]),
    ("hinge\" bogus=\"1", "hinge", "0", "tip", ["mjcf file", "bogus"]),
])
def test_bad_mjcf_is_one_line(tmp_path, capsys, kind, dipkind, ref, tip, words):
    path = _odd(tmp_path, kind, ref, tip, dipkind)
    assert cli.main(["hand", "show", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and all(w in err for w in words), err
    assert cli.main(["derive", "--hand", str(path), "--out", str(tmp_path / "m")]) == 2
    assert not (tmp_path / "m").exists()


def test_mjcf_without_mujoco_is_exit_3(tmp_path, capsys, monkeypatch):
    from derive import mjcf_import
    mjcf_import.mj_model.cache_clear()
    monkeypatch.setitem(sys.modules, "mujoco", None)   # `import mujoco` fails
    assert cli.main(["hand", "show", str(_odd(tmp_path))]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tripfinger[mjcf]" in err, err


def test_export_mjcf_refuses_what_mujoco_cannot_hold(tmp_path, capsys):
    """A massless link whose next joint is rotated cannot share that joint's body, and
    MuJoCo refuses a moving body without mass: one line, exit 2, nothing written."""
    path = _one_two_massless(tmp_path, "rpy = [0.1, 0.0, 0.0]\n")
    out = tmp_path / "h.xml"
    assert cli.main(["hand", "export", "--mjcf", str(path),
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "massless" in err and "'two'" in err, err
    assert not out.exists()
