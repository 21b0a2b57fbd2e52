"""Table I against friction (docs/README-friction.md): the Coulomb contact model of
docs/model.md §15 at μ = μ_s = μ_k from 0.2 to 2, beside the rolling run (μ = ∞).

For each μ: the run's status, whether and when it settles (|v| < 1e-3 for good, the sweep's
rule), the time each finger slips, the distance it slides (∫|u_j| dt, trapezoid on the output
grid) and the friction work, the final normal forces; the first 10 ms of μ = 0.5 and 1 in
detail; the smallest μ of the list at which the grasp settles. Figures: the mode timeline of
μ = 0.5, and slip time against μ. The number functions take the runs as arguments so that a
test can recompute them.
"""
from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tripfinger.plotting.mode_plots import contact_modes
from tripfinger.config.params import table1
from tripfinger.run.settling import settling_time
from tripfinger.run.simulate import simulate
from docsgen import tolerance as tol
from docsgen.tables import Table, grid

COMMAND = ("tripfinger simulate --set contact.model=coulomb --set contact.mu_static=MU "
           "--t-end 10 for MU = 0.2, 0.3, 0.5, 1, 2, and the rolling run")


# How far a re-run may move each number (tests/test_coulomb.py reads it from friction.json):
# the same code and tolerances give the same run; rounding across machines 1e-6, far below
# the digits the docs print.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "rounding across machines at rtol 1e-8: 100·rtol"),
    overrides={
        "*residual*": tol.decade("a certificate residual (accumulated rounding): its size "
                                 "reproduces, not its digits", floor=1e-15, bound=1e-6),
    })
MUS = (0.2, 0.3, 0.5, 1.0, 2.0)
T_END = 10.0
SETTLED = 1e-3          # |v| threshold of "settled" (docs/model.md §9)
EARLY = 0.01            # s: the first milliseconds the docs describe
FINGERS = ("index", "middle", "thumb")


def key(mu: float) -> str:
    return f"mu{mu:g}".replace(".", "")


def runs() -> dict[str, object]:
    base = table1()
    out = {"rolling": simulate(base, T_END)}
    for mu in MUS:
        out[key(mu)] = simulate(base.with_values(**{"contact.model": "coulomb",
                                                    "contact.mu_static": mu}), T_END)
    return out


def slid(res, finger: str, t_max: float = np.inf) -> float:
    """∫ |u_j| dt up to t_max [m] (trapezoid on the output samples)."""
    keep = res.t <= t_max
    return float(np.trapezoid(res.output(f"slip_speed_{finger}")[keep], res.t[keep]))


def numbers(rs: dict) -> dict:
    out: dict = {}
    settles = []
    for name, res in rs.items():
        ts = settling_time(res.t, res.speed, SETTLED)
        out[f"{name}_status"] = str(res.status) + (
            f" ({res.event['finger']}, {res.t[-1]:.3g} s)" if res.event else "")
        out[f"{name}_certificate"] = "passed" if res.certificate.passed else "failed"
        out[f"{name}_settled"] = "yes" if ts is not None and res.ok else "no"
        out[f"{name}_settling_s"] = f"{ts:.2f} s" if ts is not None and res.ok else "—"
        for f in FINGERS:
            out[f"{name}_f_{f}"] = float(res.output(f"f_{f}")[-1])
        if name == "rolling":
            continue
        if ts is not None and res.ok:
            settles.append(next(mu for mu in MUS if key(mu) == name))
        c = res.contact
        out[f"{name}_transitions"] = len(c["transitions"])
        for f in FINGERS:
            out[f"{name}_slip_ms_{f}"] = 1e3 * c["mode_time"][f]["slip"]
            out[f"{name}_slid_um_{f}"] = 1e6 * slid(res, f)
            out[f"{name}_early_slid_um_{f}"] = 1e6 * slid(res, f, EARLY)
        out[f"{name}_friction_work_uJ"] = 1e6 * float(res.state("friction_work")[-1].sum())
        out[f"{name}_balance_residual"] = res.certificate.balance_residual
    out["smallest_settling_mu"] = f"{min(settles):g}" if settles else "none of the list"
    return out


def slip_figure(rs: dict) -> Figure:
    fig = Figure(figsize=(7, 3.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for f in FINGERS:
        ax.plot(MUS, [1e3 * rs[key(mu)].contact["mode_time"][f]["slip"] for mu in MUS], "o-",
                label=f)
    ax.set_xscale("log")
    ax.set_xlabel("μ = μ_s = μ_k")
    ax.set_ylabel("time slipping [ms]")
    ax.set_title(f"Table I, {T_END:g} s: time each finger slips", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def produce(out) -> None:
    rs = runs()
    out.update(numbers(rs))
    contact_modes(rs[key(0.5)]).savefig(out.figure("friction_modes_mu05.png"), dpi=110)
    slip_figure(rs).savefig(out.figure("friction_slip_time.png"), dpi=110)


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "outcomes": Table(
        ["μ", "status", "settles (\\|v\\| < 10⁻³)", "settling time", "transitions",
         "friction work [µJ]", "certificate, balance residual"],
        grid(["{%_status:s}",
              "{%_settled:s}",
              "{%_settling_s:s}",
              "{%_transitions:d}",
              "{%_friction_work_uJ:.3g}",
              "{%_certificate:s}, {%_balance_residual:.2g}"],
             [("0.2", "mu02"),
              ("0.3", "mu03"),
              ("0.5", "mu05"),
              ("1", "mu1"),
              ("2", "mu2")])
        + [["∞ (rolling)",
              "{rolling_status:s}",
              "{rolling_settled:s}",
              "{rolling_settling_s:s}",
              "—",
              "—",
              "{rolling_certificate:s}"]]),
    "slips": Table(
        ["μ", "slips [ms]: index", "middle", "thumb", "slides [µm]: index", "middle", "thumb"],
        grid(["{%_slip_ms_index:.3g}",
              "{%_slip_ms_middle:.3g}",
              "{%_slip_ms_thumb:.3g}",
              "{%_slid_um_index:.3g}",
              "{%_slid_um_middle:.3g}",
              "{%_slid_um_thumb:.3g}"],
             [("0.2", "mu02"),
              ("0.3", "mu03"),
              ("0.5", "mu05"),
              ("1", "mu1"),
              ("2", "mu2")])),
    "early_slides": Table(
        ["μ", "first 10 ms, slides [µm]: index", "middle", "thumb"],
        grid(["{%_index:.3g}",
              "{%_middle:.3g}",
              "{%_thumb:.3g}"],
             [("0.2", "mu02_early_slid_um"),
              ("0.3", "mu03_early_slid_um"),
              ("0.5", "mu05_early_slid_um"),
              ("1", "mu1_early_slid_um"),
              ("2", "mu2_early_slid_um")])),
    "final_forces": Table(
        ["μ", "final f [N]: index", "middle", "thumb"],
        grid(["{%_index:.3g}",
              "{%_middle:.3g}",
              "{%_thumb:.3g}"],
             [("0.2", "mu02_f"),
              ("0.3", "mu03_f"),
              ("0.5", "mu05_f"),
              ("1", "mu1_f"),
              ("2", "mu2_f"),
              ("∞ (rolling)", "rolling_f")])),
}
