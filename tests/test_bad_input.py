"""Bad input through the CLI: for every command and every input file type,
one line naming the key or file, the value and what is allowed; exit code 2; no traceback;
nothing written. And atomic writes: an interrupted write leaves no partial file."""
from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tripfinger.commands import cli
from tripfinger.config import params
from tripfinger.storage import results
from tripfinger.base.errors import ConfigError, InitialStateError
from tripfinger.config.params import from_dict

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
    # the contact model (docs/model.md §15)
    ("contact-model-unknown", ["--set", "contact.model='sticky'"], ["contact.model", "sticky",
                                                                    "rolling, coulomb"]),
    ("coulomb-without-mu", ["--set", "contact.model='coulomb'"],
     ["contact.model", "needs contact.mu_static"]),
    ("mu-kinetic-above-static", ["--set", "contact.model='coulomb'", "--set",
                                 "contact.mu_static=0.5", "--set", "contact.mu_kinetic=0.8"],
     ["contact.mu_kinetic", "0.8", "must not exceed"]),
    ("mu-negative", ["--set", "contact.model='coulomb'", "--set", "index.mu_static=-1"],
     ["index.mu_static", "-1", ">= 0"]),
]


# Every other command and input file type: (id, argv, words, setup). `setup(workdir, good)`
# makes the files the case needs; `good` is a complete result folder (t_end 0.03, no plots).
SWEEP_OK = '[axes]\n"control.f_d" = [0.5, 1.0]\n'


def _bytes(name: str, data: bytes):
    return lambda wd, good: (wd / name).write_bytes(data)


def _fifo(name: str):
    return lambda wd, good: os.mkfifo(wd / name)


def _result(edit=None, summary=None, drop_summary: bool = False):
    """A copy of the good result folder as `r`, its trajectory edited by `edit(h5)`."""
    def setup(wd: Path, good: Path) -> None:
        import h5py
        shutil.copytree(good, wd / "r")
        if edit is not None:
            with h5py.File(wd / "r" / "trajectory.h5", "r+") as h5:
                edit(h5)
        if summary is not None:
            (wd / "r" / "summary.json").write_bytes(summary)
        if drop_summary:
            (wd / "r" / "summary.json").unlink()
    return setup


def _attr(key: str, value):
    def edit(h5):
        if value is None:
            del h5.attrs[key]
        else:
            h5.attrs[key] = value
    return edit


def _dataset(name: str, data=None, attrs: dict | None = None):
    def edit(h5):
        if data is not None:
            del h5[name]
            h5.create_dataset(name, data=data)
            for k, v in (attrs or {}).items():
                h5[name].attrs[k] = v
        else:
            for k, v in (attrs or {}).items():
                h5[name].attrs[k] = v
    return edit


def _drop(name: str):
    def edit(h5):
        del h5[name]
    return edit


def _foreign_h5(wd: Path, good: Path) -> None:
    import h5py
    (wd / "r").mkdir()
    with h5py.File(wd / "r" / "trajectory.h5", "w") as h5:
        h5.create_dataset("temperature", data=np.arange(5.0))


def _empty_run(wd: Path, good: Path) -> None:
    from tripfinger.run.simulate import simulate
    res = simulate(from_dict(), t_end=0.01)
    empty = replace(res, t=res.t[:0], x=res.x[:0], y=res.y[:0])
    results.write(empty, wd / "r", command="empty", plots=False)


def _sweep_resume(sweep_json: bytes | None = None, part: bytes | None = None):
    """A sweep folder `sw` for sweep.toml: its sweep.json (the real digest unless given)
    and one part file."""
    def setup(wd: Path, good: Path) -> None:
        from tripfinger import sweep
        (wd / "sweep.toml").write_text(SWEEP_OK)
        (wd / "sw" / "parts").mkdir(parents=True)
        man = sweep_json if sweep_json is not None else json.dumps(
            {"format": "tripfinger-sweep/1", "digest": sweep.load_sweep(wd / "sweep.toml").digest(),
             "points": [], "runs": 2}).encode()
        (wd / "sw" / "sweep.json").write_bytes(man)
        if part is not None:
            (wd / "sw" / "parts" / "part-000000-000000-abc.parquet").write_bytes(part)
    return setup


def _user_folder(name: str, *files: str):
    def setup(wd: Path, good: Path) -> None:
        (wd / name / "sub").mkdir(parents=True)
        for f in files:
            (wd / name / f).write_text("mine\n")
    return setup


def _with_sweep(text: str):
    return lambda wd, good: (wd / "sweep.toml").write_text(text)


def _spin_files(wd: Path, good: Path) -> None:
    (wd / "sp").mkdir()
    (wd / "sp" / "spin.csv").write_text("old\n")


SIM = ["simulate", "--t-end", "0.05"]
SW = ["sweep", "--config", "sweep.toml", "--out", "sw"]
MORE = [
    # simulate: config files and bounds
    ("config-not-utf8", [*SIM, "--config", "bin.toml"], ["bin.toml", "not UTF-8", "byte 0"],
     _bytes("bin.toml", b"\xff\xfe[object]\n")),
    ("config-latin1", [*SIM, "--config", "l1.toml"], ["l1.toml", "not UTF-8"],
     _bytes("l1.toml", "# café\n[object]\nm = 0.05\n".encode("latin-1"))),
    ("config-fifo", [*SIM, "--config", "pipe.toml"], ["pipe.toml", "not a regular file"],
     _fifo("pipe.toml")),
    ("config-folder", [*SIM, "--config", "."], ["'.'", "not a regular file"], None),
    ("config-dev-null", [*SIM, "--config", "/dev/null"], ["/dev/null", "not a regular file"],
     None),
    ("config-huge", [*SIM, "--config", "big.toml"], ["big.toml", "larger than 1 MiB"],
     _bytes("big.toml", b"# " + b"x" * (2 << 20) + b"\n")),
    ("config-utf16", [*SIM, "--config", "u16.toml"], ["u16.toml", "not UTF-8"],
     _bytes("u16.toml", "[object]\nm = 0.05\n".encode("utf-16"))),
    ("max-steps-beyond-c-long", [*SIM, "--set", "integrator.max_steps=99999999999999999999"],
     ["integrator.max_steps", "C long"], None),
    ("max-steps-float", [*SIM, "--set", "integrator.max_steps=1e30"],
     ["integrator.max_steps", "expected an integer"], None),
    ("max-steps-zero", [*SIM, "--set", "integrator.max_steps=0"],
     ["integrator.max_steps", "[1, "], None),
    ("max-steps-bool", [*SIM, "--set", "integrator.max_steps=true"],
     ["integrator.max_steps", "expected an integer"], None),
    ("dt-out-tiny", [*SIM, "--set", "integrator.dt_out=1e-12"],
     ["dt_out", "output samples", "more than the limit"], None),
    ("dt-out-negative", [*SIM, "--set", "integrator.dt_out=-1e-3"],
     ["integrator.dt_out", "> 0"], None),
    ("h-max-zero", [*SIM, "--set", "integrator.h_max=0"], ["integrator.h_max", "> 0"], None),
    ("method-unknown", [*SIM, "--set", "integrator.method=rk4"],
     ["integrator.method", "rk4", "dop853"], None),
    ("t-end-huge", ["simulate", "--t-end", "1e9"], ["t_end", "more than the limit"], None),
    ("t-end-1e300", ["simulate", "--t-end", "1e300"], ["t_end", "more than the limit"], None),
    ("inertia-overflow", [*SIM, "--set", "object.I=[1e308, 1e308, 1e308]"],
     ["object.I", "too large", "overflows"], None),
    ("height-overflow", [*SIM, "--set", "object.h=1e200"], ["object.h", "too large"], None),
    ("out-exists", [*SIM, "--out", "r"], ["'r'", "exists", "--overwrite"], _result()),
    ("out-foreign-overwrite", [*SIM, "--out", "u", "--overwrite"],
     ["'u'", "did not write", "notes.txt", "sub"], _user_folder("u", "notes.txt")),
    ("out-result-plus-user-file", [*SIM, "--out", "r", "--overwrite"], ["did not write",
                                                                      "mine.txt"],
     lambda wd, good: (_result()(wd, good), (wd / "r" / "mine.txt").write_text("x"))),
    # animate: every file of a result folder
    ("animate-no-folder", ["animate", "nowhere"], ["nowhere", "no such result folder"], None),
    ("animate-not-a-result", ["animate", "u"], ["'u'", "no trajectory.h5"],
     _user_folder("u", "notes.txt")),
    ("animate-text-as-h5", ["animate", "t"], ["trajectory.h5", "not an HDF5 file"],
     lambda wd, good: ((wd / "t").mkdir(), (wd / "t" / "trajectory.h5").write_text("hello"))),
    ("animate-foreign-h5", ["animate", "r"], ["trajectory.h5", "not written by tripfinger"],
     _foreign_h5),
    ("animate-no-format", ["animate", "r"], ["not written by tripfinger"],
     _result(_attr("format", None))),
    ("animate-params-not-json", ["animate", "r"], ["'params'", "not JSON"],
     _result(_attr("params", "{object: oops"))),
    ("animate-params-bad-value", ["animate", "r"], ["'params'", "object.m", "> 0"],
     _result(_attr("params", json.dumps({"object": {"m": -1.0}})))),
    ("animate-params-unknown-key", ["animate", "r"], ["'params'", "unknown key"],
     _result(_attr("params", json.dumps({"objekt": {"m": 1.0}})))),
    ("animate-params-list", ["animate", "r"], ["'params'", "expected dict"],
     _result(_attr("params", "[1, 2]"))),
    ("animate-model-unknown", ["animate", "r"], ["model 'four_finger'"],
     _result(_attr("model", "four_finger"))),
    ("animate-model-missing", ["animate", "r"], ["'model'", "missing"],
     _result(_attr("model", None))),
    ("animate-model-mismatch", ["animate", "r"], ["datasets are for model 'two_finger'"],
     lambda wd, good: _two_finger_with_three_params(wd)),
    ("animate-status-missing", ["animate", "r"], ["'status'", "missing"],
     _result(_attr("status", None))),
    ("animate-certificate-not-json", ["animate", "r"], ["'certificate'", "not JSON"],
     _result(_attr("certificate", "passed"))),
    ("animate-certificate-fields", ["animate", "r"], ["certificate", "expected the fields"],
     _result(_attr("certificate", json.dumps({"passed": True})))),
    ("animate-certificate-passed-type", ["animate", "r"], ["certificate.passed", "true or false"],
     lambda wd, good: _result(_cert_edit("passed", "yes"))(wd, good)),
    ("animate-certificate-number-type", ["animate", "r"], ["certificate.E0", "expected a number"],
     lambda wd, good: _result(_cert_edit("E0", "big"))(wd, good)),
    ("animate-event-type", ["animate", "r"], ["'event'", "expected dict or NoneType"],
     _result(_attr("event", "[1]"))),
    ("animate-stats-type", ["animate", "r"], ["'stats'", "expected dict"],
     _result(_attr("stats", "3"))),
    ("animate-short-dataset", ["animate", "r"], ["'f_index'", "has shape", "expected"],
     _result(_dataset("f_index", np.zeros(3), {"kind": "output", "offset": 0, "size": 1}))),
    ("animate-missing-dataset", ["animate", "r"], ["'object.quat'", "missing"],
     _result(_drop("object.quat"))),
    ("animate-missing-t", ["animate", "r"], ["no 1-D dataset 't'"], _result(_drop("t"))),
    ("animate-t-2d", ["animate", "r"], ["no 1-D dataset 't'"],
     _result(_dataset("t", np.zeros((3, 2))))),
    ("animate-wrong-offset", ["animate", "r"], ["'object.x'", "differ from the model's"],
     _result(_dataset("object.x", attrs={"offset": 7}))),
    ("animate-wrong-columns", ["animate", "r"], ["'object.x'"],
     _result(_dataset("object.x", np.zeros((4, 2)), {"kind": "state", "offset": 0,
                                                    "size": 3}))),
    ("animate-int-dataset", ["animate", "r"], ["'speed'", "not a dataset of floats"],
     _result(_dataset("speed", np.zeros(4, dtype=np.int64)))),
    ("animate-group", ["animate", "r"], ["'extra'", "not a dataset"],
     _result(lambda h5: h5.create_group("extra"))),
    ("animate-summary-not-json", ["animate", "r"], ["summary.json", "not valid JSON"],
     _result(summary=b"{status: ok")),
    ("animate-summary-not-utf8", ["animate", "r"], ["summary.json", "not UTF-8"],
     _result(summary=b'{"format": "\xff"}')),
    ("animate-summary-no-format", ["animate", "r"], ["summary.json", "not a tripfinger summary"],
     _result(summary=b'{"status": "success"}')),
    ("animate-summary-list", ["animate", "r"], ["summary.json", "not a tripfinger summary"],
     _result(summary=b"[]")),
    ("animate-no-samples", ["animate", "r"], ["no samples to draw"], _empty_run),
    ("animate-fps-zero", ["animate", "r", "--fps", "0"], ["--fps", "positive"], _result()),
    ("animate-fps-nan", ["animate", "r", "--fps", "nan"], ["--fps", "positive"], _result()),
    ("animate-every-zero", ["animate", "r", "--every", "0"], ["--every", ">= 1"], None),
    ("animate-every-word", ["animate", "r", "--every", "some"], ["--every", "not an integer"],
     None),
    # sweep: the sweep file, its bounds, the scheduler, resume files
    ("sweep-missing", SW, ["sweep.toml", "cannot be read"], None),
    ("sweep-not-utf8", SW, ["sweep.toml", "not UTF-8"],
     _bytes("sweep.toml", b"[axes]\n\"control.f_d\" = [1.0] # \xe9\n")),
    ("sweep-fifo", SW, ["sweep.toml", "not a regular file"], _fifo("sweep.toml")),
    ("sweep-huge-num", SW, ["num = 1e+09", "more than max_runs"],
     _with_sweep('[axes]\n"control.f_d" = {start = 0.5, stop = 1, num = 1000000000}\n')),
    ("sweep-tiny-step", SW, ["step", "more than max_runs"],
     _with_sweep('[axes]\n"control.f_d" = {start = 0.5, stop = 1, step = 1e-300}\n')),
    ("sweep-huge-samples", SW, ["samples", "more than max_runs"],
     _with_sweep('[axes]\n"control.f_d" = {low = 0.5, high = 1, samples = 10000000000}\n')),
    ("sweep-lhs-huge", SW, ["samples", "more than max_runs"],
     _with_sweep('design = "lhs"\nsamples = 100000000000\n'
                 '[axes]\n"control.f_d" = {low = 0.5, high = 1}\n')),
    ("sweep-max-runs-huge", SW, ["max_runs", "at most"],
     _with_sweep('max_runs = 1000000000000\n' + SWEEP_OK)),
    ("sweep-grid-product", SW, ["1000000 runs", "max_runs = 1000"],
     _with_sweep('[axes]\n"control.f_d" = {start = 0.5, stop = 1, num = 1000}\n'
                 '"model.alpha" = {start = 1, stop = 100, num = 1000}\n')),
    ("sweep-steps-overflow", SW, ["steps_per_second", "C long"],
     _with_sweep('steps_per_second = 1e300\n' + SWEEP_OK)),
    ("sweep-t-end-huge", SW, ["t_end", "more than the limit"],
     _with_sweep('t_end = 1e12\n' + SWEEP_OK)),
    ("sweep-scheduler-garbage", [*SW, "--scheduler", "not an address"],
     ["--scheduler", "not a scheduler address"], _with_sweep(SWEEP_OK)),
    ("sweep-scheduler-port", [*SW, "--scheduler", "tcp://localhost:99999"],
     ["--scheduler", "not a scheduler address"], _with_sweep(SWEEP_OK)),
    ("sweep-scheduler-protocol", [*SW, "--scheduler", "gopher://host:70"],
     ["--scheduler", "not a scheduler address"], _with_sweep(SWEEP_OK)),
    ("sweep-resume-corrupt-part", [*SW, "--resume"], ["part file", "unreadable", "--resume"],
     _sweep_resume(part=b"PAR1 this is not parquet")),
    ("sweep-resume-manifest-not-json", [*SW, "--resume"], ["sweep.json", "not valid JSON"],
     lambda wd, good: _sweep_resume(sweep_json=b"{digest")(wd, good)),
    ("sweep-resume-manifest-not-utf8", [*SW, "--resume"], ["sweep.json", "not UTF-8"],
     lambda wd, good: _sweep_resume(sweep_json=b'{"digest": "\xff"}')(wd, good)),
    ("sweep-resume-manifest-list", [*SW, "--resume"], ["sweep.json", "no digest"],
     lambda wd, good: _sweep_resume(sweep_json=b"[]")(wd, good)),
    ("sweep-resume-foreign-parquet", [*SW, "--resume"], ["part file", "unreadable"],
     lambda wd, good: _sweep_resume(part=_parquet_bytes({"x": [1.0]}))(wd, good)),
    ("sweep-resume-run-not-int", [*SW, "--resume"], ["part file", "not integers"],
     lambda wd, good: _sweep_resume(part=_parquet_bytes({"run": ["a"]}))(wd, good)),
    ("sweep-base-overflow", SW, ["sweep.toml", "overflows"],
     _with_sweep('[base.object]\nh = 1e200\n' + SWEEP_OK)),
    ("sweep-overwrite-foreign", [*SW, "--overwrite"], ["did not write", "notes.txt", "sub"],
     lambda wd, good: (_with_sweep(SWEEP_OK)(wd, good),
                       _user_folder("sw", "notes.txt")(wd, good))),
    ("sweep-overwrite-result-folder-with-user-file", [*SW, "--overwrite"],
     ["did not write", "mine.txt"],
     lambda wd, good: (_with_sweep(SWEEP_OK)(wd, good), shutil.copytree(good, wd / "sw"),
                       (wd / "sw" / "mine.txt").write_text("x"))),
    ("sweep-out-is-file", ["sweep", "--config", "sweep.toml", "--out", "afile"], ["is a file"],
     _with_sweep(SWEEP_OK)),
    ("sweep-workers-zero", [*SW, "--workers", "0"], ["--workers", ">= 1"], None),
    # spin: its output folder
    ("spin-out-is-file", ["spin", "--out", "afile"], ["afile", "not a directory"], None),
    ("spin-out-foreign", ["spin", "--out", "u", "--overwrite"], ["did not write", "notes.txt"],
     _user_folder("u", "notes.txt")),
    ("spin-out-exists", ["spin", "--out", "sp"], ["exists", "--overwrite"], _spin_files),
    ("spin-out-unwritable", ["spin", "--out", "/proc/tripfinger-spin"], ["cannot be written"],
     None),
    # the command line itself
    ("no-command", [], ["required", "COMMAND"], None),
    ("unknown-command", ["frobnicate"], ["invalid choice", "frobnicate"], None),
]


def _parquet_bytes(columns: dict) -> bytes:
    import io

    import pandas as pd
    buf = io.BytesIO()
    pd.DataFrame(columns).to_parquet(buf, index=False)
    return buf.getvalue()


def _cert_edit(key: str, value):
    def edit(h5):
        c = json.loads(h5.attrs["certificate"])
        c[key] = value
        h5.attrs["certificate"] = json.dumps(c)
    return edit


def _two_finger_with_three_params(wd: Path) -> None:
    """A two-finger trajectory whose params say three fingers."""
    from tripfinger.run.simulate import simulate
    res = simulate(from_dict({"fingers": 2}), t_end=0.01)
    results.write(res, wd / "r", command="two", plots=False)
    import h5py
    with h5py.File(wd / "r" / "trajectory.h5", "r+") as h5:
        p = json.loads(h5.attrs["params"])
        p["model"]["name"] = "three_finger"
        h5.attrs["params"] = json.dumps(p)


# --------------------------------------------------------------------------------------------
# Model folders, hand files, analysis commands and output paths: the trust boundary
# (tripfinger.compiled.trust, tripfinger.compiled.modelfiles, tripfinger.config.hand_values, outfolder.check_out_path)

ROOT = Path(__file__).resolve().parents[1]
PAIR = ROOT / "generated" / "two_finger"     # a model folder exactly as derive writes it
MSIM = ["simulate", "--model", "m", "--t-end", "0.02", "--out", "r2"]


def _model(trusted: bool = True, edit=None):
    """A copy of the shipped pair as the model folder `m` (trusted as it is unless not
    `trusted`), then `edit(folder)`: a folder derived elsewhere, or edited afterwards."""
    def setup(wd: Path, good: Path) -> None:
        from tripfinger.compiled import trust
        shutil.copytree(PAIR, wd / "m")
        if trusted:
            trust.record(wd / "m", "trusted")
        if edit is not None:
            edit(wd / "m")
    return setup


def _append(name: str, data: bytes):
    return lambda m: (m / name).write_bytes((m / name).read_bytes() + data)


def _manifest(change):
    """The manifest edited by `change(dict)` (or replaced by bytes), then trusted as it is:
    the hashes and checks of the folder itself must refuse it."""
    def edit(m: Path) -> None:
        from tripfinger.compiled import trust
        if isinstance(change, bytes):
            (m / "manifest.json").write_bytes(change)
        else:
            d = json.loads((m / "manifest.json").read_text())
            change(d)
            (m / "manifest.json").write_text(json.dumps(d))
        trust.record(m, "trusted")
    return edit


def _set(key: str, value):
    return lambda d: d.__setitem__(key, value)


def _hand(old: str | None = None, new: str = "", data: bytes | None = None):
    """hand.toml: the shipped pair's hand file with `old` replaced by `new` (or `data`)."""
    def setup(wd: Path, good: Path) -> None:
        if data is not None:
            (wd / "hand.toml").write_bytes(data)
            return
        text = (ROOT / "hands" / "two_finger.toml").read_text()
        assert old is None or old in text, old
        (wd / "hand.toml").write_text(text if old is None else text.replace(old, new, 1))
    return setup


def _extra_fingers(n: int) -> str:
    finger = ('\n[[finger]]\nname = "f{}"\nroot = [0.0, 0.0, 0.0]\njoints = [["y"], ["x"], '
              '["x"]]\nlink_axis = "y"\nface = "+Y"\nI1 = [1e-5, 1e-6, 1e-5]\n'
              'I2 = [1e-6, 3e-7, 1e-6]\nI3 = [6e-7, 2e-7, 6e-7]\nC = [1e-3, 1e-3, 1e-3]\n'
              'q0 = [0.0, 1.0, 1.0]\n')
    return "".join(finger.format(i) for i in range(n))


def _result_with_model(edit_model=None, edit_attrs=None):
    """A result `r` of the trusted model folder `m` (run here, 0.01 s), then edited."""
    def setup(wd: Path, good: Path) -> None:
        import h5py
        from tripfinger.run.simulate import simulate
        _model()(wd, good)
        res = simulate(from_dict({"model": {"name": str(wd / "m")}}), t_end=0.01)
        results.write(res, wd / "r", command="m", plots=False)
        if edit_model is not None:
            edit_model(wd)
        if edit_attrs is not None:
            with h5py.File(wd / "r" / "trajectory.h5", "r+") as h5:
                edit_attrs(h5)
    return setup


def _nan_state(h5) -> None:
    """The last sample's object position NaN (as a run that went non-finite leaves it)."""
    x, attrs = h5["object.x"][()], dict(h5["object.x"].attrs)
    x[-1, 0] = np.nan
    del h5["object.x"]
    h5.create_dataset("object.x", data=x).attrs.update(attrs)


def _link(name: str, target: str, make_target: bool = False):
    def setup(wd: Path, good: Path) -> None:
        if make_target:
            (wd / target).mkdir()
        os.symlink(target, wd / name)
    return setup


def _leftover(name: str, with_result: bool = False):
    """A user's folder named like tripfinger's stage or old folder of --out r."""
    def setup(wd: Path, good: Path) -> None:
        if with_result:
            shutil.copytree(good, wd / "r")
        (wd / name).mkdir()
        (wd / name / "thesis.tex").write_text("mine\n")
    return setup


def _in(sub: str, then=None):
    """Run from inside the folder `sub` of the workdir (made by `then` or empty)."""
    def setup(wd: Path, good: Path) -> None:
        if then is not None:
            then(wd, good)
        (wd / sub).mkdir(exist_ok=True)
        os.chdir(wd / sub)
    return setup


DEEP = b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n"
LONG = "x" * 250
NOT_UTF8 = os.fsdecode(b"r\xff")
HAND = ["derive", "--hand", "hand.toml", "--out", "hm"]
TRUST = [
    # --model DIR: whose folder, and is it as derived?
    ("model-untrusted", MSIM, ["not derived on this machine", "tripfinger trust"],
     _model(trusted=False)),
    ("model-c-edited", MSIM, ["model.c changed since it was trusted"],
     _model(edit=_append("model.c", b"\nint planted(void) { return 1; }\n"))),
    ("model-h-edited", MSIM, ["model.h changed"], _model(edit=_append("model.h", b"\n"))),
    ("model-outputs-edited", MSIM, ["outputs.c changed"],
     _model(edit=_append("outputs.c", b"\nint planted(void) { return 1; }\n"))),
    ("model-rhs-casadi-edited", MSIM, ["rhs.casadi changed"],
     _model(edit=_append("rhs.casadi", b" "))),
    ("model-defaults-edited", MSIM, ["table1.toml changed"],
     _model(edit=_append("table1.toml", b"\n# edited\n"))),
    ("model-manifest-edited", MSIM, ["manifest.json changed"],
     _model(edit=_append("manifest.json", b"\n"))),
    ("model-c-missing", MSIM, ["model.c missing"],
     _model(edit=lambda m: (m / "model.c").unlink())),
    ("model-c-and-record-edited", MSIM, ["model.c, model.h, outputs.c or outputs.h",
                                        "does not match the manifest"],
     _model(edit=lambda m: (_append("model.c", b"\n")(m), __import__("tripfinger.compiled.trust")
                            .compiled.trust.record(m, "trusted")))),
    ("model-rhs-and-record-edited", ["stability", "r"], ["rhs.casadi", "does not match"],
     _result_with_model(edit_model=lambda wd: (_append("rhs.casadi", b" ")(wd / "m"),
                                               __import__("tripfinger.compiled.trust").compiled.trust
                                               .record(wd / "m", "trusted")))),
    ("model-manifest-not-json", MSIM, ["manifest", "not valid JSON"],
     _model(edit=_manifest(b"{model: oops"))),
    ("model-manifest-not-utf8", MSIM, ["manifest", "not UTF-8"],
     _model(edit=_manifest(b'{"model": "\xff"}'))),
    ("model-manifest-list", MSIM, ["not a JSON object"], _model(edit=_manifest(b"[]"))),
    ("model-manifest-deep", MSIM, ["manifest", "nested deeper"],
     _model(edit=_manifest(b"[" * 100000 + b"]" * 100000))),
    ("model-manifest-huge", MSIM, ["manifest", "larger than 16 MiB"],
     _model(edit=_manifest(b" " * (17 << 20)))),
    ("model-manifest-fifo", MSIM, ["manifest", "not a regular file"],
     _model(edit=lambda m: ((m / "manifest.json").unlink(), os.mkfifo(m / "manifest.json")))),
    ("model-manifest-no-state", MSIM, ["manifest.json has no 'state'"],
     _model(edit=_manifest(lambda d: d.pop("state")))),
    ("model-manifest-no-hash", MSIM, ["no 'c_sources_sha256'"],
     _model(edit=_manifest(lambda d: d.pop("c_sources_sha256")))),
    ("model-manifest-layout-broken", MSIM, ["manifest.json is malformed"],
     _model(edit=_manifest(lambda d: d["state"].__setitem__("layout", [{"name": "x"}])))),
    ("model-name-a-path", MSIM, ["model = '../../evil'", "identifier"],
     _model(edit=_manifest(_set("model", "../../evil")))),
    ("model-name-too-long", MSIM, ["identifier", "at most 64"],
     _model(edit=_manifest(_set("model", "m" * 65)))),
    ("model-name-not-text", MSIM, ["manifest.json has no 'model' (str)"],
     _model(edit=_manifest(_set("model", 7)))),
    ("model-format-old", MSIM, ["manifest format 1", "re-derive"],
     _model(edit=_manifest(_set("format", 1)))),
    ("model-not-a-folder", ["simulate", "--model", "../nowhere/m", "--t-end", "0.02"],
     ["no manifest.json"], None),
    # tripfinger trust DIR
    ("trust-not-a-model-folder", ["trust", "u"], ["'u'", "not a model folder"],
     _user_folder("u", "notes.txt")),
    ("trust-missing-folder", ["trust", "nowhere"], ["'nowhere'", "not a model folder"], None),
    ("trust-inconsistent-folder", ["trust", "m"], ["model.c, model.h, outputs.c or outputs.h",
                                                   "does not match the manifest"],
     _model(trusted=False, edit=_append("model.c", b"\n"))),
    ("trust-bad-name", ["trust", "m"], ["identifier"],
     _model(trusted=False, edit=lambda m: _manifest(_set("model", "a/b"))(m))),
    # derive: the hand file through the bounded reader, its values before any derivation
    ("hand-not-utf8", HAND, ["hand file", "not UTF-8"], _hand(data=b"name = \"\xff\"\n")),
    ("hand-fifo", HAND, ["hand file", "not a regular file"], _fifo("hand.toml")),
    ("hand-dev-zero", ["derive", "--hand", "/dev/zero", "--out", "hm"],
     ["/dev/zero", "not a regular file"], None),
    ("hand-huge", HAND, ["hand file", "larger than 1 MiB"],
     _hand(data=b"# " + b"x" * (2 << 20) + b"\n")),
    ("hand-deep", HAND, ["hand file", "nested deeper"], _hand(data=DEEP)),
    ("hand-folder", ["derive", "--hand", ".", "--out", "hm"], ["not a regular file"], None),
    ("hand-missing", ["derive", "--hand", "none.toml", "--out", "hm"], ["cannot be read"], None),
    ("hand-nan-root", HAND, ["middle.root[0]", "nan", "finite"],
     _hand("root = [0.0, 0.0376, 0.0]", "root = [nan, 0.0376, 0.0]")),
    ("hand-zero-link", HAND, ["middle.l[1]", "> 0"],
     _hand("l = [0.05, 0.03, 0.02]", "l = [0.05, 0.0, 0.02]")),
    ("hand-negative-mass", HAND, ["middle.m[2]", "-0.02", "> 0"],
     _hand("m = [0.05, 0.03, 0.02]", "m = [0.05, 0.03, -0.02]")),
    ("hand-zero-radius", HAND, ["middle.r", "> 0"], _hand("r = 0.010", "r = 0.0")),
    ("hand-inf-stiffness", HAND, ["middle.k", "finite"], _hand("k = 3.0e5", "k = inf")),
    ("hand-mass-centre-off-link", HAND, ["middle.lg[0]", "on the link"],
     _hand("lg = [0.025, 0.015, 0.010]", "lg = [0.075, 0.015, 0.010]")),
    ("hand-nan-q0", HAND, ["q0[1]", "finite"],
     _hand("q0 = [0.0, 1.09, 0.95, -0.35]", "q0 = [0.0, nan, 0.95, -0.35]")),
    ("hand-inertia-not-physical", HAND, ["middle.I1", "positive definite"],
     _hand("I1 = [1.04e-5, 0.06e-5, 1.04e-5]", "I1 = [1.04e-5, -0.06e-5, 1.04e-5]")),
    ("hand-negative-damping", HAND, ["middle.xi", ">= 0"], _hand("xi = 500.0", "xi = -500.0")),
    ("hand-too-many-fingers", HAND, ["9 fingers", "at most 8"],
     lambda wd, good: (wd / "hand.toml").write_text(
         (ROOT / "hands" / "two_finger.toml").read_text().replace(
             'controller = "pair"', 'controller = "tahara"').replace(
             "eta = 0.1", "eta = 0.1\nGamma_N = [1e-4, 1e-4, 1e-4]") + _extra_fingers(7))),
    ("hand-too-many-joints", HAND, ["9 joints", "at most 8"],
     lambda wd, good: (wd / "hand.toml").write_text(
         (ROOT / "hands" / "two_finger.toml").read_text().replace(
             'joints = [["y", "x"], ["x"], ["x"]]',
             'joints = [["y", "x", "y", "x", "y", "x", "y"], ["x"], ["x"]]', 1).replace(
             "q0 = [0.0, 1.09, 0.95, -0.35]", "q0 = [0.0, 1.09, 0.95, -0.35, 0, 0, 0, 0, 0]",
             1))),
    # derive --out: only derive's own folders are replaced
    ("derive-overwrite-user-manifest", [*HAND[:4], "u", "--overwrite"],
     ["'u'", "not a model folder"],
     lambda wd, good: (_hand()(wd, good), (wd / "u").mkdir(),
                       (wd / "u" / "manifest.json").write_text('{"mine": true}\n'),
                       (wd / "u" / "data.csv").write_text("1,2\n"))),
    ("derive-overwrite-model-plus-user-file", [*HAND[:4], "m", "--overwrite"],
     ["'m'", "derive did not write", "notes.txt"],
     lambda wd, good: (_hand()(wd, good), _model()(wd, good),
                       (wd / "m" / "notes.txt").write_text("mine\n"))),
    ("derive-out-symlink", [*HAND[:4], "ln"], ["'ln'", "symbolic link"],
     lambda wd, good: (_hand()(wd, good), _link("ln", "real", True)(wd, good))),
    ("derive-out-dangling", [*HAND[:4], "ln"], ["'ln'", "symbolic link"],
     lambda wd, good: (_hand()(wd, good), _link("ln", "nowhere")(wd, good))),
    ("derive-out-cwd", [*HAND[:4], "."], ["current folder"], _hand()),
    ("derive-out-long-name", [*HAND[:4], LONG], ["too long", "lock"], _hand()),
    # output paths of every command that writes a folder
    ("out-symlink", [*SIM, "--out", "ln"], ["'ln'", "symbolic link"], _link("ln", "real", True)),
    ("out-dangling-symlink", [*SIM, "--out", "ln"], ["'ln'", "symbolic link", "nowhere"],
     _link("ln", "nowhere")),
    ("out-cwd", [*SIM, "--out", "."], ["'.'", "current folder"], None),
    ("out-cwd-inside-result", [*SIM, "--out", "..", "--overwrite"], ["current folder"],
     _in("inside")),
    ("out-long-name", [*SIM, "--out", LONG], ["too long", "at most"], None),
    ("out-not-utf8", [*SIM, "--out", NOT_UTF8], ["not a UTF-8 path"], None),
    ("out-user-stage-folder", [*SIM, "--out", "r"], [".r.tripfinger-new", "leftovers",
                                                     "move or rename"],
     _leftover(".r.tripfinger-new")),
    ("out-user-old-folder", [*SIM, "--out", "r", "--overwrite"], [".r.tripfinger-old",
                                                                  "leftovers"],
     _leftover(".r.tripfinger-old", with_result=True)),
    ("tune-out-symlink", ["tune", "--param", "scale.C=0.5:2", "--out", "ln"], ["symbolic link"],
     _link("ln", "nowhere")),
    ("spin-out-symlink", ["spin", "--out", "ln"], ["symbolic link"], _link("ln", "real", True)),
    ("sweep-out-cwd", ["sweep", "--config", "sweep.toml", "--out", "."], ["current folder"],
     _with_sweep(SWEEP_OK)),
    # analysis commands on results of a model folder
    ("stability-model-moved", ["stability", "r"], ["model folder", "is gone", "moved"],
     _result_with_model(edit_model=lambda wd: (wd / "m").rename(wd / "m2"))),
    ("stability-model-changed", ["stability", "r"], ["has changed since this run"],
     _result_with_model(edit_attrs=_attr("manifest_hash", "0" * 64))),
    ("animate-model-changed", ["animate", "r"], ["has changed since this run"],
     _result(_attr("manifest_hash", "f" * 64))),
    ("stability-nan-state", ["stability", "r"], ["not finite", "--time"],
     _result(_nan_state)),
    ("stability-model-untrusted", ["stability", "r"], ["not derived on this machine"],
     _result_with_model(edit_model=lambda wd: __import__("tripfinger.compiled.trust").compiled.trust
                        .record_path(wd / "m").unlink())),
    # bounded reading of every other file kind, and --set
    ("config-deep", [*SIM, "--config", "deep.toml"], ["deep.toml", "nested deeper"],
     _bytes("deep.toml", DEEP)),
    ("sweep-deep", SW, ["sweep.toml", "nested deeper"], _bytes("sweep.toml", DEEP)),
    ("summary-deep", ["animate", "r"], ["summary.json", "nested deeper"],
     _result(summary=b"[" * 100000 + b"]" * 100000)),
    ("set-fingers-list", [*SIM, "--set", "fingers=[3]"], ["fingers = [3]", "2 or 3"], None),
    ("set-model-list", [*SIM, "--set", "model.name=[1]"], ["model.name", "expected a model"],
     None),
]
MORE += TRUST


ALL = [(c[0], ["simulate", *c[1]], c[2], None) for c in CASES] + MORE


@pytest.fixture(scope="module")
def good(tmp_path_factory, model3, model2) -> Path:
    """A valid result folder. The shipped models are compiled first (model3, model2), so a
    first-use compile's progress lines never land inside a case's captured stderr."""
    from tripfinger.run.simulate import simulate
    folder = tmp_path_factory.mktemp("good") / "r"
    results.write(simulate(from_dict(), t_end=0.003), folder, command="good", plots=False)
    return folder


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "afile").write_text("not a folder\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every entry under `folder`, hidden ones and folders included (folders: None)."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in folder.rglob("*") if not p.is_fifo()}


@pytest.mark.parametrize("argv, words, setup", [c[1:] for c in ALL], ids=[c[0] for c in ALL])
def test_bad_input_is_one_clear_line(workdir, good, capsys, argv, words, setup):
    if setup is not None:
        setup(workdir, good)
    capsys.readouterr()   # what the setup printed (a first compile's notes) is not the command's
    before = _tree(workdir)
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("tripfinger: error: ")
    assert "Traceback" not in err and out == ""
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert _tree(workdir) == before  # nothing written: no results/, no stray files or folders
    assert not (workdir / "results").exists()


def test_bom_and_crlf_config_is_read(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes("\ufeff[object]\r\nm = 0.06\r\n".encode("utf-8"))
    assert params.load_toml(f) == {"object": {"m": 0.06}}


def test_zero_is_allowed_where_it_switches_something_off():
    p = from_dict(overrides={"control.f_d": 0, "index.xi": 0, "thumb.eta": 0, "model.alpha": 0,
                             "middle.C": [0, 0, 0, 0]})
    assert p.block("control.f_d") == 0.0 and p.finger("index").xi == 0.0 and p.finger("thumb").eta == 0.0


def test_python_api_raises_typed_errors_with_the_same_message(workdir, capsys):
    with pytest.raises(ConfigError) as exc:
        from_dict(overrides={"index.k": -1})
    assert cli.main(["simulate", "--set", "index.k=-1"]) == 2
    assert capsys.readouterr().err == f"tripfinger: error: {exc.value}\n"
    assert cli.main(["simulate", "--debug", "--set", "object.x0=[0.0045, 0.025, 0.085]"]) == 2
    assert "InitialStateError" in capsys.readouterr().err


def test_typed_error_from_simulate_api(model3):
    from tripfinger.run.simulate import simulate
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


def test_result_formats(tmp_path, table1_run, capsys):
    """A format-1 folder (before hand files: `fingers` in params, no model.name) loads as the
    same run; another version of the format is refused with one line naming it."""
    import h5py
    old = tmp_path / "old"
    results.write(table1_run, old, command="first", plots=False)
    with h5py.File(old / "trajectory.h5", "r+") as h5:
        p = json.loads(h5.attrs["params"])
        del p["model"]["name"]
        p["fingers"] = 3
        h5.attrs["params"] = json.dumps(p)
        h5.attrs["format"] = "tripfinger-result/1"
    summ = json.loads((old / "summary.json").read_text())
    (old / "summary.json").write_text(json.dumps({**summ, "format": "tripfinger-result/1"}))
    back = results.load(old)
    assert back.model_name == "three_finger" and back.status == "success"
    np.testing.assert_array_equal(back.x, table1_run.x)
    with h5py.File(old / "trajectory.h5", "r+") as h5:
        h5.attrs["format"] = "tripfinger-result/9"
    capsys.readouterr()
    assert cli.main(["animate", str(old)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'tripfinger-result/9'" in err and "reads" in err, err


def test_fingers_must_be_an_integer():
    """`fingers = 3.0` is not a finger count (it was taken as 3): refused, one line."""
    from tripfinger.base.errors import ConfigError
    from tripfinger.config.params import from_dict
    with pytest.raises(ConfigError, match="fingers = 3.0: must be 2 or 3"):
        from_dict({"fingers": 3.0})
    assert from_dict({"fingers": 3}).fingers == 3
