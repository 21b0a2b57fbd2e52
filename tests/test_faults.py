"""Faults while writing: a full disk or an I/O error at every write, SIGINT and
SIGKILL at named phase boundaries (the program pauses there on request: `tripfinger.base.phases`,
no sleeps), concurrent writers. Each asserts the folder is the old one intact or the new one
complete, no temporary litter, and the exit code of the contract."""
from __future__ import annotations

import errno
import json
import os
import select
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tripfinger.commands import cli
from tripfinger.storage import resultdir, results

SCRIPT = Path(sys.executable).with_name("tripfinger")
FAST = ["--t-end", "0.05", "-q"]          # a 50-sample run: the writes are what is tested
WAIT = 180                                 # s, for a phase to be reached (a cold start compiles)


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def litter(parent: Path) -> list[str]:
    """tripfinger's temporaries anywhere under `parent`: stage, aside, lock, atomic temps."""
    return sorted(str(p.relative_to(parent)) for p in parent.rglob(".*"))


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def complete(folder: Path) -> None:
    """A whole result folder: every file its marker lists, loadable, consistent."""
    s = summary(folder)
    assert sorted(s["files"]) == sorted(p.name for p in folder.iterdir())
    back = results.load(folder)
    assert back.status == s["status"] and len(back.t) == s["samples"]


class Paused:
    """A console-script run stopped at a phase: `.proc`, and `go()` to let it continue."""

    def __init__(self, proc: subprocess.Popen, fifo_dir: Path) -> None:
        self.proc, self.dir = proc, fifo_dir

    def go(self) -> None:
        fd = os.open(self.dir / "go", os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)

    def finish(self) -> tuple[int, str]:
        _, err = self.proc.communicate(timeout=WAIT)
        return self.proc.returncode, err


def _default_sigint() -> None:
    """A child of a background job inherits SIGINT ignored, and Python then keeps it so."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextmanager
def paused_at(phase: str, args: list[str], cwd: Path) -> Iterator[Paused]:
    """Start `tripfinger ARGS` with TRIPFINGER_TEST_PAUSE_AT=phase and return once it has
    reached the phase (it writes into a FIFO we hold open, then blocks on another)."""
    fifo_dir = cwd / "fifos"
    fifo_dir.mkdir()
    os.mkfifo(fifo_dir / "reached")
    os.mkfifo(fifo_dir / "go")
    rfd = os.open(fifo_dir / "reached", os.O_RDWR)  # never blocks; select waits for the line
    env = dict(os.environ, TRIPFINGER_TEST_PAUSE_AT=phase, TRIPFINGER_TEST_PAUSE_DIR=str(fifo_dir))
    proc = subprocess.Popen([str(SCRIPT), *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        ready, _, _ = select.select([rfd], [], [], WAIT)
        assert ready, f"{phase} not reached: {proc.poll()}"
        assert os.read(rfd, 200).decode().startswith(phase)
        yield Paused(proc, fifo_dir)
    finally:
        os.close(rfd)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for name in ("reached", "go"):
            (fifo_dir / name).unlink()
        fifo_dir.rmdir()


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("template") / "r"
    assert cli.main(["simulate", "--t-end", "0.03", "--out", str(folder), "-q"]) == 0
    return folder


@pytest.fixture
def old(template, tmp_path) -> tuple[Path, dict[str, bytes]]:
    """An existing, complete result folder `r` (t_end 0.03) and its bytes."""
    shutil.copytree(template, tmp_path / "r")
    return tmp_path / "r", tree(tmp_path / "r")


# ---------------------------------------------------------------------------------------------
# Signals at phase boundaries (real processes)


def test_sigint_while_integrating_writes_the_partial_run(tmp_path):
    """Replaces the sleep-based test: SIGINT after the first chunk of samples."""
    with paused_at("simulate.integrating", ["simulate", "--t-end", "200", "--out", "s", "-q"],
                   tmp_path) as run:
        run.proc.send_signal(signal.SIGINT)
        rc, err = run.finish()
    assert rc == 130 and "interrupted" in one_line(err)
    s = summary(tmp_path / "s")
    assert s["status"] == "interrupted" and 0 < s["t_reached"] < 200
    complete(tmp_path / "s")
    assert litter(tmp_path) == []


@pytest.mark.slow
def test_sigint_while_writing_keeps_the_old_folder(old, tmp_path):
    out, before = old
    with paused_at("write.staged", ["simulate", *FAST, "--out", "r", "--overwrite"],
                   tmp_path) as run:
        run.proc.send_signal(signal.SIGINT)
        rc, err = run.finish()
    line = one_line(err)
    assert rc == 130 and "nothing written" in line and "unchanged" in line
    assert tree(out) == before
    assert litter(tmp_path) == []


@pytest.mark.parametrize("phase", ["write.staged", pytest.param("write.plots",
                                                                 marks=pytest.mark.slow)])
def test_sigkill_while_building_then_next_run_recovers(old, tmp_path, phase):
    out, before = old
    with paused_at(phase, ["simulate", *FAST, "--out", "r", "--overwrite"], tmp_path) as run:
        run.proc.kill()
        run.finish()
    assert tree(out) == before                       # the old folder is whole
    assert resultdir.stage_path(out).exists()        # the half-built one is aside
    assert cli.main(["simulate", *FAST, "--out", str(out), "--overwrite"]) == 0
    assert summary(out)["t_end"] == 0.05
    complete(out)
    assert litter(tmp_path) == []


def test_sigkill_between_the_renames_restores_the_old_folder(old, tmp_path, capsys):
    out, before = old
    with paused_at("commit.between", ["simulate", *FAST, "--out", "r", "--overwrite"],
                   tmp_path) as run:
        run.proc.kill()
        run.finish()
    assert not out.exists() and resultdir.aside_path(out).is_dir()
    # the next writer puts the old folder back before it looks: it exists, so exit 2
    assert cli.main(["simulate", *FAST, "--out", str(out)]) == 2
    assert "exists" in one_line(capsys.readouterr().err)
    assert tree(out) == before
    assert litter(tmp_path) == []


def test_second_writer_is_refused_at_once(tmp_path, capsys):
    with paused_at("simulate.integrating", ["simulate", "--t-end", "0.2", "--out", "c", "-q"],
                   tmp_path) as run:
        rc = cli.main(["simulate", *FAST, "--out", str(tmp_path / "c"), "--overwrite"])
        line = one_line(capsys.readouterr().err)
        assert rc == 2 and "another tripfinger process" in line
        run.go()
        rc, err = run.finish()
    assert rc == 0, err
    assert summary(tmp_path / "c")["t_end"] == 0.2   # the first writer's run, whole
    complete(tmp_path / "c")
    assert litter(tmp_path) == []


@pytest.mark.slow
def test_animate_killed_mid_way_leaves_complete_files(old, tmp_path):
    out, before = old
    with paused_at("add.written", ["animate", "r", "--every", "10"], tmp_path) as run:
        run.proc.kill()
        run.finish()
    gif = out / "fig5_animation.gif"
    assert gif.read_bytes()[:6] == b"GIF89a" and gif.read_bytes()[-1:] == b";"
    assert {k: v for k, v in tree(out).items() if k in before} == before
    assert cli.main(["animate", str(out), "--every", "10", "-q"]) == 0
    assert "fig5_poses.png" in summary(out)["files"]
    assert litter(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# A full disk or an I/O error at each write (in process, by patching the writer)


WRITES = ["trajectory.h5", "fig6_delta_D.png", "fig7_velocity.png", "energy.png",
          "contact_forces.png", "summary.json"]


QUICK = {0, len(WRITES) - 1}   # the trajectory and the marker (after every plot); the rest: slow


@pytest.mark.parametrize("k, code", [
    pytest.param(k, code, marks=() if (k in QUICK and (code == errno.ENOSPC or k == 0))
                 else pytest.mark.slow, id=f"{w}-{errno.errorcode[code]}")
    for code in (errno.ENOSPC, errno.EIO) for k, w in enumerate(WRITES)])
def test_disk_error_at_each_write_keeps_the_old_folder(old, tmp_path, monkeypatch, capsys,
                                                      k, code):
    """The k-th file of the new folder fails as it lands: exit 3, one line naming the
    problem, the old folder intact, no temporary left."""
    out, before = old
    real = os.replace
    landed: list[str] = []

    def flaky(src, dst, *a, **kw):
        if resultdir.stage_path(out).name in str(dst):
            if len(landed) == k:
                raise OSError(code, os.strerror(code), str(dst))
            landed.append(Path(dst).name)
        return real(src, dst, *a, **kw)
    monkeypatch.setattr(os, "replace", flaky)
    rc = cli.main(["simulate", *FAST, "--out", str(out), "--overwrite"])
    line = one_line(capsys.readouterr().err)
    assert rc == 3 and os.strerror(code) in line and "nothing written" in line
    assert landed == WRITES[:k]
    assert tree(out) == before
    assert litter(tmp_path) == []


def test_full_disk_inside_a_write_of_trajectory(tmp_path, monkeypatch, capsys):
    """The disk fills half-way through trajectory.h5 (a short write): exit 3, no folder."""
    real = os.write

    def short(fd, data):
        if len(data) > 4096:
            real(fd, bytes(data[:4096]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)
    monkeypatch.setattr(os, "write", short)
    rc = cli.main(["simulate", *FAST, "--out", str(tmp_path / "n")])
    line = one_line(capsys.readouterr().err)
    assert rc == 3 and "No space left" in line and "no folder made" in line
    assert list(tmp_path.iterdir()) == []


def test_disk_error_while_adding_a_figure(old, tmp_path, monkeypatch, capsys):
    out, before = old
    real = os.replace

    def failing(src, dst, *a, **kw):
        if Path(dst).name == "fig5_poses.png":
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(dst))
        return real(src, dst, *a, **kw)
    monkeypatch.setattr(os, "replace", failing)
    rc = cli.main(["animate", str(out), "--every", "10", "-q"])
    line = one_line(capsys.readouterr().err)
    assert rc == 3 and "fig5_poses.png" in line and "Input/output error" in line
    after = tree(out)
    assert after["trajectory.h5"] == before["trajectory.h5"]
    assert after["fig5_animation.gif"][:6] == b"GIF89a" and "fig5_poses.png" not in after
    assert summary(out)["files"][-1] == "fig5_animation.gif"
    assert litter(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# --overwrite deletes only what tripfinger wrote


def _user_folder(root: Path) -> dict[str, bytes]:
    (root / "sub").mkdir(parents=True)
    (root / "notes.txt").write_text("mine\n")
    (root / "sub" / "data.csv").write_text("1,2\n")
    return tree(root)


@pytest.mark.parametrize("argv", [["simulate", *FAST], ["spin"]], ids=["simulate", "spin"])
def test_overwrite_refuses_a_folder_tripfinger_did_not_write(tmp_path, capsys, argv):
    before = _user_folder(tmp_path / "u")
    rc = cli.main([*argv, "--out", str(tmp_path / "u"), "--overwrite"])
    line = one_line(capsys.readouterr().err)
    assert rc == 2 and "notes.txt" in line and "sub" in line and "did not write" in line
    assert tree(tmp_path / "u") == before


def test_overwrite_refuses_a_result_with_a_users_file_added(old, tmp_path, capsys):
    out, before = old
    (out / "my_plot.png").write_bytes(b"mine")
    assert cli.main(["simulate", *FAST, "--out", str(out), "--overwrite"]) == 2
    assert "my_plot.png" in one_line(capsys.readouterr().err)
    assert tree(out) == {**before, "my_plot.png": b"mine"}


def test_overwrite_replaces_tripfinger_files_including_added_figures(old, tmp_path):
    out, _ = old
    assert cli.main(["animate", str(out), "--every", "10", "-q"]) == 0
    assert cli.main(["simulate", *FAST, "--out", str(out), "--overwrite"]) == 0
    assert not (out / "fig5_animation.gif").exists()   # the old animation went with its run
    complete(out)
    assert litter(tmp_path) == []


def test_add_files_is_public_and_atomic(old, tmp_path):
    """The function other commands (a stability report) use to add to a result folder."""
    out, before = old
    paths = resultdir.add_files(out, {"stability.json": lambda p: p.write_text("{}\n")})
    assert paths == [out / "stability.json"] and "stability.json" in summary(out)["files"]
    with pytest.raises(ZeroDivisionError):
        resultdir.add_files(out, {"bad.json": lambda p: (p.write_text("{"), 1 / 0)})
    assert not (out / "bad.json").exists() and litter(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# A sweep: the parts folder is the resumable unit

TINY_SWEEP = 't_end = 0.05\nbatch_size = 1\n[axes]\n"control.f_d" = [0.8, 1.0, 1.2]\n'


@pytest.mark.slow
def test_sweep_sigint_after_a_part_then_resume(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    args = ["sweep", "--config", "tiny.toml", "--out", "sw", "--workers", "1", "-q"]
    with paused_at("sweep.part", args, tmp_path) as run:
        run.proc.send_signal(signal.SIGINT)
        rc, err = run.finish()
    line = one_line(err)
    assert rc == 130 and "--resume" in line and "runs are stored" in line
    parts = sorted((tmp_path / "sw" / "parts").iterdir())
    assert parts and all(not p.name.startswith(".") for p in parts)
    assert not (tmp_path / "sw" / "runs.parquet").exists()
    proc = subprocess.run([str(SCRIPT), *args, "--resume"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=WAIT)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    import pandas as pd
    assert sorted(pd.read_parquet(tmp_path / "sw" / "runs.parquet")["run"]) == [0, 1, 2]
    assert litter(tmp_path) == []


@pytest.mark.slow
def test_sweep_overwrite_interrupted_keeps_the_old_sweep(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    args = ["sweep", "--config", "tiny.toml", "--out", "sw", "--workers", "1", "-q"]
    assert subprocess.run([str(SCRIPT), *args], cwd=tmp_path, timeout=WAIT).returncode == 0
    before = tree(tmp_path / "sw")
    with paused_at("sweep.part", [*args, "--overwrite"], tmp_path) as run:
        run.proc.send_signal(signal.SIGINT)
        rc, err = run.finish()
    assert rc == 130 and "old sweep" in one_line(err) and "unchanged" in one_line(err)
    assert tree(tmp_path / "sw") == before
    assert litter(tmp_path) == []


@pytest.fixture
def threaded_client():
    """A Dask client on threads in this process, so a patched function is what runs."""
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=":0")
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_sweep_task_failing_after_retries_is_exit_3_and_keeps_parts(tmp_path, monkeypatch,
                                                                     threaded_client):
    from tripfinger import sweep
    from tripfinger.base.errors import EnvironmentFailure, exit_code
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    sw = sweep.load_sweep(tmp_path / "tiny.toml")
    real = sweep.run_batch

    def dies_on_run_1(batch, ctx):
        if any(i == 1 for i, _, _ in batch):
            raise OSError("worker lost its disk")
        return real(batch, ctx)
    monkeypatch.setattr(sweep.orchestrate, "run_batch", dies_on_run_1)
    with pytest.raises(EnvironmentFailure) as exc:
        sweep.run(sw, tmp_path / "sw", client=threaded_client, progress=False, maps=False)
    msg = str(exc.value)
    assert exit_code(exc.value) == 3 and "after 2 retries" in msg and "--resume" in msg
    assert "worker lost its disk" in msg
    stored = sweep._done_ids(tmp_path / "sw")
    assert 1 not in stored and f"{len(stored)} of 3 runs are stored" in msg
    assert not (tmp_path / "sw" / "runs.parquet").exists()


def test_sweep_with_runs_that_raised_is_exit_1_with_the_table(tmp_path, monkeypatch, capsys,
                                                              threaded_client):
    from tripfinger import sweep
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    real = sweep.runs.simulate  # the name the sweep's run calls

    def broken_for_f_d_1(params, *a, **kw):
        if params.block("control.f_d") == 1.0:
            raise RuntimeError("a bug")
        return real(params, *a, **kw)
    monkeypatch.setattr(sweep.runs, "simulate", broken_for_f_d_1)
    monkeypatch.setattr(sweep.orchestrate, "_client",
                        lambda scheduler, workers: (threaded_client, None))
    rc = cli.main(["sweep", "--config", str(tmp_path / "tiny.toml"), "--out",
                   str(tmp_path / "sw"), "-q"])
    line = one_line(capsys.readouterr().err)
    assert rc == 1 and "1 of 3 runs failed" in line
    import pandas as pd
    table = pd.read_parquet(tmp_path / "sw" / "runs.parquet")
    assert list(table["class"] == "error") == [False, True, False]
