"""Bad input through the CLI (issue 8): one line naming the key, the value and what is
allowed; exit code 2; no traceback; nothing written. And atomic writes: an interrupted write
leaves no partial file."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tripfinger import cli, results
from tripfinger.errors import ConfigError, InitialStateError
from tripfinger.params import from_dict

FILES = {
    "syntax.toml": "[object]\nm = 0.05\nh = \n",
    "unknown.toml": "[object]\nmass = 0.06\n",
    "section.toml": "[objekt]\nm = 0.06\n",
    "table.toml": "object = 3\n",
    "types.toml": "[thumb]\nq0 = [0.0, 0.0, 2.05]\n",
}

# (id, simulate arguments, words the message must contain)
CASES = [
    ("toml-syntax", ["--config", "syntax.toml"], ["syntax.toml", "TOML syntax error", "line 3",
                                                  "column"]),
    ("toml-unknown-key", ["--config", "unknown.toml"], ["unknown key", "object.mass",
                                                        "did you mean", "object.m"]),
    ("toml-unknown-section", ["--config", "section.toml"], ["unknown key", "objekt"]),
    ("toml-section-not-table", ["--config", "table.toml"], ["object", "expected a table"]),
    ("toml-wrong-length", ["--config", "types.toml"], ["thumb.q0", "expected 5", "got 3"]),
    ("config-missing", ["--config", "nowhere.toml"], ["nowhere.toml", "cannot be read"]),
    ("set-unknown-key", ["--set", "control.fd=1"], ["unknown key", "control.fd", "did you mean",
                                                    "control.f_d"]),
    ("set-no-equals", ["--set", "object.m"], ["--set", "KEY=VALUE"]),
    ("set-empty-value", ["--set", "object.m="], ["--set", "no value"]),
    ("wrong-type-word", ["--set", "object.m=heavy"], ["object.m", "heavy", "expected a number"]),
    ("wrong-type-bool", ["--set", "index.k=true"], ["index.k", "True", "expected a number"]),
    ("wrong-type-string", ["--set", "thumb.r='0.01'"], ["thumb.r", "expected a number"]),
    ("three-angles-four-joints", ["--set", "index.q0=[0, -0.91, -0.83]"],
     ["index.q0", "expected 4 numbers", "got 3"]),
    ("velocity-length", ["--set", "thumb.qd0=[0,0,0,0]"], ["thumb.qd0", "expected 5", "got 4"]),
    ("C-wrong-size", ["--set", "thumb.C=[1e-3,1e-3,1e-3,1e-3]"], ["thumb.C", "5x5", "5 diagonal"]),
    ("vector-not-list", ["--set", "object.x0=0.085"], ["object.x0", "expected a list of 3"]),
    ("nonfinite-inf", ["--set", "object.m=inf"], ["object.m", "inf", "finite"]),
    ("nonfinite-nan", ["--set", "control.f_d=nan"], ["control.f_d", "nan", "finite"]),
    ("nonfinite-in-list", ["--set", "index.l=[0.05, nan, 0.02]"], ["index.l[1]", "finite"]),
    ("nonfinite-t-end", ["--t-end", "inf"], ["t_end", "finite"]),
    ("zero-length", ["--set", "index.l=[0.05, 0, 0.02]"], ["index.l[1]", "0.0", "> 0"]),
    ("negative-mass", ["--set", "middle.m=[0.05, -0.03, 0.02]"], ["middle.m[1]", "-0.03", "> 0"]),
    ("zero-object-mass", ["--set", "object.m=0"], ["object.m", "> 0"]),
    ("zero-radius", ["--set", "thumb.r=0"], ["thumb.r", "> 0"]),
    ("negative-k", ["--set", "index.k=-3e5"], ["index.k", "-300000", "> 0"]),
    ("zero-face-distance", ["--set", "object.W_m=0"], ["object.W_m", "> 0"]),
    ("negative-f_d", ["--set", "control.f_d=-0.5"], ["control.f_d", "-0.5", ">= 0"]),
    ("inertia-not-pd", ["--set", "object.I=[[1e-5,0,0],[0,-1e-5,0],[0,0,1e-5]]"],
     ["object.I", "positive definite"]),
    ("inertia-not-symmetric", ["--set", "index.I1=[[6e-7,1e-7,0],[0,1.04e-5,0],[0,0,1.04e-5]]"],
     ["index.I1", "symmetric"]),
    ("inertia-triangle", ["--set", "middle.I3=[1e-7, 1e-7, 6.7e-7]"],
     ["middle.I3", "triangle inequality"]),
    ("negative-xi", ["--set", "index.xi=-1"], ["index.xi", "-1", ">= 0"]),
    ("negative-eta", ["--set", "thumb.eta=-0.1"], ["thumb.eta", "-0.1", ">= 0"]),
    ("C-not-psd", ["--set", "middle.C=[1.5e-3, -1.5e-3, 1e-3, 8e-4]"],
     ["middle.C", "positive semi-definite", "-0.0015"]),
    ("Gamma_N-not-pd", ["--set", "index.Gamma_N=[1e-4, 0, 1e-4]"],
     ["index.Gamma_N", "positive definite"]),
    ("contact-lost", ["--set", "object.x0=[0.0045, 0.025, 0.085]"],
     ["initial state", "index", "contact lost", "by 0.29", "mm"]),
    ("penetration-ge-r", ["--set", "object.x0=[0.0152, 0.025, 0.085]"],
     ["initial state", "index", "delta_r >= r", "by 0.40", "mm"]),
    ("contact-off-face", ["--set", "object.x0=[0.005, 0.025, 0.105]"],
     ["initial state", "index", "off its face", "thumb", "by 2.76", "mm"]),
    ("face-too-small", ["--set", "object.h=0.004"], ["initial state", "middle", "off its face",
                                                     "by 3.9"]),
    ("t-end-zero", ["--t-end", "0"], ["t_end", "> 0"]),
    ("t-end-negative", ["--t-end", "-1"], ["t_end", "-1", "> 0"]),
    ("t-end-set-negative", ["--set", "t_end=-2"], ["t_end", "> 0"]),
    ("t-end-not-a-number", ["--t-end", "five"], ["--t-end", "five"]),
    ("rtol-zero", ["--set", "integrator.rtol=0"], ["integrator.rtol", "(0, 1)"]),
    ("atol-one", ["--set", "integrator.atol=1"], ["integrator.atol", "(0, 1)"]),
    ("rtol-large", ["--set", "integrator.rtol=2.5"], ["integrator.rtol", "2.5", "(0, 1)"]),
    ("fingers-4", ["--set", "fingers=4"], ["fingers", "4", "2 or 3"]),
    ("fingers-flag-4", ["--fingers", "4"], ["--fingers", "invalid choice"]),
    ("rotation-not-so3", ["--set", "object.R0=[[1,0,0],[0,1,0],[0,0,-1]]"],
     ["object.R0", "rotation"]),
    ("out-is-a-file", ["--out", "afile"], ["afile", "is a file"]),
    ("out-under-a-file", ["--out", "afile/sub"], ["afile", "cannot be created", "is a file"]),
    ("out-not-writable", ["--out", "/proc/tripfinger-out"], ["/proc", "cannot be written"]),
    ("unknown-option", ["--frobnicate"], ["unrecognized arguments", "--frobnicate"]),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "afile").write_text("not a folder\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("args, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_clear_line(workdir, capsys, args, words):
    before = _tree(workdir)
    rc = cli.main(["simulate", *args])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, err
    assert lines[0].startswith("tripfinger: error: ")
    assert "Traceback" not in err and out == ""
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert _tree(workdir) == before  # nothing written: no results/, no stray files
    assert not (workdir / "results").exists()


def test_zero_is_allowed_where_it_switches_something_off():
    p = from_dict(overrides={"control.f_d": 0, "index.xi": 0, "thumb.eta": 0, "model.alpha": 0,
                             "middle.C": [0, 0, 0, 0]})
    assert p.f_d == 0.0 and p.finger("index").xi == 0.0 and p.finger("thumb").eta == 0.0


def test_python_api_raises_typed_errors_with_the_same_message(workdir, capsys):
    with pytest.raises(ConfigError) as exc:
        from_dict(overrides={"index.k": -1})
    assert cli.main(["simulate", "--set", "index.k=-1"]) == 2
    assert capsys.readouterr().err == f"tripfinger: error: {exc.value}\n"
    assert cli.main(["simulate", "--debug", "--set", "object.x0=[0.0045, 0.025, 0.085]"]) == 2
    assert "InitialStateError" in capsys.readouterr().err


def test_typed_error_from_simulate_api(model3):
    from tripfinger.simulate import simulate
    with pytest.raises(InitialStateError, match="index: contact lost"):
        simulate(from_dict(overrides={"object.x0": [0.0045, 0.025, 0.085]}), t_end=0.1)


# --------------------------------------------------------------------------------------------
# Atomic writes


def test_interrupted_write_leaves_the_old_file_and_no_partial(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text('{"old": true}\n')

    def writer(tmp: Path) -> None:
        with open(tmp, "w") as f:
            f.write('{"new": ')  # half a file ...
            f.flush()
            raise KeyboardInterrupt  # ... then Ctrl-C
    with pytest.raises(KeyboardInterrupt):
        results.atomic_write(target, writer)
    assert json.loads(target.read_text()) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_interrupted_first_write_leaves_nothing(tmp_path):
    def writer(tmp: Path) -> None:
        tmp.write_bytes(b"\x89PNG partial")
        raise OSError(28, "No space left on device")
    with pytest.raises(OSError):
        results.atomic_write(tmp_path / "plot.png", writer)
    assert list(tmp_path.iterdir()) == []


def test_interrupted_trajectory_write(tmp_path, monkeypatch, table1_run):
    """h5py interrupted after some datasets: trajectory.h5 keeps the previous run, whole."""
    import h5py
    folder = tmp_path / "r"
    results.write(table1_run, folder, command="first", plots=False)
    before = (folder / "trajectory.h5").read_bytes()
    calls = {"n": 0}
    real = h5py.Group.create_dataset

    def flaky(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return real(self, *a, **kw)
    monkeypatch.setattr(h5py.Group, "create_dataset", flaky)
    with pytest.raises(KeyboardInterrupt):
        results.write_trajectory(table1_run, folder / "trajectory.h5", command="second")
    monkeypatch.undo()
    assert (folder / "trajectory.h5").read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["summary.json", "trajectory.h5"]
    assert results.load(folder).attrs["command"] == "first"
    np.testing.assert_array_equal(results.load(folder).x, table1_run.x)
