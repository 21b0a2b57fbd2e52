"""tripfinger tune: sensitivities against differences of σ; a detuned grasp improved."""
from __future__ import annotations

import json

import numpy as np
import pytest

from docsgen.compare import assert_matches
from tripfinger.commands import cli
from tripfinger.config import params
from tripfinger.analysis import tune as tu
from tripfinger.commands import tune_command as tc
from tripfinger.base.errors import ConfigError
from tripfinger.plotting.figures import FigureOutput


@pytest.fixture(scope="module")
def detuned():
    """Table I with the joint damping tripled: the slow overdamped mode (rate ≈ K/C) slows."""
    base = params.table1()
    return base.with_values(**tu.overrides(base, {"scale.C": 3.0}))


def test_sensitivity_matches_differences_of_the_rate(table1_run):
    """dσ/dθ from left/right eigenvectors and ∂J/∂p (with the equilibrium's shift) against
    central differences of σ re-solved by Newton at θ ± h (h = 1e-4: σ is smooth where
    the slowest mode is simple; truncation ~h²σ''' ≈ 1e-8, Newton residual 1e-11)."""
    base = params.table1()
    x = table1_run.x[-1]
    measured = {}
    for key in ("scale.C", "control.f_d"):
        th = tu.initial_theta(base, [key])
        pt = tu.evaluate(base, th, x)
        h = 1e-4
        up = tu.evaluate(base, {key: th[key] + h}, pt.x_eq, with_gradient=False).rate
        dn = tu.evaluate(base, {key: th[key] - h}, pt.x_eq, with_gradient=False).rate
        assert abs(pt.gradient[key]) > 1e-2
        assert pt.gradient[key] == pytest.approx((up - dn) / (2 * h), rel=1e-4)
        measured[f"sensitivity_rel_error_{key.replace('.', '_')}"] = abs(
            pt.gradient[key] / ((up - dn) / (2 * h)) - 1)
    # the agreement docs/README-stability.md shows (docsgen/sources/tune.py, the same state)
    assert_matches("tune", measured)


# --- the docs' numbers (docs/numbers/tune.json, written by `make docs`) ---------------------

# How far a re-run may move each number is stored with the numbers: docsgen/sources/tune.py
# declares it (TOLERANCE, with the reasons), tune.json carries it.


def test_tuning_improves_a_detuned_grasp(detuned, tmp_path):
    tn = tu.tune(detuned, {"scale.C": (0.1, 1.0)}, t_settle=16.0)
    s = tn.summary()
    # the detuned grasp docs/README-stability.md shows (the source runs the same
    # configuration through `tripfinger tune --config`)
    from docsgen.output import Output
    from docsgen.sources import tune as source
    out = Output("tune", tmp_path, tmp_path)
    source.put(out, "detuned", s)
    assert_matches("tune", out.numbers)
    assert s["tuned"]["rate"] > 1.5 * s["base"]["rate"]
    assert s["base"]["measured_settling"] is not None and s["tuned"]["measured_settling"]
    assert s["measured_factor"] > 1.3
    # the criterion: settling improves by the predicted factor within 20 %
    assert s["measured_factor"] == pytest.approx(s["predicted_factor"], rel=0.2)
    files = tc.write(tn, tmp_path)
    assert [p.name for p in files] == list(tc.TUNE_FILES)
    marker = json.loads((tmp_path / "tune.json").read_text())
    assert marker["parameters"] == ["scale.C"]
    assert marker["format"] == "tripfinger-tune/1" and marker["files"] == list(tc.TUNE_FILES)
    # the folder is a result folder: replaced only with overwrite, only if all ours
    with pytest.raises(ConfigError, match="--overwrite"):
        tc.write(tn, tmp_path)
    svg = tc.write(tn, tmp_path, FigureOutput("svg"), overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in svg)
    assert "tune.svg" in [p.name for p in svg] and not (tmp_path / "tune.png").exists()
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="notes.txt"):
        tc.write(tn, tmp_path, overwrite=True)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    tuned = params.from_dict(params.load_toml(tmp_path / "tuned.toml"))
    np.testing.assert_allclose(np.diag(tuned.hand[0].C),
                               np.diag(detuned.hand[0].C) * s["tuned"]["theta"]["scale.C"])


def test_tune_bad_input(tmp_path):
    assert cli.main(["tune", "--param", "scale.C", "--out", str(tmp_path)]) == 2
    assert cli.main(["tune", "--param", "scale.C=2:1", "--out", str(tmp_path)]) == 2
    assert cli.main(["tune", "--param", "object.I=0:1", "--out", str(tmp_path)]) == 2


def test_tune_out_follows_the_result_folder_rules(tmp_path, capsys):
    """Refused before any run, one line, exit 2, nothing touched: a file as --out, a folder
    that exists without --overwrite, and --overwrite over files tripfinger did not write."""
    (tmp_path / "file").write_text("x")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "data.csv").write_text("1,2")
    for out, extra in ((tmp_path / "file", []), (mine, []), (mine, ["--overwrite"])):
        capsys.readouterr()
        assert cli.main(["tune", "--param", "scale.C=0.5:2", "--out", str(out), *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("tripfinger: error:"), err
    assert "data.csv" in err
    assert (mine / "data.csv").read_text() == "1,2" and len(list(mine.iterdir())) == 1
    assert cli.main(["tune", "--param", "scale.C=0.5:2", "--out", str(tmp_path / "n"),
                     "--fig-format", "gif"]) == 2


@pytest.mark.slow
def test_docs_tune_numbers_from_their_runs(tmp_path):
    """Table I's and the pair's tuning, the tuned gains' creep: `make docs`' runs, again."""
    from docsgen.output import Output
    from docsgen.sources import tune as source
    out = Output("tune", tmp_path / "img", tmp_path)
    (tmp_path / "img").mkdir()
    source.produce(out)
    assert_matches("tune", out.numbers)
