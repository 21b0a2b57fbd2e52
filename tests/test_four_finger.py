"""A user's hand through the generator: examples/hands/four_finger.toml, the paper's
hand plus a fourth finger on the far −X face, derived with `tripfinger derive`, compiled, and
checked like the shipped hands (energy identity, no slip from rigid-body kinematics, the static
finger equations of ΔD∞, the certificate). The derive and compile take about a minute, so
those tests are `slow`; the quick test checks the hand file's grasp with numpy alone."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import random_state, static_finger_closure
from docsgen.compare import assert_matches, stored
from docsgen.output import load_script
from tripfinger.commands import cli
from tripfinger.config import params as tp
from tripfinger.compiled.model import load
from tripfinger.run.simulate import simulate
from tripfinger.config.state import R_from_quat

ROOT = Path(__file__).resolve().parents[1]
HAND = ROOT / "examples" / "hands" / "four_finger.toml"


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def test_fourth_finger_mirrors_the_index():
    """The hand file's fourth finger, by forward kinematics written here (numpy), touches the
    −X face with the index's penetration and contact coordinates: the index mirrored in the
    object's mid-plane, as the file says."""
    import tomllib
    hand = tomllib.loads(HAND.read_text())
    fingers = {f["name"]: {**hand["finger_defaults"], **f} for f in hand["finger"]}
    obj = hand["object"]
    x_obj = np.array(obj["x0"])

    def tip(f):
        R, p, k = np.eye(3), np.array(f["root"], float), 0
        for link, group in enumerate(f["joints"]):
            for a in group:
                R = R @ _rot(a, f["q0"][k])
                k += 1
            p = p + f["l"][link] * R @ np.eye(3)["xyz".index(f["link_axis"])]
        return p

    ti, tr = tip(fingers["index"]), tip(fingers["ring"])
    dr_index = fingers["index"]["r"] + obj["D_i"] - (ti[0] - x_obj[0])   # (6), face +X
    dr_ring = fingers["ring"]["r"] + obj["d"] + (tr[0] - x_obj[0])       # (6), face −X
    assert 0 < dr_ring < fingers["ring"]["r"]
    assert abs(dr_ring - dr_index) < 1e-12
    np.testing.assert_allclose(tr[1:], ti[1:], rtol=0, atol=1e-12)   # same Y, Z on its face
    assert abs(tr[0] - x_obj[0] + (ti[0] - x_obj[0])) < 1e-12           # mirrored in X
    assert [f["face"] for f in hand["finger"]] == ["+X", "+Y", "-Y", "-X"]


@pytest.fixture(scope="module")
def model4(tmp_path_factory):
    out = tmp_path_factory.mktemp("models") / "four_finger"
    assert cli.main(["derive", "--hand", str(HAND), "--out", str(out), "-q"]) == 0
    return load(out)


@pytest.fixture(scope="module")
def run4(model4):
    P = tp.from_dict({"model": {"name": str(model4.dir)}})
    return simulate(P, t_end=5.0)


@pytest.mark.slow
def test_four_finger_manifest(model4):
    assert model4.fingers == ["index", "middle", "thumb", "ring"]
    assert model4.dof["ring"] == 4 and model4.faces["ring"]["distance"] == "d"
    assert len(model4.manifest["constraints"]) == 8
    assert model4.adaptive  # the paper's controller, n = 4


@pytest.mark.slow
def test_four_finger_energy_identity(model4):
    """dE/dt (E's gradient times the state derivative) = −dissipation at 20 random consistent
    states (rel 1e-9, as for the shipped hands)."""
    rng = np.random.default_rng(4)
    P = tp.from_dict({"model": {"name": str(model4.dir)}})
    for _ in range(20):
        x, p = random_state(model4, P, rng, consistent=True)
        y = model4.outputs_of(x, p)
        dE = float(y[model4.outputs["dE_dt"].offset])
        D = float(y[model4.outputs["dissipation"].offset])
        assert D > 0 and abs(dE + D) <= 1e-9 * D


@pytest.mark.slow
def test_four_finger_runs_with_its_certificate(run4):
    assert run4.status == "success", run4.message
    assert run4.certificate.passed
    assert run4.certificate.balance_residual <= 1e-6


@pytest.mark.slow
def test_four_finger_no_slip(run4, model4):
    """Tangential velocities of fingertip and object material points at each contact centre,
    by rigid-body kinematics (not from A), agree to 1e-8 m/s along the run."""
    r, P = run4, run4.params
    p = tp.pack(P, model4.manifest)
    worst = 0.0
    for i in range(0, len(r.t), 100):
        x = r.x[i]
        kin = model4.kinematics(x, p)
        R = R_from_quat(x[model4.state["object.quat"].slice])
        xo, xd = x[model4.state["object.x"].slice], x[model4.state["object.xd"].slice]
        om = R @ x[model4.state["object.w"].slice]
        for f in model4.fingers:
            fc = model4.faces[f]
            qd = x[model4.state[f"{f}.qd"].slice]
            x0 = kin[f"x0_{f}"].ravel()
            n_out = fc["sign"] * R[:, "XYZ".index(fc["normal"])]
            c = x0 - (P.finger(f).r - r[f"delta_r_{f}"][i]) * n_out
            slip = (kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, c - x0)) \
                - (xd + np.cross(om, c - xo))
            for a in fc["tangents"]:
                worst = max(worst, abs(R[:, "XYZ".index(a)] @ slip))
    assert worst <= 1e-8, worst


@pytest.mark.slow
def test_four_finger_static_equations_close(run4, model4):
    """At the end of the run (|v| ~ 1e-6) each finger's static equation in ΔD∞'s terms,
    −s J_0ᵀ n Δf + (rows_q)ᵀ Δλ + r Q ΔN = 0 (docs/model.md §8, n = 4), closes to 1e-4 of
    its largest term: the generic ΔD∞ (derive/equilibrium.py) on the new −X face as well."""
    r, P = run4, run4.params
    # |v| ≈ 2e-6 at 5 s: the residual inertial and damping terms are ~1e-6 of the largest
    for f, rel in static_finger_closure(r).items():
        assert rel <= 1e-4, (f, rel)
    g = lambda n: r.y[-1][model4.outputs[n].slice]  # noqa: E731
    assert abs(g("Q")[0] - P.block("control.f_d") / (4 * sum(h.r for h in P.hand))) <= 1e-15


@pytest.mark.slow
def test_four_finger_sweep_has_a_column_per_finger(model4, tmp_path):
    """A sweep over the derived hand (sweep --model DIR) writes each of its four fingers'
    final force and penetrations, and labels the runs with four fingers."""
    import pandas as pd
    path = tmp_path / "s.toml"
    path.write_text('t_end = 0.05\n[axes]\n"control.f_d" = [0.9, 1.0]\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", "--config", str(path), "--model", str(model4.dir), "--workers",
                     "1", "--out", str(out), "-q"]) == 0
    df = pd.read_parquet(out / "runs.parquet")
    assert (df["fingers"] == 4).all()
    for f in ("index", "middle", "thumb", "ring"):
        assert df[f"f_{f}_final"].notna().all() and df[f"delta_r_{f}_final"].gt(0).all()


# --- docs/hands.md's table against what the code computes now ----------------------------

def _check_row(m: dict, hand: str) -> None:
    """One hand's row of docs/hands.md against measure()'s numbers now, by the tolerances
    stored with them (docsgen/sources/hands.py TOLERANCE): the runs are deterministic (same
    C, same steps), so on the machine that wrote the JSON they agree bit for bit; rel 1e-6
    for another compiler's rounding carried through the adaptive steps; the settling time is
    a sample time (dt_out), one sample either way."""
    assert tp.table1().integrator.dt_out == 1e-3     # the grid the settle tolerance assumes
    want = stored("hands")
    fresh = {f"{hand}_status": m["status"],
             f"{hand}_certificate": "passed" if m["certificate"] else "FAILED",
             f"{hand}_speed_5s": m["speed_5s"], f"{hand}_f_sum": sum(m["forces"].values()),
             **{f"{hand}_f_{f}": v for f, v in m["forces"].items()}}
    if m["settle"] is None or want.get(f"{hand}_settle") is None:
        assert m["settle"] is None and want.get(f"{hand}_settle") is None
    else:
        fresh[f"{hand}_settle"] = m["settle"]
    assert_matches("hands", fresh)


def test_three_finger_row_of_the_comparison_is_what_table1_gives(table1_run):
    """The paper's hand's row of docs/hands.md from the shared 10 s Table I run (the
    comparison script runs the same configuration: Table I's defaults, 10 s)."""
    cf = load_script(ROOT / "examples" / "hands" / "compare_four_finger.py")
    assert cf.T_END == table1_run.t[-1]
    _check_row(cf.measured(table1_run), "three")


@pytest.mark.slow
def test_four_finger_row_of_the_comparison(model4):
    """The four-finger hand's row of docs/hands.md, re-run for 10 s, and the ratios the text
    derives from the two rows."""
    cf = load_script(ROOT / "examples" / "hands" / "compare_four_finger.py")
    four = cf.measure(str(model4.dir))
    _check_row(four, "four")
    want = stored("hands")
    assert want["settle_ratio"] == pytest.approx(want["three_settle"] / four["settle"], rel=1e-12)
