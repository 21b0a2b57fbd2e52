"""docs/README-stability.md's tuning section and the README's stability section:
`tripfinger tune` on Table I (the README's command), on a detuned Table I (C tripled) and on
two fingers, the tuned gains' creep, and the eigenvalue sensitivities against central
differences of σ. Every number is read from tune.json, trajectory.h5, stability.json or the
API's return values."""
from __future__ import annotations

import json
import shutil

import numpy as np

from docsgen.markers import DocsError
from docsgen.output import Output, run_cli
from docsgen import tolerance as tol
from docsgen.tables import Table

COMMAND = ("tripfinger tune --param scale.C=0.25:4 --param scale.Gamma_N=0.25:4 --t-settle 15 "
           "--out T; tripfinger simulate --config T/tuned.toml --t-end 15 --out TR && "
           "tripfinger stability TR; tripfinger tune --config detuned.toml (Table I, C tripled) "
           "--param scale.C=0.1:1 --t-settle 16; tripfinger tune --set fingers=2 "
           "--param scale.C=0.25:4 --t-settle 10; tripfinger.analysis.tune.evaluate at θ ± 1e-4 "
           "(scale.C, control.f_d)")


# How far a re-run may move each number (tests/test_tune.py reads it from tune.json). The runs
# use the same defaults (rtol 1e-8): bit-identical on one machine, elsewhere apart by ~rtol in
# the state.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-5, "σ at the Newton equilibrium, predicted settling times and θ are "
                      "smooth in the end state: ~rtol × conditioning"),
    overrides={
        "sensitivity_rel_error_scale_C sensitivity_rel_error_control_f_d": tol.decade(
            "the sensitivities' agreement with differences (truncation, Newton's rounding)"),
        "*_measured": tol.close(0.0, "a measured settling time: the first 1 ms sample below "
                                "1e-3, one sample either way", abs=1e-3 + 1e-12),
        "*t0": tol.close(0.0, "t₀ of the pair: half a sample", abs=5e-4 + 1e-12),
        "*_measured_factor": tol.close(1e-3, "a ratio of measured settling times (one sample "
                                       "of ~1 s each)"),
        "*_factor_error_pct": tol.close(0.0, "a percentage error of such a ratio: 0.1 points",
                                        abs=0.1),
    })
DETUNE_C = 3.0      # the detuned grasp: Table I with every C tripled (an input)
SENSITIVITY_STEP = 1e-4   # central-difference step in θ (tests/test_tune.py's analysis)


def tune_json(folder) -> dict:
    d = json.loads((folder / "tune.json").read_text(encoding="utf-8"))
    if d["measured_factor"] is None:
        raise DocsError(f"{folder}: a run did not settle")
    return d


def put(out: Output, tag: str, d: dict) -> None:
    """σ, θ, predicted and measured settling, the factors of one tune.json."""
    for side in ("base", "tuned"):
        s = d[side]
        out.set(f"{tag}_{side}_rate", s["rate"])
        out.set(f"{tag}_{side}_predicted", s["predicted_settling"])
        out.set(f"{tag}_{side}_measured", s["measured_settling"])
    for k, v in d["tuned"]["theta"].items():
        out.set(f"{tag}_tuned_{k.replace('.', '_')}", v)
    out.set(f"{tag}_predicted_factor", d["predicted_factor"])
    out.set(f"{tag}_measured_factor", d["measured_factor"])
    out.set(f"{tag}_factor_error_pct", 100 * d["factor_error"])


def produce(out: Output) -> None:
    from tripfinger.config import params
    from tripfinger.storage import results
    from tripfinger.analysis import tune as tu
    from tripfinger.run.simulate import simulate
    from tripfinger.commands.tune_command import toml_text

    w = out.work
    T = w / "T"
    run_cli("-q", "tune", "--param", "scale.C=0.25:4", "--param", "scale.Gamma_N=0.25:4",
            "--t-settle", "15", "--out", str(T), cwd=w)
    d = tune_json(T)
    shutil.copyfile(T / "tune.png", out.figure("tune.png"))
    put(out, "table1", d)
    out.set("table1_tuned_mode_re", d["tuned"]["mode"][0])
    out.set("table1_tuned_mode_im", abs(d["tuned"]["mode"][1]))
    out.set("t0", d["t0"])

    # the tuned gains' creep, and the tuned slowest mode's participation
    TR = w / "TR"
    run_cli("-q", "simulate", "--config", str(T / "tuned.toml"), "--t-end", "15",
            "--out", str(TR), cwd=w)
    r = results.load(TR)
    k6 = int(np.argmin(np.abs(r.t - 6.0)))
    out.set("tuned_speed_6s", float(r.speed[k6]))
    out.set("tuned_speed_15s", float(r.speed[-1]))
    run_cli("-q", "stability", str(TR), cwd=w)
    st = json.loads((TR / "stability.json").read_text(encoding="utf-8"))
    # the tuned slowest mode (tune.json, at the equilibrium) among the 15 s sample's modes,
    # and the overdamped position mode beside it (the real mode nearest −σ)
    lam_t = complex(d["tuned"]["mode"][0], abs(d["tuned"]["mode"][1]))
    modes = st["modes"]

    def off(m: dict) -> float:
        return abs(complex(m["re"], abs(m["im"])) - lam_t)
    pair = min(modes, key=off)
    if off(pair) > 1e-2 * abs(lam_t):
        raise DocsError("the tuned slowest mode is not among the tuned run's modes")
    out.set("tuned_pair_velocity_pct", 100 * pair["participation"]["velocity"])
    out.set("tuned_pair_N_hat_pct", 100 * pair["participation"]["N_hat"])
    real = [m for m in modes if abs(m["im"]) < st["zero_tolerance"] and m["re"] < -st["zero_tolerance"]]
    pos = min(real, key=lambda m: abs(m["re"] - lam_t.real))
    out.set("tuned_position_mode", pos["re"])

    # a detuned grasp: Table I with C tripled, as a configuration file
    base = params.table1()
    detuned = base.with_values(**tu.overrides(base, {"scale.C": DETUNE_C}))
    cfg = w / "detuned.toml"
    cfg.write_text(toml_text(detuned, {"scale.C": DETUNE_C}), encoding="utf-8")
    TD = w / "TD"
    run_cli("-q", "tune", "--config", str(cfg), "--param", "scale.C=0.1:1", "--t-settle", "16",
            "--out", str(TD), cwd=w)
    put(out, "detuned", tune_json(TD))

    # two fingers
    T2 = w / "T2"
    run_cli("-q", "tune", "--set", "fingers=2", "--param", "scale.C=0.25:4", "--t-settle", "10",
            "--out", str(T2), cwd=w)
    d2 = tune_json(T2)
    put(out, "pair", d2)
    out.set("pair_t0", d2["t0"])

    # dσ/dθ from the eigenvectors against central differences of σ (re-solved by Newton)
    # at Table I's 10 s state, as tests/test_tune.py does
    base_run_end = simulate(base, t_end=10.0).x[-1]
    for key in ("scale.C", "control.f_d"):
        th = tu.initial_theta(base, [key])
        pt = tu.evaluate(base, th, base_run_end)
        h = SENSITIVITY_STEP
        up = tu.evaluate(base, {key: th[key] + h}, pt.x_eq, with_gradient=False).rate
        dn = tu.evaluate(base, {key: th[key] - h}, pt.x_eq, with_gradient=False).rate
        fd = (up - dn) / (2 * h)
        out.set(f"sensitivity_rel_error_{key.replace('.', '_')}",
                abs(pt.gradient[key] / fd - 1))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "tuned": Table(
        ["", "scale.C", "scale.Gamma_N", "σ [1/s]", "t_s predicted", "t_s measured"],
        [["Table I",
              "1",
              "1",
              "{table1_base_rate:.4g}",
              "{table1_base_predicted:.3g} s",
              "{table1_base_measured:.3g} s"]]
        + [["tuned",
              "{table1_tuned_scale_C:.3g}",
              "{table1_tuned_scale_Gamma_N:.3g} (bound)",
              "{table1_tuned_rate:.4g}",
              "{table1_tuned_predicted:.3g} s",
              "{table1_tuned_measured:.3g} s"]]
        + [["factor",
              "",
              "",
              "",
              "**{table1_predicted_factor:.3g}**",
              "**{table1_measured_factor:.3g}** ({table1_factor_error_pct:+.1f} %)"]]),
}
