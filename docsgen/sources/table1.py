"""Table I through the Python API: the numbers of README "What the simulation shows (Table I)",
"The energy certificate", "The model, briefly" and "Exit codes ..." (memory per sample), and
of docs/model.md (§2's initial contacts, §8's ΔD∞ reading, §9's creep, §12's rim and friction).

Every number is taken from the Result objects of the runs below (their samples, outputs,
certificate and warnings) or from the model's manifest; nothing is typed in.
"""
from __future__ import annotations

import json
import math

import numpy as np
from docsgen import tolerance as tol
from docsgen.tables import Table

COMMAND = ('python -c "from tripfinger import simulate, table1; simulate(table1(), t_end=10)" '
           "(also t_end=20, and t_end=10 with integrator.method = 'dopri5')")


# How far a re-run may move each number (tests/test_simulate.py reads it from table1.json).
# The JSON comes from a run at the same defaults (rtol 1e-8, atol 1e-10): bit-identical on one
# machine, elsewhere apart by at most the global error of both. Measured against an rtol
# 1e-11 run (from_run on both): regular values < 1e-8 relative, so 1e-6 = 100·rtol.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "regular values (forces, angles, peaks, offsets, |v| at 1 s, 5 s) "
                      "move < 1e-8 against an rtol 1e-11 run: 100·rtol"),
    overrides={
        "max_dE_dt t_max_dE_dt": tol.exact(
            "the t = 0 sample's: every term of dE/dt (45) carries v, which starts at exactly 0"),
        "rim_cross_t": tol.close(1e-9, "the same crossing of the same run: across machines the "
                                 "rtol 1e-8 runs differ by < 1e-11 here (against rtol 1e-11)"),
        "t_settled": tol.close(0.0, "the first 1 ms output sample with |v| < 1e-3: one sample "
                               "either way", abs=1e-3 + 1e-12),
        "balance_residual max_constraint_residual balance_residual_dopri5 "
        "DD_change_10_20_of_peak": tol.decade(
            "the integration error itself (rtol 1e-11 gives 10–1000× smaller): its decade"),
        "object_force_end_over_peak object_torque_end_over_peak": tol.close(
            0.1, "net force/torque over peak at 10 s, a 1e-9 remainder of O(1) terms: < 1e-2 "
            "against rtol 1e-11"),
        "speed_10s speed_20s Df_i_end Dl_Yi_end Dl_Zi_end DN_i_end finger_eq_closure "
        "max_dE_dt_after_0": tol.close(
            1e-3, "small end values of decaying quantities: < 3e-5 against rtol 1e-11"),
    })
FINGERS = ("index", "middle", "thumb")
SPEED_SETTLED = 1e-3       # README's threshold for "settled" (docs/model.md §9)


def at(r, t: float) -> int:
    """The sample index of time t (samples every dt_out from 0)."""
    return int(np.searchsorted(r.t, t - 1e-9))


def scalar(r, name: str, i: int) -> float:
    return float(np.ravel(r[name][i])[0])


def finger_equation_closure(r, model, params) -> float:
    """docs/model.md §8's static finger equations at the last sample: the largest residual of
    −J_0ᵀ n Δf + (rows_q)ᵀ Δλ + r Q ΔN over the fingers, relative to that finger's largest term."""
    from tripfinger.config import params as tp
    from tripfinger.config.state import R_from_quat
    x, y = r.x[-1], r.y[-1]
    kin = model.kinematics(x, tp.pack(params, model.manifest))
    R = R_from_quat(x[model.state["object.quat"].slice])
    g = lambda n: y[model.outputs[n].slice]  # noqa: E731
    worst, col = 0.0, 0
    for j, (f, fm) in enumerate(zip(model.fingers, model.manifest["fingers"])):
        fc, n = fm["face"], model.dof[f]
        n_out = fc["sign"] * R[:, "XYZ".index(fc["normal"])]
        rows = kin["A"][2 * j:2 * j + 2, col:col + n]
        dl = np.array([g(f"Delta_lambda_{a}_{f}")[0] for a in fc["tangents"]])
        lam = np.array([g(f"lambda_{a}_{f}")[0] for a in fc["tangents"]])
        res = (-kin[f"J0_{f}"].T @ n_out * g(f"Delta_f_{f}")[0] + rows.T @ dl
               + params.finger(f).r * g("Q")[0] * g(f"Delta_N_{f}"))
        largest = max(np.abs(kin[f"J0_{f}"].T @ n_out * g(f"f_{f}")[0]).max(),
                      np.abs(rows.T @ lam).max())
        worst = max(worst, float(np.abs(res).max() / largest))
        col += n
    return worst


# ΔD∞ components as README's table groups them: (key, output, component or None for all)
DELTA = [("Df_i", "Delta_f_index", 0), ("Df_m", "Delta_f_middle", 0),
         ("Df_t", "Delta_f_thumb", 0),
         ("Dl_Yi", "Delta_lambda_Y_index", 0), ("Dl_Zi", "Delta_lambda_Z_index", 0),
         ("Dl_Xm", "Delta_lambda_X_middle", 0), ("Dl_Xt", "Delta_lambda_X_thumb", 0),
         ("Dl_Zm", "Delta_lambda_Z_middle", 0), ("Dl_Zt", "Delta_lambda_Z_thumb", 0),
         ("DN_i", "Delta_N_index", None), ("DN_m1", "Delta_N_middle", 0),
         ("DN_t1", "Delta_N_thumb", 0), ("DN_t2", "Delta_N_thumb", 1)]


PCT_SHOWN = ("Df_m", "Df_t", "Dl_Zm", "Dl_Zt", "DN_m1", "DN_t1", "DN_t2")


def component(r, name: str, k) -> np.ndarray:
    a = np.asarray(r[name]).reshape(len(r.t), -1)
    return a if k is None else a[:, k]


def delta_D(out, r) -> None:
    """Peaks and 10 s values (signed; for a vector, its largest |entry|) and end/peak ratios."""
    for key, name, k in DELTA:
        a = component(r, name, k)
        peak = float(np.abs(a).max())
        end = a[-1] if k is not None else np.abs(a[-1]).max()
        out.set(f"{key}_peak", peak)
        out.set(f"{key}_end", float(end))
        if key in PCT_SHOWN:
            out.set(f"{key}_end_pct", 100 * abs(float(end)) / peak)


def rim_and_mu(out, r) -> None:
    for t, tag in ((0.0, "0"), (1.0, "1s"), (10.0, "10s")):
        i = at(r, t)
        for f in FINGERS:
            out.set(f"rim_{f}_{tag}", math.degrees(scalar(r, f"rim_angle_{f}", i)))
            out.set(f"mu_{f}_{tag}", scalar(r, f"mu_{f}", i))
    rim = [w for w in r.warnings if w["kind"] == "rim"]
    assert [w["finger"] for w in rim] == ["middle"], rim
    out.set("rim_cross_t", rim[0]["t"])
    past = np.degrees(np.asarray(r["rim_angle_middle"]).ravel()[at(r, 1.0):]) - 90.0
    out.set("rim_middle_past_deg_from_1s_min", float(past.min()))
    out.set("rim_middle_past_deg_from_1s_max", float(past.max()))
    f0 = [scalar(r, f"f_{f}", 0) for f in FINGERS]
    out.set("f0_min", min(f0))
    out.set("f0_max", max(f0))


def initial_geometry(out, r, model, params) -> None:
    """docs/model.md §2: fingertip centres relative to their roots, penetrations and contact
    coordinates at t = 0 (mm)."""
    from tripfinger.config import params as tp
    kin = model.kinematics(r.x[0], tp.pack(params, model.manifest))
    for f in FINGERS:
        c = (np.ravel(kin[f"x0_{f}"]) - np.asarray(params.finger(f).root)) * 1e3
        for axis, v in zip("xyz", c):
            out.set(f"x0_{f}_{axis}_mm", float(v))
        out.set(f"dr0_{f}_mm", 1e3 * scalar(r, f"delta_r_{f}", 0))
    for name in ("Y_index", "Z_index", "X_middle", "Z_middle", "X_thumb", "Z_thumb"):
        out.set(f"{name}_0_mm", 1e3 * scalar(r, name, 0))
    out.set("dr0_max_mm", max(out.numbers[f"dr0_{f}_mm"] for f in FINGERS))


def model_sizes(out, model) -> None:
    """State, output and parameter counts from the manifests; bytes per output sample."""
    from pathlib import Path
    import generated
    two = json.loads((Path(generated.__file__).parent / "two_finger" / "manifest.json")
                     .read_text(encoding="utf-8"))
    out.set("n_states", model.nx)
    out.set("n_states_two_finger", int(two["state"]["size"]))
    out.set("n_outputs", model.ny)
    out.set("n_params", int(model.manifest["parameters"]["size"]))
    doubles = 1 + model.nx + model.ny
    out.set("sample_doubles", doubles)
    out.set("sample_bytes", 8 * doubles)
    dt_out = 1e-3
    out.set("MB_per_simulated_s", 8 * doubles / dt_out / 1e6)


def produce(out) -> None:
    from tripfinger import simulate, table1
    P = table1()
    r = simulate(P, t_end=10.0)
    r20 = simulate(P, t_end=20.0)
    r5 = simulate(P.with_values(**{"integrator.method": "dopri5"}), t_end=10.0)
    from_run(out, r, P)
    from_other_runs(out, r, r20, r5)


def from_run(out, r, P) -> None:
    """Everything the 10 s run (DOP853, defaults) gives (tests/test_simulate.py re-measures
    these on its session run)."""
    assert r.status == "success" and r.t[-1] == 10.0, r.message
    model = r.model
    v = r.speed
    out.set("speed_1s", v[at(r, 1.0)])
    out.set("speed_5s", v[at(r, 5.0)])
    out.set("speed_10s", v[-1])
    out.set("speed_5s_pct_of_1s", 100 * v[at(r, 5.0)] / v[at(r, 1.0)])
    above = np.nonzero(v >= SPEED_SETTLED)[0]
    out.set("t_settled", r.t[above[-1] + 1])           # from then on |v| < 1e-3

    for f in FINGERS:
        out.set(f"f_{f}_end", scalar(r, f"f_{f}", -1))
        out.set(f"dr_{f}_end_mm", 1e3 * scalar(r, f"delta_r_{f}", -1))
    dr_end = max(scalar(r, f"delta_r_{f}", -1) for f in FINGERS)
    rr = P.finger("middle").r
    out.set("patch_radius_end_mm", 1e3 * math.sqrt(2 * rr * dr_end - dr_end ** 2))

    c = r.certificate
    out.set("balance_residual", c.balance_residual)
    out.set("max_dE_dt", c.max_dE_dt)
    dE = np.asarray(r["dE_dt"]).ravel()
    out.set("t_max_dE_dt", float(r.t[int(np.argmax(dE))]))
    out.set("max_dE_dt_after_0", float(dE[1:].max()))
    out.set("max_constraint_residual", c.max_constraint_residual)
    for k in ("object_force", "object_torque"):
        a = np.asarray(r[k])
        out.set(f"{k}_end_over_peak", float(np.abs(a[-1]).max() / np.abs(a).max()))
    out.set("finger_eq_closure", finger_equation_closure(r, model, P))

    delta_D(out, r)
    rim_and_mu(out, r)
    initial_geometry(out, r, model, P)
    model_sizes(out, model)


def from_other_runs(out, r, r20, r5) -> None:
    """What needs the 20 s run and the DOPRI5 run (tests/test_simulate.py, slow)."""
    assert r20.status == "success" and r5.status == "success", (r20.message, r5.message)
    out.set("speed_20s", r20.speed[-1])
    change = 0.0
    for key, name, k in DELTA:
        a, b = component(r, name, k), component(r20, name, k)
        end = a[-1] if k is not None else np.abs(a[-1]).max()
        end20 = b[-1] if k is not None else np.abs(b[-1]).max()
        change = max(change, abs(float(end20) - float(end)) / float(np.abs(a).max()))
    out.set("DD_change_10_20_of_peak", change)
    c = r.certificate
    out.set("balance_residual_dopri5", r5.certificate.balance_residual)
    worst = max(c.balance_residual, r5.certificate.balance_residual)
    out.set("balance_orders_below", math.floor(math.log10(c.balance_tolerance / worst)))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "shows": Table(
        ["quantity", "measured"],
        [["status",
              "`success`"]]
        + [["\\|v\\| at 1 s, 5 s, 10 s",
              "{speed_1s}, {speed_5s:.2e} ({speed_5s_pct_of_1s:.2g} % of 1 s), {speed_10s:.2g}"]]
        + [["\\|v\\| falls below 1e-3",
              "at {t_settled} s; after 10 s a creep of {speed_10s} remains ({speed_20s} at 20 s: a property of the model, docs/model.md §9)"]]
        + [["final normal forces f_i, f_m, f_t",
              "{f_index_end}, {f_middle_end}, {f_thumb_end} N"]]
        + [["final penetrations Δr_i, Δr_m, Δr_t",
              "{dr_index_end_mm}, {dr_middle_end_mm}, {dr_thumb_end_mm} mm (r = 10 mm)"]]
        + [["energy balance residual \\|E − E(0) + ∫dissipation\\| / E(0)",
              "{balance_residual:.2g} (DOP853; {balance_residual_dopri5:.2g} with DOPRI5)"]]
        + [["max dE/dt",
              "{max_dE_dt:.3g} (at t = {t_max_dE_dt:.3g}; negative afterwards, at most {max_dE_dt_after_0:.2g} W)"]]
        + [["max \\|A v\\| (rolling-constraint residual)",
              "{max_constraint_residual:.2g} m/s"]]
        + [["net force / torque on the object at 10 s",
              "{object_force_end_over_peak:.2g} / {object_torque_end_over_peak:.2g} of their peaks"]]
        + [["static finger equations of docs/model.md §8 at 10 s",
              "close to ≤ {finger_eq_closure:.2g} of their largest term"]]),
    "delta_d": Table(
        ["component", "peak", "at 10 s", "vanishes?"],
        [["Δf_i",
              "{Df_i_peak:.3g}",
              "{Df_i_end:.1e}",
              "yes"]]
        + [["Δf_m, Δf_t",
              "{Df_m_peak:.2f}, {Df_t_peak:.2f}",
              "{Df_m_end:.1e}, {Df_t_end:.1e}",
              "almost ({Df_m_end_pct:.1g}, {Df_t_end_pct:.1g} % of peak), settles"]]
        + [["Δλ_Yi, Δλ_Zi",
              "{Dl_Yi_peak:.3g}, {Dl_Zi_peak:.3g}",
              "{Dl_Yi_end:.1e}, {Dl_Zi_end:.1e}",
              "yes"]]
        + [["Δλ_Xm, Δλ_Xt",
              "{Dl_Xm_peak:.2f}, {Dl_Xt_peak:.2f}",
              "{Dl_Xm_end:.3g}, {Dl_Xt_end:+.3g}",
              "**no**"]]
        + [["Δλ_Zm, Δλ_Zt",
              "{Dl_Zm_peak:.2f}, {Dl_Zt_peak:.2f}",
              "{Dl_Zm_end:.3g}, {Dl_Zt_end:+.3g}",
              "no ({Dl_Zm_end_pct:.1g}, {Dl_Zt_end_pct:.1g} % of peak)"]]
        + [["ΔN_i (largest joint)",
              "{DN_i_peak:.3g}",
              "{DN_i_end:.0e}",
              "yes"]]
        + [["ΔN_m (joint 1); ΔN_t (joints 1, 2)",
              "{DN_m1_peak:.2f}; {DN_t1_peak:.2f}, {DN_t2_peak:.2f}",
              "{DN_m1_end:.2g}; {DN_t1_end:.1g}, {DN_t2_end:.2g}",
              "**no**"]]),
    "rim_friction": Table(
        ["", "index", "middle", "thumb"],
        [["rim angle at t = 0, 1 s, 10 s",
              "{rim_index_0:.1f}°, {rim_index_1s:.1f}°, {rim_index_10s:.1f}°",
              "{rim_middle_0:.1f}°, {rim_middle_1s:.1f}°, {rim_middle_10s:.1f}°",
              "{rim_thumb_0:.1f}°, {rim_thumb_1s:.1f}°, {rim_thumb_10s:.1f}°"]]
        + [["μ needed at t = 0, 1 s, 10 s",
              "{mu_index_0:.2g}, {mu_index_1s:.2f}, {mu_index_10s:.2f}",
              "{mu_middle_0:.2g}, {mu_middle_1s:.2f}, {mu_middle_10s:.2f}",
              "{mu_thumb_0:.2g}, {mu_thumb_1s:.2f}, {mu_thumb_10s:.2f}"]]),
    "rim_angles": Table(
        ["t", "index", "middle", "thumb"],
        [["0",
              "{rim_index_0:.1f}°",
              "{rim_middle_0:.1f}°",
              "{rim_thumb_0:.1f}°"]]
        + [["1 s",
              "{rim_index_1s:.1f}°",
              "{rim_middle_1s:.1f}°",
              "{rim_thumb_1s:.1f}°"]]
        + [["10 s",
              "{rim_index_10s:.1f}°",
              "{rim_middle_10s:.1f}°",
              "{rim_thumb_10s:.1f}°"]]),
    "friction_needed": Table(
        ["t", "index", "middle", "thumb"],
        [["0 (f_j = {f0_min:.2g}–{f0_max:.2g} N)",
              "{mu_index_0:.2g}",
              "{mu_middle_0:.2g}",
              "{mu_thumb_0:.2g}"]]
        + [["1 s",
              "{mu_index_1s:.2f}",
              "{mu_middle_1s:.2f}",
              "{mu_thumb_1s:.2f}"]]
        + [["10 s",
              "{mu_index_10s:.2f}",
              "{mu_middle_10s:.2f}",
              "{mu_thumb_10s:.2f}"]]),
}
