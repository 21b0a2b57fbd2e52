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
    full inertia tensor) derive, simulate to rest, and `stability` analyses the end state."""
    model = _derive(tmp_path_factory, "five_six")
    assert model.dof == {"five": 5, "six": 6}
    run = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(model.dir), "--t-end", "3", "--out", str(run),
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
