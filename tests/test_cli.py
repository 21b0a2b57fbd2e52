"""`tripfinger simulate`: the result folder, its agreement with the Python API, refusal to
overwrite, failed and interrupted runs, --help, and subcommands registered by other modules."""
from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import casadi
import h5py
import numpy as np
import pytest
from PIL import Image

from tripfinger.commands import animate_command, arguments, simulate_command
from tripfinger.commands import cli
from tripfinger.storage import results
from tripfinger.compiled.model import load as load_model
from tripfinger.config.params import from_dict, table1
from tripfinger.run.simulate import simulate
from tripfinger.config.state import R_from_quat

SCRIPT = Path(sys.executable).with_name("tripfinger")
PLOTS = {"fig6_delta_D.png", "fig7_velocity.png", "energy.png", "contact_forces.png"}
FILES = {"trajectory.h5", "summary.json"} | PLOTS


def _run_script(args: list[str], cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, **kw)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """`tripfinger simulate` with no arguments, through the console script, in a fresh cwd."""
    cwd = tmp_path_factory.mktemp("default_run")
    proc = _run_script(["simulate"], cwd)
    return cwd, cwd / "results" / "table1", proc


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def test_default_run_writes_every_file(default_run):
    cwd, out, proc = default_run
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == FILES
    for name in PLOTS:
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 200
    assert "success" in proc.stdout and "certificate (45): passed" in proc.stdout
    # no progress bar when stderr is not a terminal; only Table I's rim warning (docs/model.md §12)
    (line,) = proc.stderr.splitlines()
    assert line.startswith("tripfinger: warning: middle: contact past the hemisphere's rim")
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_summary_agrees_with_final_sample(default_run):
    _, out, _ = default_run
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "success" and s["t_end"] == 5.0
    with h5py.File(out / "trajectory.h5", "r") as h5:
        t = h5["t"][()]
        last = {name: h5[name][-1] for name in h5 if name != "t"}
        E, diss = h5["E"][()], h5["dissipated"][()]
        Av = np.stack([h5[f"Av_{c}"][()] for c in s["final"]["lambda"]], axis=1)
    assert t[-1] == pytest.approx(5.0, abs=1e-12) and s["final"]["t"] == t[-1]
    fin = s["final"]
    np.testing.assert_array_equal(fin["x"], last["object.x"])
    np.testing.assert_allclose(fin["R"], R_from_quat(last["object.quat"]), rtol=0, atol=1e-15)
    for f in ("index", "middle", "thumb"):
        assert fin["f"][f] == last[f"f_{f}"]
        assert fin["delta_r"][f] == last[f"delta_r_{f}"]
    assert set(fin["lambda"]) == {"Y_index", "Z_index", "X_middle", "Z_middle", "X_thumb",
                                  "Z_thumb"}
    for c, v in fin["lambda"].items():
        assert v == last[f"lambda_{c}"]
        assert fin["contact_coords"][c] == last[c]
    assert fin["speed"] == last["speed"]
    cert = s["certificate"]
    # the certificate recomputed from the stored arrays, by (45)'s balance and |A v|
    assert cert["balance_residual"] == pytest.approx(
        np.max(np.abs(E - E[0] + diss)) / E[0], rel=1e-12)
    assert cert["max_constraint_residual"] == pytest.approx(np.abs(Av).max(), rel=1e-12)
    assert cert["passed"] is True and cert["max_dE_dt"] <= 0.0
    assert 0 < s["wall_time_s"] < 120
    assert s["stats"]["steps"] > 0 and s["event"] is None


def test_hdf5_attributes_hold_the_parameters_that_were_run(default_run):
    _, out, _ = default_run
    model = load_model("three_finger")
    with h5py.File(out / "trajectory.h5", "r") as h5:
        attrs = dict(h5.attrs)
        names = set(h5) - {"t"}
        shapes = {n: h5[n].shape for n in names}
    stored = json.loads(attrs["params"])
    assert stored == json.loads(json.dumps(table1().to_dict()))
    assert from_dict(stored) == table1()
    v = json.loads(attrs["versions"])
    assert v["sympy"] == model.manifest["versions"]["sympy"]
    assert v["casadi"] == casadi.__version__ and v["numpy"] == np.__version__
    assert v["tripfinger"]
    assert attrs["manifest_hash"] == model.hash
    assert attrs["command"] == "tripfinger simulate"
    assert attrs["status"] == "success" and "5 s" in attrs["message"]
    assert names == set(model.state) | set(model.outputs)
    n = shapes["E"][0]
    for name, slot in {**model.state, **model.outputs}.items():
        assert shapes[name] == ((n,) if slot.size == 1 else (n, slot.size))


def test_result_folder_round_trip_matches_a_python_run(default_run):
    """Lossless: the arrays read back are bit-identical to a fresh run of the same input."""
    _, out, _ = default_run
    back = results.load(out)
    ref = simulate(table1(), t_end=5.0)
    np.testing.assert_array_equal(back.t, ref.t)
    np.testing.assert_array_equal(back.x, ref.x)
    np.testing.assert_array_equal(back.y, ref.y)
    assert back.params == ref.params
    assert back.summary["status"] == ref.status
    np.testing.assert_array_equal(back["f_index"], ref["f_index"])
    np.testing.assert_array_equal(back["thumb.q"], ref["thumb.q"])


def test_second_run_without_overwrite_exits_2_and_leaves_files(default_run, monkeypatch,
                                                               capsys):
    cwd, out, _ = default_run
    before = _snapshot(out)
    monkeypatch.chdir(cwd)
    assert cli.main(["simulate"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--overwrite" in err[0] and "exists" in err[0]
    assert _snapshot(out) == before


def test_config_file_and_set_give_the_python_run(tmp_path, monkeypatch, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text("t_end = 2.0\n[object]\nm = 0.06\n[control]\nf_d = 0.5\n"
                   "[index]\nC = [2e-3, 2e-3, 1e-3, 1e-3]\n")
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["simulate", "--config", str(cfg), "--set", "control.f_d=0.8",
                   "--set", "thumb.xi=400", "--t-end", "0.3", "--out", "run", "-q"])
    assert rc == 0, capsys.readouterr().err
    p = from_dict({"object": {"m": 0.06}, "control": {"f_d": 0.5},
                   "index": {"C": [2e-3, 2e-3, 1e-3, 1e-3]}, "t_end": 2.0},
                  {"control.f_d": 0.8, "thumb.xi": 400.0, "t_end": 0.3})
    ref = simulate(p)
    back = results.load(tmp_path / "run")
    assert back.params == p and p.block("control.f_d") == 0.8 and p.t_end == 0.3  # --set and --t-end win
    assert back.t[-1] == pytest.approx(0.3, abs=1e-12)
    np.testing.assert_array_equal(back.t, ref.t)
    np.testing.assert_array_equal(back.x, ref.x)
    np.testing.assert_array_equal(back.y, ref.y)
    assert any("uniform-box" in n for n in back.summary["notes"])


def test_overwrite_replaces_and_drops_the_stale_animation(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "--t-end", "0.1", "--out", "o", "-q"]) == 0
    (tmp_path / "o" / "fig5_animation.gif").write_bytes(b"old")
    assert cli.main(["simulate", "--t-end", "0.1", "--out", "o", "-q"]) == 2
    assert cli.main(["simulate", "--t-end", "0.2", "--out", "o", "--overwrite", "-q"]) == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["t_end"] == 0.2
    assert not (tmp_path / "o" / "fig5_animation.gif").exists()


def test_two_fingers_default_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "--fingers", "2", "--t-end", "0.2"]) == 0
    out = tmp_path / "results" / "two_finger"
    names = {p.name for p in out.iterdir()}
    assert names == FILES - {"fig6_delta_D.png"}  # ΔD∞ is the triple-finger quantity
    s = json.loads((out / "summary.json").read_text())
    assert s["model"] == "two_finger" and set(s["final"]["f"]) == {"middle", "thumb"}
    assert "two_finger" in capsys.readouterr().out


def test_failed_run_writes_what_it_has_and_exits_1(tmp_path, monkeypatch, capsys):
    """f_d = 0 turns the grasp off: the initial penetrations push the fingers away."""
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["simulate", "--set", "control.f_d=0", "--t-end", "1", "--out", "f", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    s = json.loads((tmp_path / "f" / "summary.json").read_text())
    back = results.load(tmp_path / "f")
    assert s["status"] == "contact_lost" and back.status == "contact_lost"
    ev = s["event"]
    assert ev["finger"] in ("index", "middle", "thumb") and 0 < ev["t"] < 1
    assert back.t[-1] == pytest.approx(ev["t"], abs=1e-12)
    assert back.output(f"delta_r_{ev['finger']}")[-1] == pytest.approx(0.0, abs=1e-8)
    assert len(err) == 1 and ev["finger"] in err[0] and "t = " in err[0]
    assert {"trajectory.h5", "summary.json"} <= {p.name for p in (tmp_path / "f").iterdir()}


def test_interrupt_writes_what_was_computed(tmp_path, monkeypatch, capsys):
    """Ctrl-C inside the integration (the progress callback raises KeyboardInterrupt as a
    signal would): the samples so far are written, exit 130, no traceback."""
    def interrupt(self, t, t_end):
        if t >= 0.2:
            raise KeyboardInterrupt
    monkeypatch.setattr(simulate_command._Progress, "__call__", interrupt)
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["simulate", "--t-end", "3", "--out", "i", "-q"])
    err = capsys.readouterr().err
    assert rc == 130 and "Traceback" not in err and "interrupted" in err
    s = json.loads((tmp_path / "i" / "summary.json").read_text())
    back = results.load(tmp_path / "i")
    assert s["status"] == "interrupted" and 0.19 < back.t[-1] < 0.5
    assert s["final"]["t"] == back.t[-1]
    assert not list((tmp_path / "i").glob(".*"))


def test_progress_bar_on_a_terminal(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert cli.main(["simulate", "--t-end", "0.2", "--out", "p"]) == 0
    err = capsys.readouterr().err
    assert "simulated" in err and "0.200/0.200 s" in err


@pytest.mark.parametrize("argv, words", [
    (["--help"], ["simulate", "animate", "exit codes:", "130", "bad input"]),
    (["simulate", "--help"], ["--config", "--set", "--t-end", "--fingers", "--out",
                              "--overwrite", "--debug"]),
    (["animate", "--help"], ["DIR", "--fps", "--every", "Fig. 5"]),
])
def test_help(argv, words, capsys):
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    for w in words:
        assert w in out


def test_debug_shows_the_traceback(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "--debug", "--set", "object.m=-1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("tripfinger: error:")
    assert list(tmp_path.iterdir()) == []


def test_registered_subcommands(monkeypatch, capsys):
    """A module in cli.COMMANDS with register(subparsers) adds its command; func's return is
    the exit code."""
    fake = types.ModuleType("tripfinger.commands.fake_command")

    def register(sub):
        p = sub.add_parser("fakecmd", help="a registered command")
        p.add_argument("--n", type=int, default=3)
        p.set_defaults(func=lambda args: args.n)
    fake.register = register
    monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, fake))
    assert cli.main(["fakecmd", "--n", "7"]) == 7
    assert cli.main(["--help"]) == 0
    assert "fakecmd" in capsys.readouterr().out


def test_set_values_are_toml_never_evaluated():
    parsed = arguments.parse_set(["object.m=0.06", "index.C=[1e-3,1e-3,1e-3,1e-3]", "fingers=2",
                            "a.b=__import__('os').system('false')", "x=true", "y='s'"])
    assert parsed["object.m"] == 0.06 and parsed["fingers"] == 2
    assert parsed["index.C"] == [1e-3] * 4
    assert parsed["a.b"] == "__import__('os').system('false')"  # a string, not code
    assert parsed["x"] is True and parsed["y"] == "s"


def test_version(capsys):
    from tripfinger import __version__
    assert cli.main(["--version"]) == 0
    out, err = capsys.readouterr()
    assert out == f"tripfinger {__version__}\n" and err == ""


def test_top_level_help_lists_each_command_once(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "Commands:" not in out  # the description no longer repeats the list
    for name in ("simulate", "animate", "sweep", "spin"):
        listed = [ln for ln in out.splitlines() if ln.startswith(f"    {name} ")]
        assert len(listed) == 1, (name, out)


def test_exit_codes_by_status_value():
    """One mapping, by the status's string value (an Enum with string values works too)."""
    import enum

    from tripfinger.run.statuses import STATUSES
    from tripfinger.run.statuses import exit_code as status_exit_code

    class S(str, enum.Enum):
        success = "success"
        contact_lost = "contact_lost"
        interrupted = "interrupted"
    assert [status_exit_code(s) for s in S] == [0, 1, 130]
    assert {s: status_exit_code(s) for s in STATUSES} == {
        s: (0 if s == "success" else 130 if s == "interrupted" else 1) for s in STATUSES}


@pytest.mark.parametrize("exc, code, start", [
    (OSError(28, "No space left on device", "x.h5"), 3, "tripfinger: error: I/O: x.h5: No space"),
    (MemoryError(), 3, "tripfinger: error: out of memory"),
    (RuntimeError("boom"), 3, "tripfinger: internal error: RuntimeError: boom"),
    (KeyboardInterrupt(), 130, "tripfinger: interrupted"),
])
def test_unexpected_failures_are_one_line_with_the_contract_code(exc, code, start, monkeypatch,
                                                                 capsys):
    def fail(args):
        raise exc
    monkeypatch.setattr(animate_command, "cmd_animate", fail)
    monkeypatch.setattr(cli, "build_parser", _parser_calling(fail))
    assert cli.main(["animate", "x"]) == code
    err = capsys.readouterr().err
    assert err.startswith(start) and len(err.strip().splitlines()) == 1, err


def _parser_calling(func):
    real = cli.build_parser

    def build():
        p = real()
        p.set_defaults(func=func)
        return p
    return build


def test_no_dask_port_warning_when_8787_is_taken(tmp_path):
    """A sweep's LocalCluster takes a free dashboard port without a warning on stderr."""
    import socket
    (tmp_path / "t.toml").write_text('t_end = 0.02\n[axes]\n"control.f_d" = [1.0]\n')
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", 8787))
            s.listen()
        except OSError:
            pass  # taken already: the condition under test holds anyway
        proc = _run_script(["sweep", "--config", "t.toml", "--out", "sw", "--workers", "1",
                            "-q"], tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
