"""`tripfinger sweep`: expansion, classification, Dask = serial, faults, bad files."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from docsgen.compare import assert_matches
from tripfinger.commands import cli
from tripfinger.config import ik, params
from tripfinger import sweep
from tripfinger.base.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]

# 3 x 3 object offsets (Table I's joint angles, no IK) x fingers {2, 3}, 3 s: two fingers
# settle by ~1.5 s; three fingers are still moving at 3 s (Table I needs ~5.6 s); moving the
# object 0.3 mm towards the palm side (-X) releases the index fingertip before the start.
SMALL = """
name = "small"
t_end = 3.0
batch_size = 1
[axes]
fingers = [2, 3]
"object.x0[0]" = {values = [-0.0003, 0.0, 0.0003], relative = true}
"object.x0[2]" = {start = -0.001, stop = 0.001, num = 3, relative = true}
"""


@pytest.fixture(scope="module")
def small_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("sweepfile") / "small.toml"
    p.write_text(SMALL)
    return p


@pytest.fixture(scope="module")
def small(small_file):
    return sweep.load_sweep(small_file)


@pytest.fixture(scope="module")
def reference(small):
    """The same runs one by one in this process."""
    return sweep.run_serial(small)


@pytest.fixture(scope="module")
def client():
    import logging
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)  # None still means 8787
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _parquet(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "runs.parquet")


# --------------------------------------------------------------------------- the sweep file

def test_grid_expansion_order_and_overrides(small):
    assert small.n == 18
    assert small.points[0] == {"fingers": 2, "object.x0[0]": -0.0003, "object.x0[2]": -0.001}
    assert small.points[1]["object.x0[2]"] == 0.0 and small.points[9]["fingers"] == 3
    x0 = params.table1().object.x0
    np.testing.assert_allclose(small.overrides[0]["object.x0"],
                               [x0[0] - 0.0003, x0[1], x0[2] - 0.001], rtol=0, atol=1e-15)
    assert small.overrides[0]["t_end"] == 3.0
    assert small.overrides[0]["integrator.max_steps"] == 3 * sweep.STEPS_PER_SECOND


def test_range_step_random_and_lhs():
    sw = sweep.parse_sweep({"axes": {"control.f_d": {"start": 0.5, "stop": 1.5, "step": 0.25},
                                     "model.alpha": {"low": 50, "high": 150, "samples": 4,
                                                     "seed": 7}}})
    fd = sorted({p["control.f_d"] for p in sw.points})
    np.testing.assert_allclose(fd, [0.5, 0.75, 1.0, 1.25, 1.5])
    al = [p["model.alpha"] for p in sw.points[:4]]
    np.testing.assert_array_equal(al, np.random.default_rng(7).uniform(50, 150, 4))
    again = sweep.parse_sweep({"axes": {"control.f_d": [1.0], "model.alpha": {
        "low": 50, "high": 150, "samples": 4, "seed": 7}}})
    assert [p["model.alpha"] for p in again.points] == al
    n = 10
    lhs = sweep.parse_sweep({"design": "lhs", "samples": n, "seed": 3, "axes": {
        "control.f_d": {"low": 0.5, "high": 1.5}, "grasp.x[2]": {"start": -1e-3, "stop": 1e-3,
                                                                 "relative": True},
        "fingers": [2, 3]}})
    assert lhs.n == 2 * n
    for name, (lo, hi) in (("control.f_d", (0.5, 1.5)), ("grasp.x[2]", (-1e-3, 1e-3))):
        u = (np.array([p[name] for p in lhs.points[::2]]) - lo) / (hi - lo)
        # a Latin hypercube: each of the n equal strata holds exactly one sample
        assert sorted(np.floor(u * n).astype(int)) == list(range(n))
    # the same point is run with two and with three fingers
    assert lhs.points[0]["control.f_d"] == lhs.points[1]["control.f_d"]
    assert {lhs.points[0]["fingers"], lhs.points[1]["fingers"]} == {2, 3}


def test_derived_axes_keep_the_grasp():
    sw = sweep.parse_sweep({"axes": {"box.width": [0.024], "box.depth": [0.03],
                                     "scale.C": [2.0], "fingers": [2, 3]}})
    base = ik.current_grasp(params.table1())
    for p, ov in zip(sw.points, sw.overrides):
        P = params.from_dict(None, ov)
        assert P.object.shape.W_m == P.object.shape.W_t == 0.012 and P.object.shape.D_i == P.object.shape.d == 0.015
        assert any("uniform-box" in n for n in P.notes)
        for f in P.hand:
            np.testing.assert_allclose(np.diag(f.C), 2 * np.diag(params.table1().finger(
                f.name).C), rtol=1e-15)
        got = ik.current_grasp(P)
        for f in P.hand:  # contacts and penetrations kept on the resized box (by IK)
            assert abs(got["delta_r"][f.name] - base["delta_r"][f.name]) < 1e-9
            np.testing.assert_allclose(got[f.name], base[f.name], atol=1e-9)
        assert p["fingers"] == P.fingers


def test_linked_axis_and_two_finger_index_note():
    sw = sweep.parse_sweep({"axes": {"grasp.middle[0],grasp.thumb[0]": [-0.002],
                                     "index.eta": [0.2], "fingers": [2, 3]}})
    ov = sw.overrides[0]
    assert ov["grasp.middle"][0] == ov["grasp.thumb"][0] == -0.002
    assert any("two-finger runs ignore the index axes: index.eta" in n for n in sw.notes)
    P2 = params.from_dict(None, sw.overrides[0])
    assert P2.fingers == 2 and any("ignored index.eta" in n for n in P2.notes)


def test_settling_time():
    t = np.arange(6.0)
    assert sweep.settling_time(t, np.array([1, 1e-2, 5e-4, 2e-3, 5e-4, 1e-4]), 1e-3) == 4.0
    assert sweep.settling_time(t, np.array([1, 1, 1, 1, 1, 2e-3]), 1e-3) is None
    assert sweep.settling_time(t, np.full(6, 1e-5), 1e-3) == 0.0
    assert sweep.settling_time(t, np.array([0, 0, 0, 0, 1e-3, 0]), 1e-3) == 5.0


def test_classified_rows(reference):
    """At least two classes; the invalid grasp is a row that names the finger."""
    classes = set(reference["class"])
    assert {"converged", "not_settled", "invalid_initial"} <= classes, classes
    bad = reference[reference["class"] == "invalid_initial"]
    assert (bad["fingers"] == 3).all() and (bad["object.x0[0]"] < 0).all()
    assert bad["message"].str.contains("index: contact lost").all()
    conv = reference[reference["class"] == "converged"]
    assert conv["settling_time"].between(0.5, 3.0).all()
    assert (conv["speed_final"] < 1e-3).all() and conv["cert_passed"].all()
    assert reference["run"].tolist() == list(range(18))


def test_rim_crossings_are_columns_counted_in_the_summary(small, reference, table1_run):
    """Every run starts in Table I's posture, whose middle fingertip passes its rim within
    0.2 s (docs/model.md §12): rim_time_middle is set in every simulated run. The one at Table
    I's own pose crosses when the 10 s Table I run does — located here from its rim-angle
    output by linear interpolation between the samples around π/2. The summary counts the
    runs that crossed, per column, and says so."""
    ran = reference[reference["class"] != "invalid_initial"]
    assert ran["rim_time_middle"].between(0.0, 0.2).all()
    assert ran["rim_time_thumb"].isna().all() and ran["friction_time_middle"].isna().all()
    at_table1 = ran[(ran["fingers"] == 3) & (ran["object.x0[0]"] == 0.0)   # offsets (relative)
                    & (ran["object.x0[2]"] == 0.0)]
    a = np.ravel(table1_run["rim_angle_middle"])
    i = int(np.argmax(a > math.pi / 2))
    t = table1_run.t
    t_cross = t[i - 1] + (math.pi / 2 - a[i - 1]) / (a[i] - a[i - 1]) * (t[i] - t[i - 1])
    assert at_table1["rim_time_middle"].tolist() == [pytest.approx(t_cross, abs=1e-9)]
    s = sweep.summarise(reference, small)
    assert s["check_crossings"] == {"rim_time_middle": len(ran)}
    assert f"rim_time_middle in {len(ran)} runs" in sweep.summary_text(s, Path("out"))


def test_unreachable_grasp_is_a_row():
    sw = sweep.parse_sweep({"t_end": 0.01, "axes": {"grasp.x[0]": [0.005, 0.05]}})
    df = sweep.run_serial(sw)
    assert df["class"][0] in ("converged", "not_settled") and df["class"][1] == "unreachable"
    assert "index: fingertip centre misses its target" in df["message"][1]


# --------------------------------------------------------------------------- on Dask

def test_dask_equals_serial(small, small_file, reference, client, tmp_path):
    out = tmp_path / "out"
    res = sweep.run(small, out, client=client, progress=False)
    pd.testing.assert_frame_equal(res.table, reference, check_exact=True)
    pd.testing.assert_frame_equal(_parquet(out), reference, check_exact=True)
    assert len(list((out / "parts").glob("part-*.parquet"))) == 18  # batch_size = 1
    s = json.loads((out / "summary.json").read_text())
    assert s["by_fingers"]["2"]["classes"] == {"converged": 9}
    assert s["paired"]["two_only"] == 9
    assert (out / "map.png").stat().st_size > 10_000
    # `--scheduler ADDRESS`: the same sweep on an existing cluster, through the CLI
    out2 = tmp_path / "out2"
    rc = cli.main(["sweep", "--config", str(small_file), "--out", str(out2), "-q",
                   "--scheduler", client.scheduler.address])
    assert rc == 0
    pd.testing.assert_frame_equal(_parquet(out2), reference, check_exact=True)


def test_maps_in_the_format_asked(small, reference, tmp_path):
    from tripfinger.plotting.figures import FigureOutput
    files = sweep.write_maps(reference, small, tmp_path, figures=FigureOutput("pdf"))
    assert [p.name for p in files] == ["map.pdf"]
    assert files[0].read_bytes()[:5] == b"%PDF-"


def test_killed_worker_loses_no_run(small, reference, client, tmp_path):
    """SIGKILL a worker that is running a batch: the batch is retried elsewhere."""
    killed: list[int] = []
    pids_before = set(client.run(os.getpid).values())

    def kill_one(c, path):
        if killed:
            return
        busy = [w for w, tasks in c.processing().items() if tasks]
        if not busy:
            return
        pid = c.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    out = tmp_path / "out"
    res = sweep.run(small, out, client=client, progress=False, maps=False, on_part=kill_one)
    assert killed, "no worker was busy when the first part arrived"
    pd.testing.assert_frame_equal(res.table, reference, check_exact=True)
    client.wait_for_workers(2, timeout=60)
    pids_after = set(client.run(os.getpid).values())
    assert killed[0] in pids_before and killed[0] not in pids_after


def test_stop_and_resume(small_file, reference, tmp_path):
    """Kill the whole sweep (client and workers) mid-way, then --resume it."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tripfinger.sweep", "--config", str(small_file), "--out",
           str(out), "--workers", "2", "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while len(list((out / "parts").glob("part-*.parquet"))) < 3:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no part files after 120 s"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_bytes() for p in (out / "parts").glob("part-*.parquet")}
    assert 3 <= len(before) < 18 and not (out / "runs.parquet").exists()
    again = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    table = _parquet(out)
    pd.testing.assert_frame_equal(table, reference, check_exact=True)
    assert table["run"].is_unique and len(table) == 18
    after = {p.name: p.read_bytes() for p in (out / "parts").glob("part-*.parquet")}
    assert all(after[k] == v for k, v in before.items())  # finished runs were not redone
    ids = [pd.read_parquet(out / "parts" / k)["run"].tolist() for k in after]
    assert sorted(sum(ids, [])) == list(range(18))
    s = json.loads((out / "summary.json").read_text())
    assert s["resumed_runs"] == len(before)


# --------------------------------------------------------------------------- bad input

BAD = [
    ('[axes]\n"object.mass" = [0.05]\n', ["unknown key 'object.mass'", "did you mean 'object.m'"]),
    ('[axes]\n"control.f_d" = []\n', ["control.f_d", "no values"]),
    ('[axes]\n"control.f_d" = {start = 0.5, stop = 1, num = 0}\n', ["no values", "num = 0"]),
    ('max_runs = 10\n[axes]\n"control.f_d" = {start = 0.5, stop = 1, num = 4}\n'
     '"model.alpha" = [50, 100, 150]\n', ["12 runs", "max_runs = 10"]),
    ('[axes]\n"control.f_d" = [1.0, -1.0]\n', ["control.f_d", "-1", "must be >= 0"]),
    ('[axes]\nfingers = [2, 4]\n', ["fingers", "must be 2 or 3"]),
    ('[axes]\n"object.x0[3]" = [0.0]\n', ["out of range"]),
    ('[axis]\n"control.f_d" = [1.0]\n', ["unknown key 'axis'", "did you mean 'axes'"]),
    ('t_end = 1.0\n', ["no [axes]"]),
    ('design = "lhs"\n[axes]\n"control.f_d" = {low = 1, high = 2}\n', ["samples = N"]),
    ('[axes]\n"control.f_d" = {start = 1, stop = 2, nun = 3}\n', ["did you mean 'num'"]),
    ('[axes\n', ["TOML syntax error", "line 1"]),
]


@pytest.mark.parametrize("text, words", BAD)
def test_bad_sweep_file(text, words, tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    rc = cli.main(["sweep", "--config", str(f), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("tripfinger: error:"), err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()


def test_out_folder_refusals(small_file, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "x.txt").write_text("keep")
    assert cli.main(["sweep", "--config", str(small_file), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert cli.main(["sweep", "--config", str(small_file), "--out", str(out), "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["x.txt"]
    (out / "sweep.json").write_text(json.dumps({"digest": "0" * 64}))
    assert cli.main(["sweep", "--config", str(small_file), "--out", str(out), "--resume"]) == 2
    assert "different sweep" in capsys.readouterr().err
    afile = tmp_path / "file"
    afile.write_text("")
    assert cli.main(["sweep", "--config", str(small_file), "--out", str(afile)]) == 2
    assert "is a file" in capsys.readouterr().err


def test_parse_errors_are_config_errors():
    with pytest.raises(ConfigError, match="map.x"):
        sweep.parse_sweep({"axes": {"control.f_d": [1.0]}, "map": {"x": "nope"}})


def test_sweep_file_overrides_from_the_command_line(tmp_path):
    """--set shrinks or changes a sweep without editing its file: a spec key of an axis
    (its name may hold dots and brackets), a whole axis, a top-level key, a base key; a
    key that names nothing, or a spec key of a list axis, is one clear error."""
    path = tmp_path / "s.toml"
    path.write_text('max_runs = 300\nt_end = 10.0\n[axes]\nfingers = [2, 3]\n'
                    '"object.xd0[0]" = {start = -1.0, stop = 1.0, num = 11}\n')
    full = sweep.load_sweep(path)
    assert full.n == 22
    small = sweep.load_sweep(path, {"axes.object.xd0[0].num": 3, "t_end": 2.0})
    assert small.n == 6 and small.t_end == 2.0
    xs = sorted({p["object.xd0[0]"] for p in small.points})
    assert xs == [-1.0, 0.0, 1.0]
    assert sweep.load_sweep(path, {"axes.fingers": [3]}).n == 11
    based = sweep.load_sweep(path, {"base.control.f_d": 0.5, "axes.fingers": [3]})
    assert based.base_data["control"]["f_d"] == 0.5
    for sets, words in (({"axes.nope.num": 3}, ["no axis", "nope"]),
                        ({"axes.fingers.num": 3}, ["list of values", "fingers"]),
                        ({"t_end.x": 1}, ["not a table"])):
        with pytest.raises(ConfigError) as e:
            sweep.load_sweep(path, sets)
        assert all(w in str(e.value) for w in words), str(e.value)


def test_sweep_model_option_selects_the_runs_model(tmp_path, capsys):
    """--model sets the base's model.name: an unknown model is bad input (exit 2, one line,
    nothing written)."""
    path = tmp_path / "s.toml"
    path.write_text('[axes]\n"control.f_d" = [1.0]\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", "--config", str(path), "--model", "no_such_model",
                     "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_model" in err[0], err
    assert not out.exists()
    sw = sweep.load_sweep(path, {"base.model.name": "two_finger"})
    assert sw.base_data["model"]["name"] == "two_finger"


def test_runs_table_has_a_column_per_finger_of_the_models_it_runs():
    """The per-finger columns follow the models a sweep runs (Sweep.fingers): a pair-only
    sweep has no index columns, a 2-and-3 sweep has the paper's three, in its order."""
    pair = sweep.parse_sweep({"base": {"model": {"name": "two_finger"}},
                              "axes": {"control.f_d": [1.0]}})
    both = sweep.parse_sweep({"axes": {"fingers": [2, 3]}})
    assert pair.fingers == ("middle", "thumb") and both.fingers == ("index", "middle", "thumb")
    cols = list(sweep.frame([], ["control.f_d"], pair.fingers).columns)
    assert "f_middle_final" in cols and not any("index" in c for c in cols)


# ----------------------------------------- the docs' sweep numbers against the sweeps now

@pytest.mark.slow
@pytest.mark.parametrize("name", ["push", "poses", "gains_size", "stiff", "unreachable"])
def test_docs_sweep_numbers_are_what_the_sweeps_give(name, tmp_path):
    """Each example sweep re-run (`tripfinger sweep --workers 2`, 1–3 min each) and measured
    by docsgen/sources/sweeps.py's own function, against docs/numbers/sweeps.json: every
    number the README and docs/README-sweep.md show except the wall times. Counts, classes
    and texts exactly. Runs are deterministic (the same input gives the same row bit for
    bit, whichever worker runs it), but another machine's rounding moves a run's numbers by
    its global error (< 1e-8 at rtol 1e-8, tests/test_simulate.py): the tolerances stored in
    sweeps.json (docsgen/sources/sweeps.py TOLERANCE; wall times are not compared)."""
    from docsgen.output import Output
    from docsgen.sources import sweeps as source
    out = Output("sweeps", tmp_path / "img", tmp_path / "work")
    (tmp_path / "img").mkdir()
    out.work.mkdir()
    getattr(source, name)(out)
    assert out.numbers
    assert_matches("sweeps", out.numbers)
