"""`[grasp]` on smooth objects (tripfinger/config/ik.py, docs/model.md §16): contact
coordinates σ_j = (u, v) on the chart and penetrations Δr_j, solved for the joint angles by
inverse kinematics; checked against the surface written here — the sphere's closed form, and
the superellipsoid's implicit function F with its normal ∇F/|∇F| (not the chart's τ_u × τ_v)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from tripfinger.base.errors import InitialStateError
from tripfinger.commands import cli
from tripfinger.compiled.model import load
from tripfinger.config import params as tp
from tripfinger.config.state import initial_state

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "objects"
# a grasp near the examples' (their contacts at t = 0, moved by a few degrees), a turned object
GRASP = {"x": [0.0106, 0.0248, 0.0879], "rotvec": [0.15, -0.1, 0.2],
         "index": [-0.05, -0.02], "middle": [1.62, 0.06], "thumb": [-1.55, -0.05],
         "delta_r": [3e-4, 2.5e-4, 3.5e-4]}


def example(name: str) -> dict:
    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())


def direction(u: float, v: float) -> np.ndarray:
    return np.array([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)])


def superellipsoid(semi, ex):
    """F(p) and ∇F(p) of the superellipsoid, written from its implicit equation."""
    a, b, c = semi
    e1, e2 = ex

    def F(p):
        s = abs(p[0] / a) ** (2 / e2) + abs(p[1] / b) ** (2 / e2)
        return s ** (e2 / e1) + abs(p[2] / c) ** (2 / e1)

    def grad(p):
        s = abs(p[0] / a) ** (2 / e2) + abs(p[1] / b) ** (2 / e2)
        k = (2 / e1) * s ** (e2 / e1 - 1)
        return np.array([k * abs(p[0] / a) ** (2 / e2 - 1) * np.sign(p[0]) / a,
                         k * abs(p[1] / b) ** (2 / e2 - 1) * np.sign(p[1]) / b,
                         (2 / e1) * abs(p[2] / c) ** (2 / e1 - 1) * np.sign(p[2]) / c])
    return F, grad


def grasped(name: str):
    data = example(name)
    data["grasp"] = GRASP
    P = tp.from_dict(data)
    model = load(P.model_name)
    x = initial_state(model, P).x
    p = tp.pack(P, model.manifest)
    return P, model, x, p


def test_grasp_on_the_sphere_puts_each_tip_on_its_normal():
    """Each fingertip centre at R_s + r_j − Δr_j from the sphere's centre along R d(u_j, v_j)
    (1e-12 m: the IK's 1e-13 m tolerance plus rounding), and the state's own contact outputs
    (σ solved by Newton from the tip centres, Δr) are the request (1e-10 rad, 1e-13 m)."""
    P, model, x, p = grasped("sphere")
    kin = model.kinematics(x, p)
    R, xo = kin["R"], np.array(GRASP["x"])
    y = model.outputs_of(x, p)
    for j, f in enumerate(model.fingers):
        u, v = GRASP[f]
        dr = GRASP["delta_r"][j]
        expected = xo + R @ ((0.0129 + P.finger(f).r - dr) * direction(u, v))
        assert np.abs(kin[f"x0_{f}"].ravel() - expected).max() < 1e-12
        for name, want in ((f"u_{f}", u), (f"v_{f}", v)):
            assert abs(y[model.outputs[name].offset] - want) < 1e-10
        assert abs(y[model.outputs[f"delta_r_{f}"].offset] - dr) < 1e-13


def test_grasp_on_the_superellipsoid_uses_the_implicit_normal():
    """On the superellipsoid (exponents 0.5): the tip centre minus R (its contact point c) is
    (r − Δr) along ∇F/|∇F| at c, c lies on F = 1 in the chart's direction d(u, v), all from
    the implicit equation (1e-11 relative for F, 1e-9 rad for the normal's direction), and
    the initial state's Δr outputs are the request."""
    P, model, x, p = grasped("superellipsoid")
    semi, ex = (p[model.parameters[k]["offset"]:][:model.parameters[k]["size"]]
                for k in ("object.semi_axes", "object.exponents"))
    F, grad = superellipsoid(semi, ex)
    kin = model.kinematics(x, p)
    R, xo = kin["R"], np.array(GRASP["x"])
    y = model.outputs_of(x, p)
    for j, f in enumerate(model.fingers):
        dr = GRASP["delta_r"][j]
        local = R.T @ (kin[f"x0_{f}"].ravel() - xo)
        d = direction(*GRASP[f])
        rho = F(d) ** (-ex[0] / 2)        # F is homogeneous of degree 2/e1
        c = rho * d
        assert F(c) == pytest.approx(1.0, rel=1e-11)
        n = grad(c) / np.linalg.norm(grad(c))
        off = local - c
        assert np.linalg.norm(off) == pytest.approx(P.finger(f).r - dr, rel=1e-9)
        assert np.linalg.norm(np.cross(off / np.linalg.norm(off), n)) < 1e-9 and off @ n > 0
        assert abs(y[model.outputs[f"delta_r_{f}"].offset] - dr) < 1e-12


def test_grasp_at_the_pole_is_refused(tmp_path, capsys):
    """A contact beyond the chart's valid latitude (|v| < arccos(1/5)) is refused with one
    line naming the finger, exit 2."""
    data = example("sphere")
    data["grasp"] = dict(GRASP, index=[0.0, 1.45])
    with pytest.raises(InitialStateError, match="index"):
        tp.from_dict(data)
    path = tmp_path / "pole.toml"
    path.write_text((EXAMPLES / "sphere.toml").read_text() + "\n[grasp]\nindex = [0.0, 1.45]\n")
    rc = cli.main(["simulate", "--config", str(path), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "index" in err
