"""Table I under gravity: does the blind grasp hold the object against its weight?

Runs Table I with gravity (0, 0, −9.81) m/s² (acting on the fingers' links and on the object)
and without, compares the object's position (its sag), and checks the energy certificate with
gravity's potential V_g included (docs/README-spin.md, "Gravity"). `run_gravity` writes
gravity.json, gravity.md and spin_gravity.png; `tripfinger spin` (tripfinger/studies/spin.py) runs it
into its folder.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..plotting.figures import FigureOutput, legend_outside
from ..config.params import Params, table1
from ..storage.results import check_out_files
from ..run.result import Result
from ..run.simulate import simulate

GRAVITY = (0.0, 0.0, -9.81)
GRAVITY_T = 10.0

GRAVITY_FILES = ("gravity.json", "gravity.md", "spin_gravity.png")


def gravity_files(figures: FigureOutput) -> tuple[str, ...]:
    return GRAVITY_FILES[:2] + (figures.name("spin_gravity"),)


@dataclass
class GravityRun:
    """Table I with gravity vs without: outcome, sag of the object, certificate."""

    with_g: Result = field(repr=False)
    without_g: Result = field(repr=False)

    @property
    def holds(self) -> bool:
        return self.with_g.status == "success"

    @property
    def n(self) -> int:
        return min(len(self.with_g.t), len(self.without_g.t))

    @property
    def t(self) -> np.ndarray:
        return self.with_g.t[:self.n]

    @property
    def displacement(self) -> np.ndarray:
        """object.x(with g) − object.x(without g) at the same times [m] (samples × 3)."""
        n = self.n
        return self.with_g.state("object.x")[:n] - self.without_g.state("object.x")[:n]

    def sag_at(self, t: float) -> np.ndarray:
        i = int(np.searchsorted(self.t, t - 1e-12))
        return self.displacement[min(i, self.n - 1)]

    def energy_parts(self) -> np.ndarray:
        """E − (K + P + V_g + φ + V_N) per sample: zero if E includes gravity's potential."""
        r = self.with_g
        return r.output("E") - sum(r.output(k) for k in ("K", "P", "V_g", "phi", "V_N"))

    def summary(self) -> dict[str, Any]:
        r = self.with_g
        d = self.displacement
        c = r.certificate.to_dict()
        return {
            "gravity": list(r.params.block("model.gravity")),
            "status": r.status,
            "message": r.message,
            "holds": self.holds,
            "t_end": float(r.t[-1]),
            "event": r.event,
            "sag_end": d[-1].tolist(),
            "sag_z_end_mm": float(1e3 * d[-1, 2]),
            "max_sag_mm": float(1e3 * np.linalg.norm(d, axis=1).max()),
            "sag_z_mm_at": {f"{tt:g}": float(1e3 * self.sag_at(tt)[2])
                            for tt in (0.05, 0.1) if tt <= r.t[-1]},
            "free_fall_mm": float(1e3 * 0.5 * np.linalg.norm(r.params.block("model.gravity")) * r.t[-1] ** 2),
            "V_g_start": float(r.output("V_g")[0]),
            "V_g_end": float(r.output("V_g")[-1]),
            "E_start": float(r.output("E")[0]),
            "E_end": float(r.output("E")[-1]),
            "dissipated_end": float(r.state("dissipated")[-1, 0]),
            "max_energy_parts_residual": float(np.abs(self.energy_parts()).max()),
            "certificate": c,
            "reference_status": self.without_g.status,
        }


def gravity_run(gravity: tuple[float, float, float] = GRAVITY,
                t_end: float = GRAVITY_T, params: Params | None = None) -> GravityRun:
    """`params` (Table I by default) with and without `gravity` for t_end seconds."""
    base = table1() if params is None else params
    with_g = simulate(base.with_values(**{"model.gravity": list(gravity)}), t_end=t_end)
    t_ref = float(with_g.t[-1]) if len(with_g.t) else t_end
    without_g = simulate(base, t_end=max(t_ref, base.integrator.dt_out))
    return GravityRun(with_g=with_g, without_g=without_g)


def plot_gravity(g: GravityRun, path: Path, figures: FigureOutput | None = None) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax_x, ax_e = fig.subplots(1, 2)
    d = 1e3 * g.displacement
    for i, lab in enumerate("xyz"):
        ax_x.plot(g.t, d[:, i], label=f"Δ{lab}")
    ax_x.set(xlabel="t [s]", ylabel="object.x(g) − object.x(0) [mm]",
             title=f"Table I under gravity: {g.with_g.status} at t = {g.t[-1]:.3g} s")
    ax_x.grid(True, alpha=0.3)
    legend_outside(ax_x)
    r = g.with_g
    for k in ("E", "V_g", "K", "phi"):
        ax_e.plot(r.t, r.output(k), label=k)
    ax_e.plot(r.t, r.output("E") + r.state("dissipated")[:, 0], "k:", label="E + ∫dissipation")
    ax_e.set(xlabel="t [s]", ylabel="J", title="certificate (45) with gravity's potential")
    ax_e.grid(True, alpha=0.3)
    legend_outside(ax_e)
    (figures or FigureOutput()).save(fig, path)


def gravity_markdown(s: dict[str, Any]) -> str:
    c = s["certificate"]
    ev = s["event"] or {}
    lines = [
        f"# Table I under gravity {tuple(s['gravity'])} m/s²\n",
        f"- outcome: **{'holds' if s['holds'] else 'does not hold'}** — {s['message']}",
        f"- object sag vs the gravity-free run at t = {s['t_end']:.4g} s: "
        f"Δx = ({', '.join(f'{1e3 * v:.3g}' for v in s['sag_end'])}) mm "
        f"(free fall over that time: {s['free_fall_mm']:.3g} mm)",
    ]
    lines += [f"- Δz at t = {k} s: {v:.3g} mm" for k, v in s["sag_z_mm_at"].items()]
    if ev:
        lines.append(f"- event: {ev.get('finger')}, {ev.get('quantity')}, t = {ev.get('t'):.6g} s")
    lines += [
        f"- V_g: {s['V_g_start']:.5g} J → {s['V_g_end']:.5g} J; E: {s['E_start']:.5g} J → "
        f"{s['E_end']:.5g} J; ∫dissipation = {s['dissipated_end']:.5g} J",
        f"- max |E − (K + P + V_g + φ + V_N)| = {s['max_energy_parts_residual']:.3g} J",
        f"- certificate: passed = {c['passed']}, balance residual {c['balance_residual']:.3g} "
        f"(tolerance {c['balance_tolerance']:.3g}), energy increase "
        f"{c['max_energy_increase']:.3g}, max |A v| {c['max_constraint_residual']:.3g} m/s "
        f"(tolerance {c['drift_tolerance']:.3g})",
    ]
    return "\n".join(lines) + "\n"


def run_gravity(out_dir: str | Path, *, overwrite: bool = False,
                figures: FigureOutput | None = None) -> dict[str, Any]:
    """Table I with gravity (0, 0, −9.81) m/s²; writes gravity.json, gravity.md and a plot."""
    out_dir = Path(out_dir)
    figures = figures or FigureOutput()
    names = gravity_files(figures)
    check_out_files(out_dir, names, overwrite)
    g = gravity_run()
    s = g.summary()
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "gravity.json").write_text(json.dumps(s, indent=2) + "\n")
    (out_dir / "gravity.md").write_text(gravity_markdown(s))
    plot_gravity(g, out_dir / names[2], figures)
    return s
