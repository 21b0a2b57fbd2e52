"""docs/README-stability.md and the README's stability section: `tripfinger stability` on
Table I result folders (10 s, and a 25 s run for the creep), the ΔD∞ components along the
equilibrium manifold and the two-finger / three-finger rotation about the opposition axis
(the Python API, as examples/stability_checks.py runs it).

Every number is read from the runs' machine-readable output: stability.json, summary.json,
trajectory.h5 (through `tripfinger.storage.results.load`), or the API's return values."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from docsgen.markers import DocsError
from docsgen.output import Output, load_script, run_cli
from docsgen import tolerance as tol
from docsgen.tables import Table, grid

COMMAND = ("tripfinger simulate --t-end 10 --out R && tripfinger stability R && "
           "tripfinger stability R --time 4; tripfinger simulate --t-end 25 --out R25 && "
           "tripfinger stability R25 --time 20 && tripfinger stability R25; "
           "tripfinger simulate --t-end 14 --set integrator.rtol=1e-10 "
           "--set integrator.atol=1e-12 --out R14; python examples/stability_checks.py "
           "(ΔD∞ along the manifold, the opposition axis)")


# How far a re-run may move each number (tests/test_stability.py reads it from
# stability.json). The JSON comes from runs at the same defaults (rtol 1e-8, atol 1e-10):
# bit-identical on one machine, elsewhere apart by ~rtol relative in the state. Regular
# spectral quantities move by that times the eigenvalues' condition (κ ≲ 10² here). The static
# Jacobian's smallest kept singular value and the rank threshold move by no more than the
# Jacobian itself (Weyl: |δσ| ≤ ‖δK‖): the regular tolerance, not equality.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-5, "spectral quantities: ~rtol × the eigenvalues' condition (≲ 10²)"),
    overrides={
        "zero_largest_sample zero_largest_equilibrium newton_residual "
        "f2_settled_static_residual f2_spin_static_residual f2_settled_angle f2_spin_angle "
        "f2_spin_end_speed creep_object_vxy_max creep_object_w_max": tol.decade(
            "rounding-level (zero eigenvalues, Newton's last residual, static residuals, "
            "sideways creep): its decade", floor=1e-30),
        "eq_distance_joints eq_distance_object_position eq_distance_object_rotation "
        "eq_distance_N_hat eq_distance_joints_20s eq_distance_joints_25s "
        "creep_zero_modes_10s creep_decaying_modes_10s creep_decaying_modes_20s "
        "creep_relative_change creep_relative_rate creep_phi_rate creep_P_rate "
        "creep_V_N_rate creep_dissipation creep_K creep_distal_min creep_distal_max "
        "creep_object_vz t4_largest_real t4_slowest_decay_rate mean_step "
        "mean_step_of_bound_pct slowest_velocity_share_10s_pct Delta_f_index_value "
        "Delta_lambda_Y_index_value Delta_lambda_Z_index_value Delta_N_index_value "
        "Delta_index_rate_min": tol.close(
            1e-3, "a small difference of the state from the manifold: the creep's "
            "atol/|v| ≈ 1e-10/3e-5"),
        "steps_10s": tol.close(1e-3, "accepted steps move by a few when rounding differs"),
        "fit_rate_error_pct": tol.close(
            1e-2, "a difference of two rates (0.7 % of each), each to 1e-5"),
    })
ROOT = Path(__file__).resolve().parents[2]
DOP853_BOUND = 6.19   # |hλ| on the ray Re/Im ≈ −0.045 (docs/README-bench.md), an input


def read(folder: Path, name: str = "stability.json") -> dict:
    return json.loads((folder / name).read_text(encoding="utf-8"))


def manifold_numbers(d: dict) -> dict:
    """The manifold term's numbers (stability.json's equilibrium_manifold record)."""
    t = d["n_zero_predicted_terms"]["equilibrium_manifold"]
    return {"unknowns": t["unknowns"], "rank": t["static_rank"],
            "rank_threshold": t["rank_threshold"], "sv_kept": t["singular_values_at_gap"][0]}


def pct(x: float) -> float:
    return 100.0 * float(x)


def at(res, T: float) -> int:
    k = int(np.argmin(np.abs(res.t - T)))
    if abs(res.t[k] - T) > 1e-6:
        raise DocsError(f"no sample at {T} s")
    return k


def produce(out: Output) -> None:
    from tripfinger.storage import results
    w = out.work
    R = w / "R"
    run_cli("-q", "simulate", "--t-end", "10", "--out", str(R), cwd=w)
    run_cli("-q", "stability", str(R), cwd=w)
    shutil.copyfile(R / "eigenvalues.png", out.figure("stability-eigenvalues.png"))
    res = results.load(R)
    from_spectrum(out, read(R), read(R, "summary.json"), res)
    run_cli("-q", "stability", str(R), "--time", "4", cwd=w)
    from_sample_4s(out, read(R))
    creep(out, w)
    manifold_tables(out, res)


def from_spectrum(out: Output, d: dict, summ: dict, res) -> None:
    """Table I at 10 s: `d` its stability.json, `summ` its summary.json, `res` the run."""
    lam = np.array([complex(*e) for e in d["eigenvalues"]])
    tol = d["zero_tolerance"]
    nonzero = lam[np.abs(lam) >= tol]
    real = np.sort(nonzero[np.abs(nonzero.imag) < tol].real)[::-1]
    cplx = nonzero[np.abs(nonzero.imag) >= tol]
    if cplx.size % 2:
        raise DocsError("complex eigenvalues without their conjugates")
    out.set("n_eigenvalues", len(lam))
    out.set("n_zero", d["n_zero"])
    out.set("n_zero_predicted", d["n_zero_predicted"])
    out.set("zero_tolerance", tol)
    out.set("n_real_negative", int(real.size))
    for k, v in enumerate(real):
        out.set(f"real_eigenvalue_{k + 1}", float(v))
    out.set("n_complex_pairs", int(cplx.size // 2))
    out.set("zero_largest_sample", float(np.abs(lam[np.abs(lam) < tol]).max()))
    near = np.array([complex(*e) for e in d["equilibrium"]["eigenvalues_near_zero"]])
    out.set("zero_largest_equilibrium", float(np.abs(near).max()))
    terms = d["n_zero_predicted_terms"]
    out.set("manifold_dimension", terms["equilibrium_manifold"]["value"])
    out.set("jordan_partners", terms["jordan_partners"]["value"])
    wn = manifold_numbers(d)
    out.set("manifold_unknowns", wn["unknowns"])
    out.set("static_rank", wn["rank"])
    out.set("static_rank_threshold", wn["rank_threshold"])
    out.set("static_sv_smallest_kept", wn["sv_kept"])
    n_static = wn["unknowns"]
    out.set("n_velocity_coordinates", len(lam) - n_static)

    rate = d["slowest_decay_rate"]
    out.set("slowest_decay_rate", rate)
    sm = d["slowest_mode"]
    out.set("slowest_q_pct", pct(sm["participation"]["q"]))
    out.set("slowest_object_pct", pct(sm["participation"]["object"]))
    out.set("slowest_velocity_participation_pct", pct(sm["participation"]["velocity"]))
    out.set("slowest_velocity_share_10s_pct", pct(sm["velocity_share"]))
    m = (res.t >= 2.0) & (res.t <= 6.0)
    fit = float(-np.polyfit(res.t[m], np.log(res.speed[m]), 1)[0])
    out.set("fit_rate", fit)
    out.set("fit_rate_error_pct", (rate / fit - 1) * 100)

    f = d["fastest_mode"]
    out.set("fastest_re", f["re"])
    out.set("fastest_im", abs(f["im"]))
    out.set("fastest_velocity_pct", pct(f["participation"]["velocity"]))
    out.set("fastest_N_hat_pct", pct(f["participation"]["N_hat"]))
    out.set("fastest_re_over_im", f["re"] / abs(f["im"]))
    mod = abs(complex(f["re"], f["im"]))
    out.set("fastest_modulus", mod)
    bound = DOP853_BOUND / mod
    out.set("dop853_step_bound", bound)
    steps = summ["stats"]["steps"]
    mean_step = summ["t_reached"] / steps
    out.set("steps_10s", steps)
    out.set("mean_step", mean_step)
    out.set("mean_step_of_bound_pct", 100 * mean_step / bound)

    e = d["equilibrium"]
    out.set("newton_residual", e["residual_max_vdot"])
    out.set("newton_iterations", e["iterations"])
    dist = e["distance"]
    out.set("eq_distance_joints", dist["joints_rad"])
    out.set("eq_distance_object_position", dist["object_position_m"])
    out.set("eq_distance_object_rotation", dist["object_rotation_rad"])
    out.set("eq_distance_N_hat", dist["N_hat"])
    c = d["creep"]
    out.set("creep_zero_modes_10s", c["velocity_from_zero_modes"])
    out.set("creep_decaying_modes_10s", c["velocity_from_decaying_modes"])


def from_sample_4s(out: Output, d4: dict) -> None:
    """stability.json at Table I's 4 s sample: not settled."""
    out.set("t4_speed", d4["speed_at_time"])
    out.set("t4_n_zero", d4["n_zero"])
    out.set("t4_n_zero_predicted", d4["n_zero_predicted"])
    lam4 = np.array([complex(*e) for e in d4["eigenvalues"]])
    out.set("t4_largest_real", float(lam4.real.max()))
    out.set("t4_slowest_decay_rate", d4["slowest_decay_rate"])
    sv4 = d4["slowest_velocity_mode"]
    out.set("t4_slowest_velocity_mode", sv4["re"])
    out.set("t4_slowest_velocity_share_pct", pct(sv4["velocity_share"]))


def creep(out: Output, w: Path) -> None:
    """The creep: a 25 s run (stability at 20 and 25 s), and a tighter one to 14 s."""
    from tripfinger.storage import results
    R25 = w / "R25"
    run_cli("-q", "simulate", "--t-end", "25", "--out", str(R25), cwd=w)
    r25 = results.load(R25)
    v = {T: float(r25.speed[at(r25, T)]) for T in (12.0, 14.0, 20.0, 25.0)}
    out.set("creep_speed_12s", v[12.0])
    out.set("creep_speed_20s", v[20.0])
    out.set("creep_speed_25s", v[25.0])
    rel = abs(v[25.0] - v[12.0]) / v[12.0]
    out.set("creep_relative_change", rel)
    out.set("creep_relative_rate", rel / 13.0)
    R14 = w / "R14"
    run_cli("-q", "simulate", "--t-end", "14", "--set", "integrator.rtol=1e-10",
            "--set", "integrator.atol=1e-12", "--out", str(R14), cwd=w)
    r14 = results.load(R14)
    out.set("creep_speed_14s", v[14.0])
    out.set("creep_speed_14s_tight", float(r14.speed[-1]))
    run_cli("-q", "stability", str(R25), "--time", "20", cwd=w)
    d20 = read(R25)
    out.set("creep_decaying_modes_20s", d20["creep"]["velocity_from_decaying_modes"])
    out.set("eq_distance_joints_20s", d20["equilibrium"]["distance"]["joints_rad"])
    run_cli("-q", "stability", str(R25), cwd=w)
    d25 = read(R25)
    out.set("eq_distance_joints_25s", d25["equilibrium"]["distance"]["joints_rad"])
    # what moves, at 25 s: the object's velocity (world frame) and angular velocity, and the
    # distal joints (index and middle joints 2–4, thumb 3–5)
    k = at(r25, 25.0)
    xd = r25.state("object.xd")[k]
    out.set("creep_object_vz", float(xd[2]))
    out.set("creep_object_vxy_max", float(np.abs(xd[:2]).max()))
    out.set("creep_object_w_max", float(np.abs(r25.state("object.w")[k]).max()))
    distal = np.concatenate([np.abs(r25.state("index.qd")[k][1:]),
                             np.abs(r25.state("middle.qd")[k][1:]),
                             np.abs(r25.state("thumb.qd")[k][2:])])
    out.set("creep_distal_min", float(distal.min()))
    out.set("creep_distal_max", float(distal.max()))
    a, b = at(r25, 12.0), at(r25, 25.0)
    span = r25.t[b] - r25.t[a]

    def rate_of(name: str) -> float:
        y = r25.output(name).ravel()
        return float((y[b] - y[a]) / span)
    out.set("creep_phi_rate", rate_of("phi"))
    out.set("creep_P_rate", rate_of("P"))
    out.set("creep_V_N_rate", rate_of("V_N"))
    diss = r25.state("dissipated").ravel()
    out.set("creep_dissipation", float((diss[b] - diss[a]) / span))
    out.set("creep_K", float(np.mean(r25.output("K").ravel()[a:b + 1])))


def manifold_tables(out: Output, res) -> None:
    """ΔD∞ along the manifold at the equilibrium near the 10 s run's end, and the rotation
    about the opposition axis (examples/stability_checks.py's functions)."""
    from tripfinger.analysis import equilibrium as eqm
    from tripfinger.config import params
    from tripfinger.analysis.jacobians import derivatives
    ex = load_script(ROOT / "examples" / "stability_checks.py")
    model = res.model
    p = params.pack(res.params, model.manifest)
    eq = eqm.find(model, derivatives(model.name), res.x[-1], p)
    dd = ex.delta_d_along_manifold(model, eq.x, p)
    for name in ("Delta_lambda_X_middle", "Delta_lambda_X_thumb", "Delta_N_middle",
                 "Delta_N_thumb", "Delta_f_middle", "Delta_f_thumb", "Delta_lambda_Z_middle",
                 "Delta_lambda_Z_thumb", "Delta_f_index", "Delta_lambda_Y_index",
                 "Delta_lambda_Z_index", "Delta_N_index"):
        out.set(f"{name}_value", dd[name][0])
        if not name.endswith("_index"):
            out.set(f"{name}_rate", dd[name][1])
    idx = [dd[n][1] for n in dd if n.endswith("_index")]
    out.set("Delta_index_rate_min", min(idx))
    out.set("Delta_index_rate_max", max(idx))

    # two fingers against three: the rotation about the opposition axis
    for row in ex.opposition_rows():
        tag = f"f{row['fingers']}_{row['state']}"
        out.set(f"{tag}_n_zero", row["n_zero"])
        out.set(f"{tag}_n_zero_predicted", row["n_zero_predicted"])
        out.set(f"{tag}_static_residual", row["static_residual"])
        out.set(f"{tag}_angle", row["angle_to_manifold"])
        if row["fingers"] == 2 and row["state"] == "spin":
            a = row["analysis"]
            out.set("f2_jordan_partners", a["n_zero_predicted_terms"]["jordan_partners"]["value"])
            wn2 = manifold_numbers(a)
            out.set("f2_manifold_unknowns", wn2["unknowns"])
            out.set("f2_static_rank", wn2["rank"])
            out.set("f2_spin_end_speed", row["speed"])
            out.set("f2_n_coordinates", len(a["eigenvalues"]))
        if row["fingers"] == 2 and row["state"] == "settled":
            sm2 = row["analysis"]["slowest_mode"]
            out.set("f2_slowest_mode", sm2["re"])
            out.set("f2_slowest_velocity_pct", pct(sm2["participation"]["velocity"]))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "in_brief": Table(
        ["quantity", "measured"],
        [["slowest decay rate",
              "{slowest_decay_rate:.4g} s⁻¹; the ln\\|v\\| fit over 2–6 s gives {fit_rate:.4g} s⁻¹ ({fit_rate_error_pct:+.1f} %)"]]
        + [["zero eigenvalues",
              "{n_zero:d} = an equilibrium manifold of dimension {manifold_dimension:d} ({manifold_unknowns:d} unknowns, static rank {static_rank:d}) + {jordan_partners:d} Jordan partner"]]
        + [["fastest mode",
              "{fastest_re:.4g} ± {fastest_im:.4g}i s⁻¹: DOP853's step bound {dop853_step_bound:.1e} s; the run's mean step is {mean_step:.1e} s"]]
        + [["Newton equilibrium",
              "residual {newton_residual:.2g}, {eq_distance_joints:.2g} rad from the sample"]]
        + [["the creep (\\|v\\| = {creep_speed_12s:.3g} at 12 s, {creep_speed_25s:.3g} at 25 s)",
              "a constant-speed drift along the manifold (the Jordan block), driven by the controller's virtual-spring potential ({creep_phi_rate:.2g} W); not integration error, not a slow approach"]]),
    "predictions": Table(
        ["quantity", "measured"],
        [["eigenvalues",
              "{n_eigenvalues:d}: {n_zero:d} zero, {n_real_negative:d} real negative ({real_eigenvalue_1:.4g}, {real_eigenvalue_2:#.3g}, {real_eigenvalue_3:#.3g}, {real_eigenvalue_4:#.3g}, {real_eigenvalue_5:#.3g} s⁻¹), {n_complex_pairs:d} complex pairs"]]
        + [["slowest decay rate",
              "**{slowest_decay_rate:.4g} s⁻¹**; the least-squares fit of ln\\|v\\| over 2–6 s gives {fit_rate:.4g} s⁻¹ (**{fit_rate_error_pct:+.2f} %**)"]]
        + [["slowest mode",
              "real, participation: joints {slowest_q_pct:.0f} %, object {slowest_object_pct:.0f} %, velocity {slowest_velocity_participation_pct:.1f} %: an overdamped position mode (the rate is about stiffness / damping, which is why smaller C makes it faster, see below); it carries {slowest_velocity_share_10s_pct:.0f} % of the velocity at 10 s and {t4_slowest_velocity_share_pct:.0f} % at 4 s"]]
        + [["fastest mode",
              "{fastest_re:.4g} ± {fastest_im:.4g}i s⁻¹, velocity {fastest_velocity_pct:.0f} %, N̂ {fastest_N_hat_pct:.0f} %"]]
        + [["zero eigenvalues",
              "{n_zero:d} (largest {zero_largest_sample:.3g} s⁻¹ at the sample, {zero_largest_equilibrium:.2g} at the equilibrium), predicted {n_zero_predicted:d} = {manifold_dimension:d} + {jordan_partners:d}"]]
        + [["equilibrium manifold",
              "{manifold_unknowns:d} unknowns at v = 0, static Jacobian of rank {static_rank:d} (its smallest singular value {static_sv_smallest_kept:.2g}, the threshold {static_rank_threshold:.2g}): dimension **{manifold_dimension:d}**"]]
        + [["Jordan partner",
              "**{jordan_partners:d}**: a velocity that no mode damps, see the creep"]]),
    "delta_d_manifold": Table(
        ["ΔD∞ component", "value at the equilibrium", "rate along the manifold"],
        [["Δλ_X middle, Δλ_X thumb",
              "{Delta_lambda_X_middle_value:.3g}, {Delta_lambda_X_thumb_value:.3g}",
              "{Delta_lambda_X_middle_rate:.3g}, {Delta_lambda_X_thumb_rate:.3g}"]]
        + [["ΔN middle, ΔN thumb",
              "{Delta_N_middle_value:.3g}, {Delta_N_thumb_value:.3g}",
              "{Delta_N_middle_rate:.2f}, {Delta_N_thumb_rate:.2f}"]]
        + grid(["{%_middle_value:.2e}, {%_thumb_value:.2e}",
              "{%_middle_rate:.2g}, {%_thumb_rate:.2g}"],
             [("Δf middle, Δf thumb", "Delta_f"),
              ("Δλ_Z middle, Δλ_Z thumb", "Delta_lambda_Z")])
        + [["Δf index, Δλ_Y index, Δλ_Z index, ΔN index",
              "{Delta_f_index_value:.2g}, {Delta_lambda_Y_index_value:.2g}, {Delta_lambda_Z_index_value:.2g}, {Delta_N_index_value:.2g}",
              "{Delta_index_rate_min:.2g} … {Delta_index_rate_max:.1g}"]]),
    "opposition_axis": Table(
        ["state", "zero eigenvalues (predicted)", "static residual of that turn",
         "angle to the manifold"],
        grid(["{%_n_zero:d} ({%_n_zero_predicted:d})",
              "{%_static_residual:.1e}",
              "{%_angle:.2g} rad"],
             [("2 fingers, settled", "f2_settled"),
              ("2 fingers, end of the spin", "f2_spin")])
        + grid(["{%_n_zero:d} ({%_n_zero_predicted:d})",
              "{%_static_residual:.1e}",
              "{%_angle:.2f} rad"],
             [("3 fingers, settled", "f3_settled"),
              ("3 fingers, end of the spin", "f3_spin")])),
}
