"""One run of a sweep and its class (converged with its settling time, not settled, the
simulator's statuses), and the columns of the runs table."""
from __future__ import annotations

import json
from typing import Any


from ..base.errors import ConfigError, InitialStateError, UnreachableGraspError
from ..analysis.report import analyse_sample, choose_mu
from ..config.params import from_dict
from ..config.paramtypes import CHECK_KINDS
from ..run.simulate import simulate
from ..run.settling import settling_time
from ..config.state import R_from_quat
from .design import FINGERS
from .overrides import _run_data
from .spec import Sweep


# ---------------------------------------------------------------------------------------------
# One run, classified (executed on the workers)

def _blank_row(run: int, point: dict, fingers: int) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run}
    for k, v in point.items():
        row[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
    row.update({c: None for c, _ in RESULT_COLUMNS if c not in row})
    row["fingers"] = fingers
    return row


def result_columns(fingers: tuple[str, ...] = FINGERS) -> list[tuple[str, str]]:
    """Result columns and their dtypes for a sweep whose runs use `fingers` (the union of its
    models' fingers, Sweep.fingers); the axis columns come first, in the sweep's order."""
    return [
        ("fingers", "int64"), ("class", "string"), ("status", "string"), ("message", "string"),
        ("event_finger", "string"), ("event_time", "float64"), ("settling_time", "float64"),
        ("t_final", "float64"), ("speed_initial", "float64"), ("speed_final", "float64"),
        *[(f"xd_initial_{c}", "float64") for c in "XYZ"],
        *[(f"w_initial_{c}", "float64") for c in "XYZ"],
        *[(f"x_final_{c}", "float64") for c in "XYZ"],
        *[(f"rotvec_final_{c}", "float64") for c in "XYZ"],
        *[(f"f_{f}_final", "float64") for f in fingers],
        *[(f"delta_r_{f}_initial", "float64") for f in fingers],
        *[(f"delta_r_{f}_final", "float64") for f in fingers],
        # the first crossing of each output check in "warn" mode (docs/model.md §12), s; NaN:
        # never crossed, or the check was off (a check in "stop" mode ends the run instead)
        *[(crossing_column(k, f), "float64") for k in CHECK_KINDS for f in fingers],
        ("cert_passed", "boolean"), ("cert_max_dE_dt", "float64"),
        ("cert_balance_residual", "float64"), ("cert_max_energy_increase", "float64"),
        ("cert_max_constraint_residual", "float64"), ("E0", "float64"), ("steps", "Int64"),
        ("notes", "string"),
        # grasp analysis of the final state (tripfinger.analysis.report), only with `sweep --analyze`
        *[(c, "float64") for c in ANALYSIS_COLUMNS], ("grasp_force_closure", "boolean"),
        # Coulomb contact (docs/model.md §15): the number of mode transitions and each
        # finger's final mode; None under rolling contact
        ("transitions", "Int64"), *[(f"mode_{f}_final", "string") for f in fingers],
    ]


ANALYSIS_COLUMNS = ("grasp_epsilon_L1", "grasp_epsilon_Linf", "grasp_mu_min",
                    "grasp_internal_force", "grasp_mu")


def crossing_column(kind: str, finger: str) -> str:
    """The runs-table column of a check's first crossing ("rim_time_middle")."""
    return f"{kind}_time_{finger}"


RESULT_COLUMNS = result_columns()   # the paper's hand (three_finger)


def run_one(run: int, point: dict, ov: dict, ctx: dict) -> dict[str, Any]:
    """Build, simulate and classify one run; a bad initial grasp is a row, not an error."""
    from scipy.spatial.transform import Rotation
    fingers = int(ov.get("fingers", ctx["base_data"].get("fingers", 3)))
    row = _blank_row(run, point, fingers)
    try:
        P = from_dict(_run_data(ctx["base_data"], ov), ov)
        row["fingers"] = P.fingers   # the run's model, whatever selected it
        row["notes"] = "; ".join(P.notes)
        res = simulate(P)
    except UnreachableGraspError as exc:
        row.update({"class": "unreachable", "status": "unreachable", "message": str(exc)})
        return row
    except InitialStateError as exc:
        row.update({"class": "invalid_initial", "status": "invalid_initial",
                    "message": str(exc)})
        return row
    except ConfigError as exc:
        row.update({"class": "invalid_config", "status": "invalid_config", "message": str(exc)})
        return row
    except Exception as exc:  # noqa: BLE001 - one broken run must not end a sweep of thousands
        row.update({"class": "error", "status": "error",
                    "message": f"{type(exc).__name__}: {exc}"})
        return row
    speed = res.speed
    ts = settling_time(res.t, speed, ctx["threshold"]) if len(res.t) else None
    cls = res.status if res.status != "success" else ("converged" if ts is not None
                                                      else "not_settled")
    ev = res.event or {}
    row.update({"class": cls, "status": res.status, "message": res.message,
                "event_finger": ev.get("finger"), "event_time": ev.get("t"),
                "settling_time": ts if cls == "converged" else None,
                "steps": res.stats["steps"]})
    if len(res.t):
        row.update({"t_final": float(res.t[-1]), "speed_initial": float(speed[0]),
                    "speed_final": float(speed[-1])})
        xf = res.state("object.x")[-1]
        xd0, w0 = res.state("object.xd")[0], res.state("object.w")[0]  # achieved (§9)
        rv = Rotation.from_matrix(R_from_quat(res.state("object.quat")[-1])).as_rotvec()
        for i, c in enumerate("XYZ"):
            row[f"x_final_{c}"] = float(xf[i])
            row[f"rotvec_final_{c}"] = float(rv[i])
            row[f"xd_initial_{c}"] = float(xd0[i])
            row[f"w_initial_{c}"] = float(w0[i])
        for f in res.model.fingers:
            row[f"f_{f}_final"] = float(res.output(f"f_{f}")[-1])
            row[f"delta_r_{f}_initial"] = float(res.output(f"delta_r_{f}")[0])
            row[f"delta_r_{f}_final"] = float(res.output(f"delta_r_{f}")[-1])
    for w in res.warnings:
        row[crossing_column(w["kind"], w["finger"])] = float(w["t"])
    if res.contact is not None:
        row["transitions"] = len(res.contact["transitions"])
        for f, mode in res.contact["final_modes"].items():
            row[f"mode_{f}_final"] = mode
    c = res.certificate
    row.update({"cert_passed": bool(c.passed), "cert_max_dE_dt": c.max_dE_dt,
                "cert_balance_residual": c.balance_residual,
                "cert_max_energy_increase": c.max_energy_increase,
                "cert_max_constraint_residual": c.max_constraint_residual, "E0": c.E0})
    if ctx.get("analyze") and len(res.t):
        try:
            row.update(final_grasp(res, ctx.get("analyze_mu")))
        except Exception as exc:  # noqa: BLE001 - the run stands; its grasp columns stay NaN
            row["notes"] = "; ".join(filter(None, [row["notes"], f"grasp analysis failed: "
                                                   f"{type(exc).__name__}: {exc}"]))
    return row


def final_grasp(res: Any, mu: float | None) -> dict[str, Any]:
    """ε_L1, ε_L∞, force closure, μ_min and |internal force| at the run's last sample."""
    mu_val, _ = choose_mu(res.params, mu)
    k = len(res.t) - 1
    d = analyse_sample(res.model, res.x[k], res.p, res.y[k],
                       res.params, mu_val, with_stiffness=False)
    return {"grasp_epsilon_L1": d["epsilon_L1"], "grasp_epsilon_Linf": d["epsilon_Linf"],
            "grasp_force_closure": d["force_closure"], "grasp_mu_min": d["mu_min_closure"],
            "grasp_internal_force": d["internal_norm"], "grasp_mu": mu_val}


def run_batch(batch: list[tuple[int, dict, dict]], ctx: dict) -> list[dict[str, Any]]:
    """A Dask task: several runs in one worker process (the compiled library loads once)."""
    return [run_one(i, point, ov, ctx) for i, point, ov in batch]


def frame(rows: list[dict], axes: list[str], fingers: tuple[str, ...] = FINGERS) -> Any:
    """Rows as a DataFrame with fixed column order and dtypes (so parts concatenate); one
    force and penetration column per finger of `fingers` (Sweep.fingers)."""
    import pandas as pd
    columns = result_columns(fingers)
    cols = ["run"] + [a for a in axes if a != "fingers"] + [c for c, _ in columns]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    df["run"] = df["run"].astype("int64")
    for c, dt in columns:
        df[c] = df[c].astype(dt) if dt in ("int64", "Int64", "string", "boolean") \
            else pd.to_numeric(df[c], errors="coerce").astype("float64")
    return df


def run_serial(sw: Sweep, runs: list[int] | None = None) -> Any:
    """The sweep's runs one by one in this process (no Dask): the reference table."""
    ids = range(sw.n) if runs is None else runs
    ctx = sw.context()
    rows = [run_one(i, sw.points[i], sw.overrides[i], ctx) for i in ids]
    return frame(rows, [a.name for a in sw.axes], sw.fingers)
