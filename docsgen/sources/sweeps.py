"""The three example sweeps (README "Stable-region maps", docs/README-sweep.md): each run with
`tripfinger sweep --workers 2`, its numbers read from the sweep's summary.json and
runs.parquet, its map the one the command writes; plus the follow-ups the text quotes (a turned
pose run for 40 s, the 0.4 rad tilt's stretched middle finger, an unreachable grasp's message)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from ..output import Output, run_cli
from docsgen import tolerance as tol
from docsgen.tables import Table, grid

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = ("push", "poses", "gains_size")
COMMAND = "; ".join(f"tripfinger sweep --config examples/{s}.toml --out results/sweep-{s} "
                    "--workers 2" for s in SWEEPS) \
    + "; the follow-ups of docsgen/sources/sweeps.py"

# How far a re-run may move each number (tests/test_sweep.py reads it from sweeps.json). Runs
# are deterministic (the same input gives the same row bit for bit, whichever worker runs it),
# but another machine's rounding moves a run's numbers by its global error (< 1e-8 at rtol 1e-8).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "a run's global error < 1e-8 at rtol 1e-8: 100·rtol"),
    overrides={
        "stretch_mm": tol.close(0.0, "the same IK, deterministic: its tip on its target to "
                                "ik.TOL_X (1e-13 m)", abs=1e-9),
        "*_wall_s": tol.measured("wall time of the sweep: the tool, not the model"),
        "*_settle_* *_settle": tol.close(0.0, "a first sample of the 1 ms grid below the "
                                         "threshold: one sample either way",
                                         abs=1e-3 * (1 + 1e-9)),
        "*spread*_mm": tol.close(1e-6, "rounded by sweep/stats.py to 4 decimals (mm): half a "
                                 "unit of that digit", abs=5e-5),
        "*spread*": tol.close(1e-6, "rounded by sweep/stats.py to 5 decimals (rad): half a "
                              "unit of that digit", abs=5e-6),
    })
FOLLOW_T_END = 40.0   # s: how long the turned pose is followed
FOLLOW_FROM = 10.0    # s: the window of the follow-up that is described
STRETCH_TILT = 0.4    # rad about +X: the poses sweep's largest tilt


def run_sweep(out: Output, name: str):
    import pandas as pd
    folder = out.work / f"sweep-{name}"
    run_cli("sweep", "--config", f"examples/{name}.toml", "--out", str(folder), "--workers", "2",
            "-q", cwd=ROOT)
    summary = json.loads((folder / "summary.json").read_text())
    df = pd.read_parquet(folder / "runs.parquet")
    assert len(df) == summary["runs"], (name, len(df))
    maps = sorted(folder.glob("map*.png"))
    assert len(maps) == 1, maps
    shutil.copyfile(maps[0], out.figure(f"sweep-{name}.png"))
    return summary, df


def counts(out: Output, prefix: str, summary: dict) -> None:
    """Per finger count: runs, converged (and %), the settling times' median and range."""
    for f, b in summary["by_fingers"].items():
        p = f"{prefix}_{f}f"
        out.set(f"{p}_runs", b["runs"])
        out.set(f"{p}_converged", b["classes"].get("converged", 0))
        out.set(f"{p}_converged_pct", 100 * b["converged_fraction"])
        out.set(f"{p}_not_settled", b["classes"].get("not_settled", 0))
        st = b["settling_time_s"]
        if st:
            out.set(f"{p}_settle_median", st["median"])
            out.set(f"{p}_settle_min", st["min"])
            out.set(f"{p}_settle_max", st["max"])
    out.set(f"{prefix}_wall_s", summary["wall_time_s"])
    p = summary.get("paired")
    if p:
        for k in ("points", "three_only", "two_only", "both", "neither"):
            out.set(f"{prefix}_paired_{k}", p[k])


def push(out: Output) -> None:
    summary, df = run_sweep(out, "push")
    counts(out, "push", summary)
    vx, vz = "object.xd0[0]", "object.xd0[2]"
    out.set("push_runs", summary["runs"])
    out.set("push_grid_n", int(df[vx].nunique()))
    out.set("push_t_end", summary["t_end"])
    # the achieved object velocity (projected onto the constraints) against the requested one
    ok = df[(df[vx] != 0) & df["xd_initial_X"].notna()]
    out.set("push_vx_ratio", float(np.median(ok["xd_initial_X"] / ok[vx])))
    ok = df[(df[vz] != 0) & df["xd_initial_Z"].notna()]
    out.set("push_vz_ratio", float(np.median(ok["xd_initial_Z"] / ok[vz])))
    lost = df[df["class"] == "contact_lost"]
    for f, g in df.groupby("fingers"):
        p = f"push_{f}f"
        gl = lost[lost["fingers"] == f]
        out.set(f"{p}_contact_lost", len(gl))
        for finger, n in gl["event_finger"].value_counts().items():
            out.set(f"{p}_lost_{finger}", int(n))
    out.set("push_classes", ", ".join(sorted(df["class"].unique())))
    out.set("push_cert_failed", int((~df["cert_passed"].astype(bool)).sum()))
    out.set("push_lost_by_ms", 1e3 * float(lost["event_time"].max()))
    three = df[df["fingers"] == 3]
    idx = three[(three["class"] == "contact_lost") & (three["event_finger"] == "index")]
    # the pushes away from the index (v_x < 0) at which every three-finger run loses it
    per_vx = idx[idx[vx] < 0].groupby(vx).size()
    every = per_vx[per_vx == three.groupby(vx).size().reindex(per_vx.index)]
    out.set("push_index_away_vx", float(every.index.max()))
    away = idx[idx[vx] <= float(every.index.max())]
    out.set("push_index_away_ms", 1e3 * float(away["event_time"].max()))
    bounce = idx[idx[vx] == df[vx].max()]
    out.set("push_index_bounce_ms", 1e3 * float(bounce["event_time"].max()))
    out.set("push_vx_max", float(df[vx].max()))
    # where only three converge, and where only two: per v_z row, the v_x range
    cls = df.pivot_table(index=[vz, vx], columns="fingers", values="class", aggfunc="first")
    only3 = cls[(cls[3] == "converged") & (cls[2] != "converged")].reset_index()
    only2 = cls[(cls[2] == "converged") & (cls[3] != "converged")].reset_index()

    def rows(pts) -> str:
        return "; ".join(f"v_z = {fmt(z)} with {fmt(g[vx].min())} ≤ v_x ≤ {fmt(g[vx].max())}"
                         for z, g in pts.groupby(vz))
    out.set("push_three_only_down", rows(only3[only3[vz] < 0]))
    up = only3[only3[vz] > 0]
    out.set("push_three_only_up", f"v_z = {fmt(up[vz].min())}–{fmt(up[vz].max())} m/s")
    lost2 = df[(df["fingers"] == 2) & df.set_index([vz, vx]).index.isin(
        only3.set_index([vz, vx]).index)]["event_finger"]
    out.set("push_three_only_two_lost", " or ".join(sorted(lost2.dropna().unique(),
                                                           reverse=True)))
    along_x = only2[(only2[vx] <= out.numbers["push_index_away_vx"]) | (only2[vx] == df[vx].max())]
    out.set("push_two_only_along_x", len(along_x))
    # converged in both: settling times side by side
    piv = df[df["class"] == "converged"].pivot_table(index=[vx, vz], columns="fingers",
                                                      values="settling_time")
    both = piv.dropna()
    out.set("push_both_settle_ratio", float(np.median(both[3] / both[2])))
    out.set("push_both_settle_median_3f", float(both[3].median()))
    out.set("push_both_settle_median_2f", float(both[2].median()))
    conv = df[df["class"] == "converged"]
    out.set("push_steps_per_s", float((conv["steps"].astype(float) / conv["t_final"]).median()))
    # where the converged runs came to rest
    from tripfinger.config import params as tp
    x0 = np.array(tp.table1().object.x0)   # the sweep's base: Table I's grasp
    for f, b in summary["by_fingers"].items():
        for c, v in zip("XYZ", b["final_pose_range"]["x_mm"]):
            out.set(f"push_{f}f_spread_{c}_mm", v)
    rest3 = summary["by_fingers"]["3"]["final_pose_range"]
    out.set("push_3f_rot_spread", max(rest3["rotvec_rad"]))
    out.set("push_3f_spread_max_mm", max(rest3["x_mm"]))
    turn = {}
    for f in (2, 3):
        conv = df[(df["fingers"] == f) & (df["class"] == "converged")]
        turn[f] = np.linalg.norm(conv[[f"rotvec_final_{c}" for c in "XYZ"]].to_numpy(), axis=1)
    out.set("push_3f_turn_min", float(turn[3].min()))
    out.set("push_3f_turn_max", float(turn[3].max()))
    out.set("push_2f_turn_max", float(turn[2].max()))
    conv2 = df[(df["fingers"] == 2) & (df["class"] == "converged")]
    d = np.linalg.norm(conv2[[f"x_final_{c}" for c in "XYZ"]].to_numpy() - x0, axis=1)
    out.set("push_2f_moved_max_mm", 1e3 * float(d.max()))
    side = conv2[conv2[vx].abs() == df[vx].abs().max()]
    out.set("push_2f_side_x_mm", 1e3 * float((side["x_final_X"] - x0[0]).abs().median()))
    out.set("push_2f_side_dz_mm", 1e3 * float((x0[2] - side["x_final_Z"]).median()))
    out.set("push_2f_side_z", float(side["x_final_Z"].median()))
    out.set("push_2f_side_x", float(side["x_final_X"].abs().median()))


def fmt(v: float) -> str:
    """An axis value as the text writes it (−0.2, 1)."""
    return f"{v:g}".replace("-", "−")


def poses(out: Output) -> None:
    from tripfinger.config import params as tp
    from tripfinger.compiled.model import load
    from tripfinger.run.simulate import simulate
    from tripfinger.config.state import config_state
    summary, df = run_sweep(out, "poses")
    counts(out, "poses", summary)
    rx, rz = "grasp.rotvec[0]", "grasp.rotvec[2]"
    out.set("poses_runs", summary["runs"])
    out.set("poses_turn_max", float(df[rz].abs().max()))
    three = df[df["fingers"] == 3]
    flat = three[three[rz] == 0]
    out.set("poses_3f_no_turn_points", len(flat))
    out.set("poses_3f_no_turn_converged", int((flat["class"] == "converged").sum()))
    turned = three[three[rz] != 0]
    out.set("poses_3f_turned_points", len(turned))
    out.set("poses_3f_turned_converged", int((turned["class"] == "converged").sum()))
    moving = turned[turned["class"] == "not_settled"]
    # the text: "wherever else the object is turned about Z, the run is still moving at 10 s"
    assert len(moving) + int((turned["class"] == "converged").sum()) == len(turned)
    out.set("poses_3f_turned_speed_min", float(moving["speed_final"].min()))
    out.set("poses_3f_turned_speed_max", float(moving["speed_final"].max()))
    out.set("poses_3f_plus_z_speed", float(moving[moving[rz] > 0]["speed_final"].median()))
    out.set("poses_3f_minus_z_speed", float(moving[moving[rz] < 0]["speed_final"].median()))
    # one turned pose followed past the horizon
    turn = float(np.sort(turned[rz].abs().unique())[0])
    out.set("follow_turn", turn)
    P = tp.table1().with_values(**{"grasp.rotvec": [0.0, 0.0, turn]})
    r = simulate(P, t_end=FOLLOW_T_END)
    assert r.status == "success", r.message
    m = r.model
    w = r.t >= FOLLOW_FROM
    out.set("follow_t_end", FOLLOW_T_END)
    out.set("follow_speed_min", float(r.speed[w].min()))
    out.set("follow_speed_max", float(r.speed[w].max()))
    qd = np.concatenate([r.x[w][:, m.state[f"{f}.qd"].slice] for f in m.fingers], axis=1)
    out.set("follow_joint_speed", float(np.median(np.abs(qd))))
    xd = r.x[w][:, m.state["object.xd"].slice]
    out.set("follow_sink_mm_s", -1e3 * float(np.median(xd[:, 2])))
    from tripfinger.config.state import R_from_quat
    wz = [(R_from_quat(x[m.state["object.quat"].slice]) @ x[m.state["object.w"].slice])[2]
          for x in r.x[w]]
    out.set("follow_turn_back", -float(np.median(wz)) * np.sign(turn))
    # the largest tilt: how far the middle finger has to reach
    model = load(tp.table1().model_name)
    Q = tp.table1().with_values(**{"grasp.rotvec": [STRETCH_TILT, 0.0, 0.0]})
    kin = model.kinematics(config_state(model, Q), tp.pack(Q, model.manifest))
    reach = float(np.linalg.norm(kin["x0_middle"].ravel() - np.array(Q.finger("middle").root)))
    out.set("stretch_mm", 1e3 * reach)
    out.set("middle_length_mm", 1e3 * sum(tp.table1().finger("middle").l))
    tilted = df[(df[rx].abs() == STRETCH_TILT) & (df[rz] == 0)]
    out.set("stretch_converged", "converge" if (tilted["class"] == "converged").all()
            else "do not all converge")


def gains_size(out: Output) -> None:
    summary, df = run_sweep(out, "gains_size")
    counts(out, "gains_size", summary)
    out.set("gains_size_runs", summary["runs"])
    three = df[df["fingers"] == 3]
    fd, C = "control.f_d", "scale.C"
    stuck = three[three["class"] != "converged"]
    out.set("gains_size_3f_fd_all_converge", float(stuck[fd].max()))
    low = three[(three[fd] <= stuck[fd].max()) & (three[C] >= HIGH_DAMPING)]
    out.set("gains_size_3f_lowfd_highC", len(low))
    out.set("gains_size_3f_lowfd_highC_stuck", int((low["class"] != "converged").sum()))


HIGH_DAMPING = 1.4   # C_j scale from which the text calls the damping high


STIFF = """name = "stiff"
t_end = 10.0

[base.model]
gravity = [0.0, 0.0, -0.5]

[base.control]
f_d = 4.0

[axes]
fingers = [2]
"""   # the run docs/README-sweep.md's "Dask." paragraph describes: its step size collapses


def stiff(out: Output) -> None:
    """A one-run sweep whose step size collapses: its class, where it stopped, its steps
    (the guard: steps_per_second × t_end)."""
    import pandas as pd
    path = out.work / "stiff.toml"
    path.write_text(STIFF)
    folder = out.work / "sweep-stiff"
    run_cli("sweep", "--config", str(path), "--out", str(folder), "--workers", "1", "-q",
            cwd=ROOT)
    row = pd.read_parquet(folder / "runs.parquet").iloc[0]
    out.set("stiff_class", str(row["class"]))
    out.set("stiff_t", float(row["t_final"]))
    out.set("stiff_steps", int(row["steps"]))


def unreachable(out: Output) -> None:
    """The example of an unreachable grasp's one-line message (the grasp of
    tests/test_ik.py's test_unreachable_names_finger_and_residual)."""
    from tripfinger.config import params as tp
    from tripfinger.base.errors import UnreachableGraspError
    try:
        tp.table1().with_values(**{"grasp.index": [0.0, 0.0], "grasp.x": [0.045, 0.02, 0.085],
                                   "grasp.R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    except UnreachableGraspError as e:
        out.set("unreachable_message", str(e))   # one line (a marked text, not a block)
    else:
        raise AssertionError("the unreachable grasp was reached")


def produce(out: Output) -> None:
    push(out)
    poses(out)
    gains_size(out)
    stiff(out)
    unreachable(out)


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "in_brief": Table(
        ["push sweep", "2 fingers", "3 fingers"],
        [["converged",
              "{push_2f_converged:d} / {push_2f_runs:d}",
              "{push_3f_converged:d} / {push_3f_runs:d}"]]
        + [["median settling time",
              "{push_2f_settle_median:.2f} s",
              "{push_3f_settle_median:.2f} s"]]
        + [["spread of final object centres",
              "{push_2f_spread_X_mm:.3g} × {push_2f_spread_Y_mm:.1g} × {push_2f_spread_Z_mm:.2g} mm",
              "{push_3f_spread_X_mm:.2g} × {push_3f_spread_Y_mm:.2g} × {push_3f_spread_Z_mm:.2g} mm"]]),
    "push": Table(
        ["", "converged", "contact lost (finger)", "still moving at 10 s",
         "settling time (median, range)"],
        [["two fingers",
              "{push_2f_converged:d} / {push_2f_runs:d} ({push_2f_converged_pct:.0f} %)",
              "{push_2f_contact_lost:d} (middle {push_2f_lost_middle:d}, thumb {push_2f_lost_thumb:d})",
              "{push_2f_not_settled:d}",
              "{push_2f_settle_median:.2f} s ({push_2f_settle_min:.2f}–{push_2f_settle_max:.2f} s)"]]
        + [["three fingers",
              "{push_3f_converged:d} / {push_3f_runs:d} ({push_3f_converged_pct:.0f} %)",
              "{push_3f_contact_lost:d} (index {push_3f_lost_index:d}, middle {push_3f_lost_middle:d})",
              "{push_3f_not_settled:d}",
              "{push_3f_settle_median:.2f} s ({push_3f_settle_min:.2f}–{push_3f_settle_max:.2f} s)"]]),
    "poses": Table(
        ["", "converged", "still moving at 10 s", "settling time (median, range)"],
        grid(["{%_converged:d} / {%_runs:d} ({%_converged_pct:.0f} %)",
              "{%_not_settled:d}",
              "{%_settle_median:.2f} s ({%_settle_min:.2f}–{%_settle_max:.2f} s)"],
             [("two fingers", "poses_2f"),
              ("three fingers", "poses_3f")])),
    "gains_size": Table(
        ["", "converged", "still moving at 10 s", "settling time (median, range)"],
        grid(["{%_converged:d} / {%_runs:d} ({%_converged_pct:.0f} %)",
              "{%_not_settled:d}",
              "{%_settle_median:.2f} s ({%_settle_min:.2f}–{%_settle_max:.2f} s)"],
             [("two fingers", "gains_size_2f"),
              ("three fingers", "gains_size_3f")])),
}
