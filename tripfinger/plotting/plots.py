"""The paper's Figs. 6 and 7, the energy certificate (45) and the contact forces.

Each function takes a `Result` (fresh, or loaded by `results.load`) and returns a
matplotlib Figure built without pyplot (Agg canvas), so importing this module never changes
the user's backend. `write_all` writes them in the format and resolution of a
`figures.FigureOutput`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from . import mode_plots
from .figures import FigureOutput, finger_colors, legend_outside
from ..run.result import Result

LINESTYLES = ("-", "--", ":", "-.")
# one style per joint (up to the thumb's five) or per constraint row, the colour per finger
COMPONENT_STYLES = ({"ls": "-"}, {"ls": "--"}, {"ls": ":"}, {"ls": "-."},
                    {"ls": "-", "lw": 2.5, "alpha": 0.5})
STEMS = {"fig6": "fig6_delta_D", "fig7": "fig7_velocity", "energy": "energy",
         "forces": "contact_forces"}


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _positive(a: np.ndarray) -> np.ndarray:
    """Values for a log axis: non-positive entries masked (NaN), not clipped."""
    a = np.abs(np.asarray(a, dtype=float))
    return np.where(a > 0, a, np.nan)


def _columns(a: np.ndarray) -> np.ndarray:
    return a[:, None] if a.ndim == 1 else a


def _panel(ax: Axes, t: np.ndarray, series: list[tuple], title: str, ylabel: str,
           log: bool = False, legend: bool = True) -> None:
    """Plot each (label, array[, matplotlib line style dict]) of `series`; without a style,
    one line style per block and matplotlib's colour cycle. The legend (if `legend`) goes
    below the axes, off the data."""
    multi = any(_columns(s[1]).shape[1] > 1 for s in series)
    for j, (label, a, *given) in enumerate(series):
        a = _columns(a)
        ls = LINESTYLES[j % len(LINESTYLES)] if multi else "-"  # one style per block
        for i in range(a.shape[1]):
            lab = label if a.shape[1] == 1 else f"{label}[{i + 1}]"
            style = {"lw": 1, **(given[0] if given else {"ls": ls})}
            ax.plot(t, _positive(a[:, i]) if log else a[:, i], label=lab, **style)
    if log:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_xlabel("t [s]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, alpha=0.3)
    if legend:
        legend_outside(ax, fontsize=6)


def _style(colors: dict[str, str], finger: str, k: int) -> dict:
    """A finger's colour, and the line style of its k-th component (joint or row)."""
    return {"color": colors[finger], **COMPONENT_STYLES[k % len(COMPONENT_STYLES)]}


def delta_D(res: Result) -> Figure | None:
    """Fig. 6: the components of ΔD∞ (42), (51) against time — Δf_j, Δλ_j and ΔN_j — on a
    linear axis (top) and as magnitudes on a log axis (bottom). None for two fingers (ΔD∞
    is defined for the triple-finger controller only). Colour: the finger; line style: the
    joint (ΔN) or the constraint row (Δλ)."""
    model = res.model
    if "Delta_f_" + model.fingers[0] not in model.outputs:
        return None
    t = res.t
    colors = finger_colors(model)
    groups = [
        ("Δf_j [N]", [(f"Δf {f}", res.output(f"Delta_f_{f}"), _style(colors, f, 0))
                      for f in model.fingers]),
        ("Δλ [N]", [(f"Δλ_{c.split('_')[0]} {f}", res.output(f"Delta_lambda_{c}"), _style(colors, f, k))
                    for f in model.fingers
                    for k, c in enumerate(c for c in model.manifest["constraints"]
                                          if c.endswith("_" + f))]),
        ("ΔN_j [m]", [(f"ΔN {f} joint {k + 1}", _columns(res.output(f"Delta_N_{f}"))[:, k],
                       _style(colors, f, k)) for f in model.fingers
                      for k in range(_columns(res.output(f"Delta_N_{f}")).shape[1])]),
    ]
    fig = _figure(12, 8.5)
    axes = fig.subplots(2, 3)
    for col, (ylabel, series) in enumerate(groups):   # one legend per column, under both
        _panel(axes[0, col], t, series, f"{ylabel.split()[0]} (Fig. 6)", ylabel, legend=False)
        _panel(axes[1, col], t, series, f"|{ylabel.split()[0]}|, log axis", ylabel, log=True)
    fig.suptitle("ΔD∞: contact force minus the controller's virtual spring, per component",
                 fontsize=10)
    return fig


def velocities(res: Result) -> Figure:
    """Fig. 7: every velocity — each finger's q̇_j, the object's ẋ and w (object frame) — and,
    on a log axis, |v| of v = (q̇, ẋ, w) beside its parts in one unit each: |q̇| and |w| in
    rad/s, |ẋ| in m/s (|v| itself is one norm over both units: the `speed` output)."""
    model = res.model
    t = res.t
    panels = [(f"q̇_{f} [rad/s]", [(f"q̇_{f}", res.state(f"{f}.qd"))]) for f in model.fingers]
    panels += [("ẋ [m/s]", [("ẋ", res.state("object.xd"))]),
               ("w [rad/s] (object frame)", [("w", res.state("object.w"))])]
    rows = -(-(len(panels) + 1) // 3)  # one panel per finger, ẋ, w and |v|: 2 rows for 3 fingers
    fig = _figure(12, 3.9 * rows)
    axes = fig.subplots(rows, 3).ravel()
    for ax, (ylabel, series) in zip(axes, panels):
        _panel(ax, t, series, ylabel.split(" [")[0], ylabel)
    qd = np.hstack([_columns(res.state(f"{f}.qd")) for f in model.fingers])
    parts = [("|v| (rad/s and m/s in one norm)", res.output("speed"), {"color": "k", "lw": 1.6}),
             ("|q̇| [rad/s]", np.linalg.norm(qd, axis=1), {"ls": "--"}),
             ("|ẋ| [m/s]", np.linalg.norm(res.state("object.xd"), axis=1), {"ls": ":"}),
             ("|w| [rad/s]", np.linalg.norm(res.state("object.w"), axis=1), {"ls": "-."})]
    _panel(axes[len(panels)], t, parts, "|v| and its parts, log axis (Fig. 7)",
           "rad/s (|q̇|, |w|); m/s (|ẋ|)", log=True)
    for ax in axes[len(panels) + 1:]:
        ax.set_visible(False)
    fig.suptitle("Fig. 7: transient responses of the velocities", fontsize=10)
    return fig


def energy(res: Result) -> Figure:
    """The certificate (45): E(t) beside E(0) − ∫₀ᵗ dissipation (left), and their relative
    difference, the balance residual, on a log axis with the run's tolerance (right)."""
    t = res.t
    E = res.output("E")
    diss = res.state("dissipated")[:, 0]
    E0 = float(E[0])
    fig = _figure(11, 4.6)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(t, E, lw=2, label="E(t)")
    ax1.plot(t, E0 - diss, lw=1, ls="--", label="E(0) − ∫ dissipation")
    ax1.set_title("energy E = K + P + φ + V_N (45)", fontsize=9)
    ax1.set_xlabel("t [s]", fontsize=8)
    ax1.set_ylabel("E [J]", fontsize=8)
    legend_outside(ax1)
    ax1.grid(True, alpha=0.3)
    scale = abs(E0) if E0 != 0 else 1.0
    ax2.plot(t, _positive((E - E0 + diss) / scale), lw=1, label="|E − E(0) + ∫diss| / E(0)")
    tol = _certificate_value(res, "balance_tolerance")
    if tol is not None:
        ax2.axhline(tol, color="r", lw=1, ls=":", label=f"tolerance {tol:.2g}")
    ax2.set_yscale("log")
    ax2.set_title("balance residual", fontsize=9)
    ax2.set_xlabel("t [s]", fontsize=8)
    ax2.set_ylabel("relative residual [1]", fontsize=8)
    legend_outside(ax2)
    ax2.grid(True, alpha=0.3)
    for ax in (ax1, ax2):
        ax.tick_params(labelsize=7)
    return fig


def _certificate_value(res: Result, key: str) -> float | None:
    return res.certificate.to_dict().get(key)


def contact_forces(res: Result) -> Figure:
    """Normal forces f_j (21) and rolling-constraint forces λ against time."""
    model = res.model
    t = res.t
    fig = _figure(11, 5)
    ax1, ax2 = fig.subplots(1, 2)
    _panel(ax1, t, [(f"f_{f}", res.output(f"f_{f}")) for f in model.fingers],
           "normal forces f_j (21)", "f [N]")
    _panel(ax2, t, [(f"λ_{c}", res.output(f"lambda_{c}")) for c in model.manifest["constraints"]],
           "rolling-constraint forces λ", "λ [N]")
    return fig


def write_all(res: Result, folder: str | Path, output: FigureOutput | None = None) -> list[Path]:
    """Every plot of a run into `folder` (PNG at 150 dpi unless `output` says otherwise);
    returns the paths written."""
    folder = Path(folder)
    output = output or FigureOutput()
    out = []
    for key, make in (("fig6", delta_D), ("fig7", velocities), ("energy", energy),
                      ("forces", contact_forces)):
        fig = make(res)
        if fig is not None:
            out.append(output.save(fig, folder / output.name(STEMS[key])))
    fig = mode_plots.contact_modes(res)   # Coulomb runs only (docs/model.md §15)
    if fig is not None:
        out.append(output.save(fig, folder / output.name(mode_plots.STEM)))
    return out
