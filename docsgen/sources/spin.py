"""Two fingers against three (README "Two fingers against three", docs/README-spin.md).

Runs what `tripfinger spin` runs, through the Python API behind it: the settled grasps, the
eight spin runs (`tripfinger.studies.spin.run_spin_set`, which writes spin.csv, spin.md and the
figure spin.png the command writes), the same set with `--model three_finger_polyhedron`,
and the two-finger spin with every damping off (docs/README-spin.md's 98 % remark). Every
number is computed here from the runs' SpinRun / Result objects. The number functions take
the runs as arguments so that tests/test_spin.py can recompute them from its own fixtures
and compare them with docs/numbers/spin.json.
"""
from __future__ import annotations

import math
import shutil

import numpy as np

from docsgen.markers import DocsError
from tripfinger.studies import spin
from tripfinger.compiled.model import load
from tripfinger.config.params import pack
from tripfinger.config.state import R_from_quat, velocity_indices
from docsgen import tolerance as tol
from docsgen.tables import Table
from tripfinger.run.certificate import DRIFT_FACTOR

COMMAND = ("tripfinger spin --out WORK/spin; tripfinger spin --model three_finger_polyhedron "
           "--out WORK/spin-poly (Python API: tripfinger.studies.spin.run_spin_set); and "
           "tripfinger.studies.spin.run_spin of the pair with eta = xi = C = 0")


# How far a re-run may move each number (tests/test_spin.py reads it from spin.json). The runs
# are deterministic; what may differ (another libm, BLAS or compiler) is rounding, which the
# integrator keeps at its local error rtol·|x| + atol (1e-8, 1e-10) and the certificate lets
# grow to DRIFT_FACTOR = 100 times that: REL = 1e-6 on any sample, and absolute floors where a
# value may be near 0.
_REL = DRIFT_FACTOR * 1e-8
_THETA = spin.SPIN_T * DRIFT_FACTOR * 1e-10 + _REL * 0.015   # θ: T·100·atol + 1e-6 of the peak
_PCT = 200 * (_REL + _THETA / 3.5e-3)      # 100 (a/b − 1) of two peaks, each within REL + θ/peak
TOLERANCE = tol.Tolerances(
    default=tol.close(_REL, "rounding grown to DRIFT_FACTOR × the local error: 100·rtol"),
    overrides={
        "*residual*": tol.decade("a certificate residual (accumulated rounding): its size "
                                 "reproduces, not its digits", floor=1e-15, bound=1e-6),
        "poly_max_rel_diff": tol.below(1e-4, "the two models' largest relative difference is "
                                       "itself rounding-sized: only its size, far below the "
                                       "angles' display precision"),
        "*t_peak_ms_max": tol.close(_REL, "a sample time in ms: one sample", abs=1.0),
        "*t_peak *t_stop *t_stop_max *efold_s": tol.close(
            _REL, "a sample time: one 1 ms sample", abs=1e-3),
        "*final_rate *min_rate *speed *settled_speed_*": tol.close(
            _REL, "a rate or speed: each velocity carries the integrator's atol, grown 100×: "
            "100·atol (the pair's settled |v| 1.5e-11 is below atol, rounding alone; the "
            "portable build moved the three fingers' 2.9e-5 by 1.4e-10)",
            abs=DRIFT_FACTOR * 1e-10),
        "*angle_5s *max_turn_back": tol.close(_REL, "θ over T = 5 s: T·100·atol + 1e-6 of "
                                              "the peak", abs=_THETA),
        "*back_pct*": tol.close(_REL, "θ(5 s) over the peak, in %: θ's error over the "
                                "smallest peak (3.5e-3 rad)", abs=100 * _THETA / 3.5e-3),
        "*larger_pct *gap_pct": tol.close(_REL, "100 (a/b − 1) of two peaks, each within "
                                          "REL + θ/peak", abs=_PCT),
        "*off_axis_deg": tol.close(_REL, "the angle between two unit vectors near 0",
                                   abs=math.degrees(_REL)),
    },
    integers=tol.close(_REL, "run counts: 100·rtol (exact in practice)"))
POLYHEDRON = "three_finger_polyhedron"


def tag(fingers: int, damped: bool, omega0: float) -> str:
    """The key prefix of one run: f3_on_w05, f2_off_w2, ..."""
    return f"f{fingers}_{'on' if damped else 'off'}_w{omega0:g}".replace(".", "")


def w(omega0: float) -> str:
    return f"w{omega0:g}".replace(".", "")


def by_key(runs) -> dict:
    return {(r.fingers, r.twist_damping, r.omega0): r for r in runs}


def table_numbers(runs) -> dict:
    """Every cell of docs/README-spin.md's table (the columns of spin.csv)."""
    out = {}
    for r in runs:
        row = r.row()
        k = tag(r.fingers, r.twist_damping, r.omega0)
        for col in ("achieved_rate", "peak_angle", "t_peak", "angle_5s", "final_rate",
                    "max_turn_back", "balance_residual", "status"):
            out[f"{k}_{col}"] = row[col]
        out[f"{k}_t_stop"] = "—" if row["t_stop"] is None else row["t_stop"]
        out[f"{k}_certificate"] = "passed" if row["certificate_passed"] else "failed"
    return out


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between the lines along a and b [deg] (atan2: exact near 0 too)."""
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), abs(a @ b)))


def settle_numbers(settled: dict) -> dict:
    """|v| of the settled grasps; the two-finger grasp's turn while settling."""
    out = {}
    for n, x in settled.items():
        model = load(spin.base_params(n).model_name)
        out[f"settled_speed_f{n}"] = float(np.linalg.norm(x[velocity_indices(model)]))
    params = spin.base_params(2)
    model = load(params.model_name)
    x = settled[2]
    R0 = np.array(params.object.R0)
    R = R_from_quat(x[model.state["object.quat"].slice])
    dR = R0.T @ R                                   # the turn, in the initial object frame
    angle = math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2)))
    axis = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
    axis /= np.linalg.norm(axis)
    n = spin.opposition_axis(model.kinematics(x, pack(params, model.manifest)))
    out["pair_turn_deg"] = math.degrees(angle)
    out["pair_turn_axis_off_x_deg"] = angle_between(axis, np.array([1.0, 0.0, 0.0]))
    out["pair_y_off_axis_deg"] = angle_between(R[:, 1], n)
    return out


def physics_numbers(runs, settled: dict) -> dict:
    """The numbers of the prose: stop times, peaks, ratios, the pair's permanent angle and
    its object-only estimate."""
    rk = by_key(runs)
    lo, hi = spin.OMEGAS
    out = {}
    three = [r for r in runs if r.fingers == 3]
    two = [r for r in runs if r.fingers == 2]
    # the share of ω0 the projection onto A v = 0 keeps (the same for both ω0: it is linear)
    out["achieved_pct_f3"] = 100 * rk[(3, True, lo)].achieved_rate / lo
    out["achieved_pct_f2"] = 100 * rk[(2, True, lo)].achieved_rate / lo
    out["f3_t_peak_ms_max"] = 1e3 * max(r.t_peak for r in three)
    if any(r.t_stop is None for r in three):
        raise DocsError("spin: a three-finger run never stops the spin; the docs say all do")
    out["f3_t_stop_max"] = max(r.t_stop for r in three)
    for d in (True, False):
        s = "on" if d else "off"
        out[f"f3_{s}_peak_ratio"] = rk[(3, d, hi)].peak_angle / rk[(3, d, lo)].peak_angle
    for om in spin.OMEGAS:
        for d in (True, False):
            out[f"f3_{'on' if d else 'off'}_peak_mrad_{w(om)}"] = 1e3 * rk[(3, d, om)].peak_angle
    back = [100 * abs(r.final_angle / r.peak_angle) for r in three]
    out["f3_back_pct_min"], out["f3_back_pct_max"] = min(back), max(back)
    for om in spin.OMEGAS:
        out[f"f3_undamped_larger_pct_{w(om)}"] = 100 * (
            rk[(3, False, om)].peak_angle / rk[(3, True, om)].peak_angle - 1)
    out["f2_max_turn_back"] = max(r.max_turn_back for r in two)
    out["f2_min_rate"] = min(float(r.rate.min()) for r in two)
    for om in spin.OMEGAS:
        r = rk[(2, False, om)]
        out[f"f2_off_angle_{w(om)}"] = r.final_angle
        out[f"f2_off_mean_rate_pct_{w(om)}"] = 100 * r.final_angle / r.t[-1] / r.achieved_rate
        r = rk[(2, True, om)]
        out[f"f2_on_angle_{w(om)}"] = r.final_angle
        below = np.flatnonzero(r.rate < r.achieved_rate / math.e)
        out[f"f2_on_efold_s_{w(om)}"] = float(r.t[below[0]])
    out["f2_on_angle_ratio"] = rk[(2, True, hi)].final_angle / rk[(2, True, lo)].final_angle
    out["f2_over_f3_peak_min"] = min(rk[(2, True, om)].final_angle / rk[(3, True, om)].peak_angle
                                     for om in spin.OMEGAS)
    # the object-only estimate of θ∞ / rate: I_nn / (2 Σ η_j), η_j = η π (2 r Δr_j − Δr_j²)
    params = spin.base_params(2)
    model = load(params.model_name)
    x = settled[2]
    p = pack(params, model.manifest)
    y = model.outputs_of(x, p)
    n = spin.opposition_axis(model.kinematics(x, p))
    R = R_from_quat(x[model.state["object.quat"].slice])
    I_nn = float(n @ R @ np.array(params.object.I) @ R.T @ n)
    etas = []
    for f in params.hand:
        dr = float(y[model.outputs[f"delta_r_{f.name}"].offset])
        etas.append(f.eta * math.pi * (2 * f.r * dr - dr * dr))
        out[f"eta_j_{f.name}"] = etas[-1]
    tau_est = I_nn / (2 * sum(etas))
    r = rk[(2, True, lo)]
    tau = r.final_angle / r.achieved_rate
    out["I_nn"] = I_nn
    out["tau_measured_s"] = tau
    out["tau_estimate_s"] = tau_est
    out["tau_gap_pct"] = 100 * (tau / tau_est - 1)
    out["balance_residual_max"] = max(r.certificate.balance_residual for r in runs)
    out["runs"] = len(runs)
    out["runs_passed"] = sum(bool(r.certificate.passed and r.status == "success") for r in runs)
    return out


def undamped_numbers(undamped: dict) -> dict:
    """The pair with η = ξ = C = 0: mean rate over the run and the largest excursion of θ̇."""
    out = {}
    for om, r in undamped.items():
        out[f"undamped_mean_rate_pct_{w(om)}"] = 100 * r.final_angle / r.t[-1] / r.achieved_rate
        out[f"undamped_rate_swing_pct_{w(om)}"] = 100 * float(
            np.abs(r.rate / r.achieved_rate - 1).max())
    return out


def polyhedron_numbers(poly, runs) -> dict:
    """`spin --model three_finger_polyhedron` against the box model: its peaks and permanent
    angles, and the largest relative difference of any peak or θ(5 s) of the eight runs."""
    pk, rk = by_key(poly), by_key(runs)
    lo, hi = spin.OMEGAS
    diff = max(abs(getattr(pk[k], a) / getattr(rk[k], a) - 1)
               for k in rk for a in ("peak_angle", "final_angle"))
    return {"poly_f3_peak_mrad_w05": 1e3 * pk[(3, True, lo)].peak_angle,
            "poly_f3_peak_mrad_w2": 1e3 * pk[(3, True, hi)].peak_angle,
            "poly_f2_angle_w05": pk[(2, True, lo)].final_angle,
            "poly_f2_angle_w2": pk[(2, True, hi)].final_angle,
            "poly_max_rel_diff": diff}


def undamped_pair_params():
    b = spin.base_params(2)
    off = {}
    for f in b.hand:
        off |= {f"{f.name}.eta": 0.0, f"{f.name}.xi": 0.0, f"{f.name}.C": [0.0] * len(f.q0)}
    return b.with_values(**off)


def produce(out) -> None:
    settled = {n: spin.settled_state(spin.base_params(n)) for n in spin.FINGER_COUNTS}
    table = spin.run_spin_set(out.work / "spin", settled=settled)
    shutil.copyfile(table.paths["spin.png"], out.figure("spin.png"))
    poly = spin.run_spin_set(out.work / "spin-poly", settled={2: settled[2]}, model=POLYHEDRON)
    undamped = {om: spin.run_spin(undamped_pair_params(), settled[2], om) for om in spin.OMEGAS}
    out.update(table_numbers(table.runs))
    out.update(settle_numbers(settled))
    out.update(physics_numbers(table.runs, settled))
    out.update(undamped_numbers(undamped))
    out.update(polyhedron_numbers(poly.runs, table.runs))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "in_brief": Table(
        ["", "ω0 = 0.5 rad/s", "ω0 = 2 rad/s"],
        [["3 fingers, peak angle (twist damping on / off)",
              "{f3_on_peak_mrad_w05} / {f3_off_peak_mrad_w05} mrad",
              "{f3_on_peak_mrad_w2} / {f3_off_peak_mrad_w2} mrad"]]
        + [["2 fingers, twist damping on: permanent angle",
              "{f2_on_angle_w05} rad",
              "{f2_on_angle_w2} rad"]]
        + [["2 fingers, twist damping off: angle at 5 s (still spinning)",
              "{f2_off_angle_w05:.2f} rad",
              "{f2_off_angle_w2:.2f} rad"]]),
    "runs": Table(
        ["fingers", "twist damping", "ω0", "achieved rate", "peak θ", "t_peak", "t_stop",
         "θ(5 s)", "final rate", "max turn-back", "status", "certificate", "balance residual"],
        [["3",
              "on",
              "0.5",
              "{f3_on_w05_achieved_rate:.4g}",
              "{f3_on_w05_peak_angle:.4g}",
              "{f3_on_w05_t_peak:.4g}",
              "{f3_on_w05_t_stop:.4g}",
              "{f3_on_w05_angle_5s:.4g}",
              "{f3_on_w05_final_rate:.4g}",
              "{f3_on_w05_max_turn_back:.4g}",
              "{f3_on_w05_status}",
              "{f3_on_w05_certificate}",
              "{f3_on_w05_balance_residual:.4g}"]]
        + [["3",
              "on",
              "2",
              "{f3_on_w2_achieved_rate:.4g}",
              "{f3_on_w2_peak_angle:.4g}",
              "{f3_on_w2_t_peak:.4g}",
              "{f3_on_w2_t_stop:.4g}",
              "{f3_on_w2_angle_5s:.4g}",
              "{f3_on_w2_final_rate:.4g}",
              "{f3_on_w2_max_turn_back:.4g}",
              "{f3_on_w2_status}",
              "{f3_on_w2_certificate}",
              "{f3_on_w2_balance_residual:.4g}"]]
        + [["3",
              "off",
              "0.5",
              "{f3_off_w05_achieved_rate:.4g}",
              "{f3_off_w05_peak_angle:.4g}",
              "{f3_off_w05_t_peak:.4g}",
              "{f3_off_w05_t_stop:.4g}",
              "{f3_off_w05_angle_5s:.4g}",
              "{f3_off_w05_final_rate:.4g}",
              "{f3_off_w05_max_turn_back:.4g}",
              "{f3_off_w05_status}",
              "{f3_off_w05_certificate}",
              "{f3_off_w05_balance_residual:.4g}"]]
        + [["3",
              "off",
              "2",
              "{f3_off_w2_achieved_rate:.4g}",
              "{f3_off_w2_peak_angle:.4g}",
              "{f3_off_w2_t_peak:.4g}",
              "{f3_off_w2_t_stop:.4g}",
              "{f3_off_w2_angle_5s:.4g}",
              "{f3_off_w2_final_rate:.4g}",
              "{f3_off_w2_max_turn_back:.4g}",
              "{f3_off_w2_status}",
              "{f3_off_w2_certificate}",
              "{f3_off_w2_balance_residual:.4g}"]]
        + [["2",
              "on",
              "0.5",
              "{f2_on_w05_achieved_rate:.4g}",
              "{f2_on_w05_peak_angle:.4g}",
              "{f2_on_w05_t_peak:.4g}",
              "{f2_on_w05_t_stop:.4g}",
              "{f2_on_w05_angle_5s:.4g}",
              "{f2_on_w05_final_rate:.4g}",
              "{f2_on_w05_max_turn_back:.4g}",
              "{f2_on_w05_status}",
              "{f2_on_w05_certificate}",
              "{f2_on_w05_balance_residual:.4g}"]]
        + [["2",
              "on",
              "2",
              "{f2_on_w2_achieved_rate:.4g}",
              "{f2_on_w2_peak_angle:.4g}",
              "{f2_on_w2_t_peak:.4g}",
              "{f2_on_w2_t_stop:.4g}",
              "{f2_on_w2_angle_5s:.4g}",
              "{f2_on_w2_final_rate:.4g}",
              "{f2_on_w2_max_turn_back:.4g}",
              "{f2_on_w2_status}",
              "{f2_on_w2_certificate}",
              "{f2_on_w2_balance_residual:.4g}"]]
        + [["2",
              "off",
              "0.5",
              "{f2_off_w05_achieved_rate:.4g}",
              "{f2_off_w05_peak_angle:.4g}",
              "{f2_off_w05_t_peak:.4g}",
              "{f2_off_w05_t_stop:.4g}",
              "{f2_off_w05_angle_5s:.4g}",
              "{f2_off_w05_final_rate:.4g}",
              "{f2_off_w05_max_turn_back:.4g}",
              "{f2_off_w05_status}",
              "{f2_off_w05_certificate}",
              "{f2_off_w05_balance_residual:.4g}"]]
        + [["2",
              "off",
              "2",
              "{f2_off_w2_achieved_rate:.4g}",
              "{f2_off_w2_peak_angle:.4g}",
              "{f2_off_w2_t_peak:.4g}",
              "{f2_off_w2_t_stop:.4g}",
              "{f2_off_w2_angle_5s:.4g}",
              "{f2_off_w2_final_rate:.4g}",
              "{f2_off_w2_max_turn_back:.4g}",
              "{f2_off_w2_status}",
              "{f2_off_w2_certificate}",
              "{f2_off_w2_balance_residual:.4g}"]]),
}
