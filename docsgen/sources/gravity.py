"""Table I under gravity (README "Gravity." paragraph, docs/README-spin.md "Gravity").

Runs `tripfinger.studies.gravity.run_gravity` (what `tripfinger spin` runs into its folder: it writes
gravity.json and the figure spin_gravity.png), takes the numbers from that gravity.json, and
runs the variants the prose quotes with `tripfinger.studies.gravity.gravity_run`: a ten times lighter
object, f_d = 5 N, and gravity 0.01, 0.3 and 1 m/s². The number functions take the runs'
outputs as arguments so that tests/test_gravity.py recomputes them from its own runs.
"""
from __future__ import annotations

import json
import shutil

from tripfinger.studies import gravity
from tripfinger.config.params import table1

from docsgen.markers import DocsError
from docsgen import tolerance as tol
from tripfinger.run.certificate import DRIFT_FACTOR

COMMAND = ("tripfinger.studies.gravity.run_gravity(WORK/spin) (the gravity run of tripfinger spin); "
           "tripfinger.studies.gravity.gravity_run with object.m = 0.005, control.f_d = 5, and "
           "gravity (0, 0, -g) for g = 0.01, 0.3, 1 m/s²")


# How far a re-run may move each number (tests/test_gravity.py reads it from gravity.json). The
# runs are deterministic; another platform may differ by rounding, which the integrator keeps
# at its local error (rtol 1e-8, atol 1e-10) and the certificate lets grow to DRIFT_FACTOR =
# 100 times that: 1e-6 relative on any sample, energy or time of an event.
_REL = DRIFT_FACTOR * 1e-8
TOLERANCE = tol.Tolerances(
    default=tol.close(_REL, "rounding grown to DRIFT_FACTOR × the local error: 100·rtol"),
    overrides={
        "*residual*": tol.decade("a certificate residual (accumulated rounding): its size "
                                 "reproduces, not its digits", floor=1e-15, bound=1e-6),
        "*sag* *sink*": tol.close(_REL, "a difference of two object positions (|x| < 0.1 m): "
                                  "1e-6 of 0.1 m = 1e-4 mm", abs=1e3 * _REL * 0.1),
    },
    integers=tol.close(_REL, "100·rtol (exact in practice)"))
LIGHT_OBJECT_M = 0.005          # kg, ten times lighter than Table I's object
STRONG_F_D = 5.0                # N, five times Table I's f_d
SMALL_G = (0.01, 0.3, 1.0)      # m/s²


def summary_numbers(s: dict) -> dict:
    """The numbers of gravity.json (GravityRun.summary()) the docs show."""
    c = s["certificate"]
    ev = s["event"] or {}
    dx, dy, dz = (1e3 * v for v in s["sag_end"])
    return {
        "outcome": "holds" if s["holds"] else "does not hold",
        "status": s["status"],
        "lost_finger": ev.get("finger", "—"),
        "t_end": s["t_end"],
        "sag_x_mm": dx, "sag_y_mm": dy, "sag_z_mm": s["sag_z_end_mm"],
        "sag_z_mm_005": s["sag_z_mm_at"]["0.05"],
        "sag_z_mm_01": s["sag_z_mm_at"]["0.1"],
        "free_fall_mm": s["free_fall_mm"],
        # Δz = ½ a t² against ½ g t²: the mean downward acceleration in units of g
        "sag_over_free_fall": -s["sag_z_end_mm"] / s["free_fall_mm"],
        "V_g_start": s["V_g_start"], "V_g_end": s["V_g_end"],
        "E_start": s["E_start"], "E_end": s["E_end"],
        "dissipated": s["dissipated_end"],
        "balance_residual": c["balance_residual"],
        "balance_tolerance": c["balance_tolerance"],
        "max_constraint_residual": c["max_constraint_residual"],
    }


def variant_runs() -> dict[str, gravity.GravityRun]:
    base = table1()
    runs = {"light": gravity.gravity_run(params=base.with_values(**{"object.m": LIGHT_OBJECT_M})),
            "fd5": gravity.gravity_run(params=base.with_values(**{"control.f_d": STRONG_F_D}))}
    for g in SMALL_G:
        runs[f"g{g:g}".replace(".", "")] = gravity.gravity_run(gravity=(0.0, 0.0, -g))
    return runs


def _end(name: str, g: gravity.GravityRun, want_hold: bool) -> None:
    """The prose says which variants hold for 10 s and which end early: refuse otherwise."""
    if g.holds != want_hold:
        raise DocsError(f"gravity variant {name}: {g.with_g.status} at t = {g.t[-1]:.4g} s; "
                        f"docs/README-spin.md says it {'holds' if want_hold else 'ends early'}")


def variant_numbers(runs: dict[str, gravity.GravityRun]) -> dict:
    out = {}
    for name in ("light", "fd5", "g1"):
        g = runs[name]
        _end(name, g, False)
        out[f"{name}_finger"] = g.with_g.event["finger"]
        out[f"{name}_status"] = g.with_g.status
        out[f"{name}_t"] = float(g.with_g.t[-1])
    for name in ("g001", "g03"):
        g = runs[name]
        _end(name, g, True)
        out[f"{name}_sink_mm"] = -1e3 * float(g.displacement[-1, 2])
    out["g001_speed"] = float(runs["g001"].with_g.speed[-1])
    return out


def produce(out) -> None:
    work = out.work / "spin"
    gravity.run_gravity(work)
    shutil.copyfile(work / "spin_gravity.png", out.figure("spin_gravity.png"))
    s = json.loads((work / "gravity.json").read_text())
    out.update(summary_numbers(s))
    out.update(variant_numbers(variant_runs()))
