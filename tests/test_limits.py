"""The rim angle and the friction rolling needs (docs/model.md §12): the generated outputs
against an independent formula, and the checks on them (warn by default, stop, off)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from docsgen.compare import assert_matches
from conftest import random_state
from tripfinger.commands import cli
from tripfinger.run import limits
from tripfinger.config import params as tp
from tripfinger.base.errors import ConfigError
from tripfinger.run.limits import crossing, describe_over_runs, over_runs
from tripfinger.run.simulate import Status, simulate
from tripfinger.config.state import R_from_quat

# Table I's middle fingertip passes its rim at t ≈ 0.1009 s (measured by the runs below):
# 0.2 s covers the crossing at a fraction of a second of wall time.
T_SHORT = 0.2


def independent(model, x: np.ndarray, p: np.ndarray) -> tuple[dict, dict]:
    """Rim angle by arccos of e_link3 · (−n_j) from the kinematics function's link frames and
    the face normal of R(quat); μ_j from the λ rows and f_j of the terms and outputs."""
    kin = model.kinematics(x, p)
    R = R_from_quat(x[model.state["object.quat"].slice])
    lam = np.asarray(model.function("terms").call({"x": x, "p": p})["lambda"]).ravel()
    y = model.outputs_of(x, p)
    rows = model.manifest["constraints"]
    angles, mus = {}, {}
    for fm in model.manifest["fingers"]:
        f, face = fm["name"], fm["face"]
        n_out = face["sign"] * R[:, "XYZ".index(face["normal"])]
        dome = kin[f"frames_{f}"][:, 6:9][:, "xyz".index(fm["link_axis"])]
        angles[f] = math.acos(float(np.clip(dome @ -n_out, -1.0, 1.0)))
        tangential = [lam[rows.index(f"{a}_{f}")] for a in face["tangents"]]
        mus[f] = math.hypot(*tangential) / y[model.outputs[f"f_{f}"].offset]
    return angles, mus


def test_outputs_match_the_independent_formula(model3, table1):
    """At random states (angles spread over the hemisphere and beyond): the atan2 form of the
    generated output against arccos in numpy, 1e-7 rad (arccos loses digits as √ε ≈ 1e-8 near
    0 and π), μ to 1e-12 relative (a few dozen roundings)."""
    rng = np.random.default_rng(17)
    for _ in range(6):
        x, p = random_state(model3, table1, rng)
        angles, mus = independent(model3, x, p)
        y = model3.outputs_of(x, p)
        for f in model3.fingers:
            assert y[model3.outputs[f"rim_angle_{f}"].offset] == pytest.approx(angles[f],
                                                                                abs=1e-7), f
            assert y[model3.outputs[f"mu_{f}"].offset] == pytest.approx(mus[f], rel=1e-12), f


def test_crossing_interpolates_between_samples():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert crossing(t, np.array([0.0, 1.0, 3.0, 4.0]), 2.0) == (2, 1.5)
    assert crossing(t, np.array([5.0, 1.0, 3.0, 4.0]), 2.0) == (0, 0.0)
    assert crossing(t, np.array([0.0, np.nan, 1.0, 2.0]), 2.0) is None


@pytest.fixture(scope="module")
def warned():
    return simulate(tp.table1(), t_end=T_SHORT)


def test_rim_warns_by_default_at_the_first_crossing(warned, model3, table1):
    """Table I's middle tip passes 90° once; the run goes on. The recorded time lies between
    the last sample inside and the first outside, by the angle of the independent formula."""
    assert warned.status == Status.SUCCESS and warned.t[-1] == pytest.approx(T_SHORT)
    (w,) = warned.warnings
    assert (w["finger"], w["kind"], w["mode"], w["status"]) == ("middle", "rim", "warn",
                                                                "past_rim")
    p = tp.pack(table1, model3.manifest)
    i = int(np.searchsorted(warned.t, w["t"]))
    before, _ = independent(model3, warned.x[i - 1], p)
    after, _ = independent(model3, warned.x[i], p)
    assert before["middle"] < math.pi / 2 < after["middle"]
    assert warned.t[i - 1] < w["t"] <= warned.t[i]
    # README and docs/model.md §12 show this time from docs/numbers/table1.json (make docs),
    # to its stored tolerance (1e-9 relative: docsgen/sources/table1.py TOLERANCE)
    assert_matches("table1", {"rim_cross_t": w["t"]})


def test_rim_stop_ends_the_run_there(warned):
    r = simulate(tp.table1().with_values(**{"checks.rim": "stop"}), t_end=T_SHORT)
    assert r.status == Status.PAST_RIM and r.warnings == []
    assert r.event["t"] == pytest.approx(warned.warnings[0]["t"], abs=0)
    n = len(r.t)
    np.testing.assert_array_equal(r.t, warned.t[:n])  # the same run up to the crossing
    assert r["rim_angle_middle"][-1] > math.pi / 2 > r["rim_angle_middle"][-2]


def test_friction_limit_warn_stop_and_off():
    """At t = 0 Table I needs μ in the tens (f_j ≈ 0.01 N): a limit of 5 is crossed at once
    by every finger; without a limit, or with checks.friction = "off", nothing is reported."""
    base = tp.table1()
    r = simulate(base.with_values(**{"checks.mu_max": 5.0, "checks.rim": "off"}), t_end=0.01)
    assert r.ok and sorted(w["finger"] for w in r.warnings) == ["index", "middle", "thumb"]
    assert all(w["t"] == 0.0 and w["kind"] == "friction" and w["limit"] == 5.0
               for w in r.warnings)
    r = simulate(base.with_values(**{"checks.mu_max": 5.0, "checks.friction": "stop"}),
                 t_end=0.01)
    assert r.status == Status.FRICTION_LIMIT and len(r.t) == 1 and r.event["t"] == 0.0
    for over in ({"checks.mu_max": 5.0, "checks.friction": "off"}, {}):
        r = simulate(base.with_values(**over, **{"checks.rim": "off"}), t_end=0.01)
        assert r.ok and r.warnings == []


@pytest.mark.parametrize("key, value, words", [
    ("checks.rim", "halt", "must be one of warn, stop, off"),
    ("checks.friction", 1, "must be one of"),
    ("checks.mu_max", -0.5, "must be > 0"),
    ("checks.mu_max", "high", "expected a number"),
])
def test_bad_check_options(key, value, words):
    with pytest.raises(ConfigError, match=words):
        tp.table1().with_values(**{key: value})


def test_cli_warns_on_stderr_and_records_in_summary(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "--t-end", str(T_SHORT), "--out", "o", "-q"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0] and "middle" in err[0] and "rim" in err[0]
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert [w["check"] for w in summary["warnings"]] == ["rim_angle_middle>pi/2"]


def test_the_rim_warning_explains_its_settings_once(tmp_path, monkeypatch, capsys):
    """The first warning of a kind says what checks.rim does; later ones are the crossing
    alone (still one line each), per user cache; a cache that cannot remember always explains."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cache").mkdir()    # the marker's folder (the compile cache stays the session's)
    monkeypatch.setattr(limits, "cache_dir", lambda: tmp_path / "cache")
    lines = []
    for k in range(2):
        assert cli.main(["simulate", "--t-end", str(T_SHORT), "--out", f"o{k}", "-q"]) == 0
        (line,) = capsys.readouterr().err.strip().splitlines()
        lines.append(line)
    crossing_text = "tripfinger: warning: middle: contact past the hemisphere's rim (limit 90°)"
    assert lines[0].startswith(crossing_text) and 'checks.rim = "stop"' in lines[0]
    assert lines[1].startswith(crossing_text) and "checks.rim" not in lines[1]
    assert (tmp_path / "cache" / "explained-rim").is_file()
    (tmp_path / "a-file").write_text("")           # no marker can be made below a file
    monkeypatch.setattr(limits, "cache_dir", lambda: tmp_path / "a-file" / "cache")
    assert limits.explain_once("rim") and limits.explain_once("rim")


def test_every_run_status_has_a_sweep_class():
    """A sweep classifies a run by its status: each one needs a class and a map colour."""
    from tripfinger.run.statuses import STATUSES
    from tripfinger.sweep.design import CLASSES, COLOURS
    missing = [s for s in STATUSES if s != "success" and s not in CLASSES]
    assert not missing and set(CLASSES) == set(COLOURS), missing


def test_crossings_over_many_runs_are_counted_per_check():
    """Per check: how many runs crossed it and the earliest time among them; the line says
    both, with the limit in degrees for an angle."""
    rim = {"check": "rim_middle", "kind": "rim", "finger": "middle", "unit": "rad",
           "quantity": "contact past the hemisphere's rim", "limit": math.pi / 2}
    mu = {"check": "friction_thumb", "kind": "friction", "finger": "thumb", "unit": "1",
          "quantity": "friction needed above checks.mu_max", "limit": 0.5}
    runs = [[{**rim, "t": 0.3}], [], [{**rim, "t": 0.1}, {**mu, "t": 2.0}], [{**rim, "t": 0.2}]]
    out = over_runs(runs)
    assert [(r["check"], r["runs"], r["t"]) for r in out] == [("friction_thumb", 1, 2.0),
                                                               ("rim_middle", 3, 0.1)]
    assert describe_over_runs(out[1], len(runs), "spin runs") == (
        "middle: contact past the hemisphere's rim (limit 90°) in 3 of 4 spin runs, the "
        "earliest from t = 0.1 s")
    assert over_runs([[], []]) == []
