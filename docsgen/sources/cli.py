"""`make simulate` as a user runs it: `tripfinger simulate --overwrite` (Table I, 5 s) and
`tripfinger animate results/table1`, in a scratch folder. Its printed summary is the sample
output of docs/README-cli.md; its figures are the CLI figures of the README and
docs/README-cli.md (copied from the result folder, so a doc figure is what a user gets); the
numbers come from the folder's summary.json and trajectory.h5 and from timing the commands.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import time

import numpy as np

from docsgen.output import run_cli
from docsgen import tolerance as tol

COMMAND = "tripfinger simulate --overwrite; tripfinger animate results/table1"


# How far a re-run may move each number (tests/test_docs_cli.py reads it from cli.json): runs
# at rtol 1e-8 apart by their global error, regular values < 1e-8 relative.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "regular values move < 1e-8 between runs at rtol 1e-8: 100·rtol"),
    overrides={
        "summary load_average simulate_wall_s animate_wall_s wall_time_s trajectory_MB":
            tol.measured("wall times, load, file size and the printed text: the tool, not "
                         "the model"),
        "DD_vanishing_max_end": tol.close(
            1e-3, "the largest index component of ΔD∞ at 5 s (7.8e-5), still decaying"),
        "DD_offsets_flat_from DD_f_flat_from": tol.close(
            0.0, "a time on the 1 ms output grid: one sample either way", abs=1.5e-3),
        "balance_residual": tol.decade("the integration error itself: its decade"),
    })
FIGURES = {"fig5_poses.png": "cli-fig5-poses.png", "fig6_delta_D.png": "cli-fig6-delta-D.png",
           "fig7_velocity.png": "cli-fig7-velocity.png", "energy.png": "cli-energy.png",
           "contact_forces.png": "cli-contact-forces.png"}
FINGERS = ("index", "middle", "thumb")
# Fig. 6's components that do not vanish (README, "What Fig. 6 shows"), and what "flat" means:
# within FLAT of the value at the run's end, relative to that value.
PERSISTENT = {"offsets": [("Delta_lambda_X_middle", 0), ("Delta_lambda_X_thumb", 0),
                          ("Delta_N_middle", 0), ("Delta_N_thumb", 0), ("Delta_N_thumb", 1)],
              "f": [("Delta_f_middle", 0), ("Delta_f_thumb", 0)]}
VANISHING = ["Delta_f_index", "Delta_lambda_Y_index", "Delta_lambda_Z_index", "Delta_N_index"]
FLAT = 0.05


def column(r, name: str, k: int | None = 0) -> np.ndarray:
    a = np.asarray(r[name]).reshape(len(r.t), -1)
    return a if k is None else a[:, k]


def produce(out) -> None:
    from tripfinger.compiled import model
    from tripfinger.storage import results
    model.load("three_finger")            # compile (if the cache is cold) before the timing
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    printed = run_cli("simulate", "--overwrite", cwd=out.work)
    t1 = time.perf_counter()
    printed += run_cli("animate", "results/table1", cwd=out.work)
    t2 = time.perf_counter()
    out.set("summary", printed)
    out.set("load_average", load)
    out.set("simulate_wall_s", t1 - t0)
    out.set("animate_wall_s", t2 - t1)

    folder = out.work / "results" / "table1"
    for src, dst in FIGURES.items():
        shutil.copyfile(folder / src, out.figure(dst))
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    out.set("wall_time_s", summary["wall_time_s"])
    out.set("samples", summary["samples"])
    out.set("trajectory_MB", (folder / "trajectory.h5").stat().st_size / 1e6)
    from_result(out, results.load(folder), summary)


def from_result(out, r, summary: dict) -> None:
    """The numbers of one 5 s Table I result: `r` (results.load of the folder) and its
    summary.json (tests/test_docs_cli.py feeds it the session's run, cut at 5 s)."""
    from tripfinger.config.state import R_from_quat
    out.set("t_end", summary["t_end"])
    cert, final = summary["certificate"], summary["final"]
    out.set("balance_residual", cert["balance_residual"])
    out.set("speed_end", final["speed"])
    for f in FINGERS:
        out.set(f"f_{f}_end", final["f"][f])
    out.set("lambda_X_middle_end", final["lambda"]["X_middle"])
    out.set("lambda_X_thumb_end", final["lambda"]["X_thumb"])
    out.set("lambda_Y_index_end", final["lambda"]["Y_index"])

    rim = np.degrees(column(r, "rim_angle_middle"))
    out.set("rim_middle_0", rim[0])
    out.set("rim_middle_end", rim[-1])
    # the box's turn over the run: the rotation R_end R_0ᵀ, its angle and axis
    q = r.state("object.quat")
    Rd = R_from_quat(q[-1]) @ R_from_quat(q[0]).T
    angle = math.acos(max(-1.0, min(1.0, (np.trace(Rd) - 1) / 2)))
    axis = np.array([Rd[2, 1] - Rd[1, 2], Rd[0, 2] - Rd[2, 0], Rd[1, 0] - Rd[0, 1]])
    out.set("turn_deg", math.degrees(angle))
    out.set("turn_axis_off_X_deg",
            math.degrees(math.acos(abs(axis[0]) / np.linalg.norm(axis))))
    x = r.state("object.x")
    out.set("rise_mm", 1e3 * (x[-1, 2] - x[0, 2]))

    # Fig. 6 in numbers
    i1 = int(np.searchsorted(r.t, 1.0 - 1e-9))
    deltas = [n for n in r.names() if n.startswith("Delta_")]
    out.set("DD_peak_max", max(float(np.abs(column(r, n, None)).max()) for n in deltas))
    out.set("DD_max_at_1s", max(float(np.abs(column(r, n, None)[i1]).max()) for n in deltas))
    out.set("DD_vanishing_max_end",
            max(float(np.abs(column(r, n, None)[-1]).max()) for n in VANISHING))
    for group, members in PERSISTENT.items():
        flat_from = 0.0
        for n, k in members:
            a = column(r, n, k)
            off = np.nonzero(np.abs(a - a[-1]) > FLAT * abs(a[-1]))[0]
            flat_from = max(flat_from, float(r.t[off[-1] + 1]))
            out.set(f"{n}_{k}_end", float(a[-1]))
        out.set(f"DD_{group}_flat_from", flat_from)
