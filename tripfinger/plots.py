"""The paper's Figs. 6 and 7, the energy certificate (45) and the contact forces, as PNGs.

Each function takes a `simulate.Result` (fresh, or loaded by `results.load`) and returns a
matplotlib Figure built without pyplot (Agg canvas), so importing this module never changes the user's backend.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .resultdir import atomic_write
from .simulate import Result

DPI = 80
LINESTYLES = ("-", "--", ":", "-.")
FILES = {"fig6": "fig6_delta_D.png", "fig7": "fig7_velocity.png", "energy": "energy.png",
         "forces": "contact_forces.png"}


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _positive(a: np.ndarray) -> np.ndarray:
    """Values for a log axis: non-positive entries masked (NaN), not clipped."""
    a = np.abs(np.asarray(a, dtype=float))
    return np.where(a > 0, a, np.nan)


def _columns(a: np.ndarray) -> np.ndarray:
    return a[:, None] if a.ndim == 1 else a


def _panel(ax: Axes, t: np.ndarray, series: list[tuple[str, np.ndarray]], title: str, ylabel: str,
           log: bool = False) -> None:
    multi = any(_columns(a).shape[1] > 1 for _, a in series)
    for j, (label, a) in enumerate(series):
        a = _columns(a)
        ls = LINESTYLES[j % len(LINESTYLES)] if multi else "-"  # one style per block
        for i in range(a.shape[1]):
            lab = label if a.shape[1] == 1 else f"{label}[{i + 1}]"
            ax.plot(t, _positive(a[:, i]) if log else a[:, i], lw=1, ls=ls, label=lab)
    if log:
        ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_xlabel("t [s]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, alpha=0.3)
    n = sum(_columns(a).shape[1] for _, a in series)
    ax.legend(fontsize=6, ncol=2 if n > 6 else 1, loc="best")


def delta_D(res: Result) -> Figure | None:
    """Fig. 6: the components of ΔD∞ (42), (51) against time — Δf_j, Δλ_j and ΔN_j — on a
    linear axis (top) and as magnitudes on a log axis (bottom). None for two fingers (ΔD∞
    is defined for the triple-finger controller only)."""
    model = res.model
    if "Delta_f_" + model.fingers[0] not in model.outputs:
        return None
    t = res.t
    groups = [
        ("Δf_j [N]", [(f"Δf_{f}", res.output(f"Delta_f_{f}")) for f in model.fingers]),
        ("Δλ [N]", [(f"Δλ_{c}", res.output(f"Delta_lambda_{c}"))
                    for c in model.manifest["constraints"]]),
        ("ΔN_j [N m]", [(f"ΔN_{f}", res.output(f"Delta_N_{f}")) for f in model.fingers]),
    ]
    fig = _figure(12, 6.5)
    axes = fig.subplots(2, 3)
    for col, (ylabel, series) in enumerate(groups):
        _panel(axes[0, col], t, series, f"{ylabel.split()[0]} (Fig. 6)", ylabel)
        _panel(axes[1, col], t, series, f"|{ylabel.split()[0]}|, log axis", ylabel, log=True)
    fig.suptitle("ΔD∞: contact force minus the controller's virtual spring, per component",
                 fontsize=10)
    return fig


def velocities(res: Result) -> Figure:
    """Fig. 7: every velocity — each finger's q̇_j, the object's ẋ and w (object frame) — and
    |v| of v = (q̇, ẋ, w) on a log axis."""
    model = res.model
    t = res.t
    panels = [(f"q̇_{f} [rad/s]", [(f"q̇_{f}", res.state(f"{f}.qd"))]) for f in model.fingers]
    panels += [("ẋ [m/s]", [("ẋ", res.state("object.xd"))]),
               ("w [rad/s] (object frame)", [("w", res.state("object.w"))])]
    fig = _figure(12, 6.5)
    axes = fig.subplots(2, 3).ravel()
    for ax, (ylabel, series) in zip(axes, panels):
        _panel(ax, t, series, ylabel.split(" [")[0], ylabel)
    _panel(axes[len(panels)], t, [("|v|", res.output("speed"))], "|v|, log axis (Fig. 7)",
           "|v| [SI]", log=True)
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
    fig = _figure(11, 4)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(t, E, lw=2, label="E(t)")
    ax1.plot(t, E0 - diss, lw=1, ls="--", label="E(0) − ∫ dissipation")
    ax1.set_title("energy E = K + P + φ + V_N (45)", fontsize=9)
    ax1.set_xlabel("t [s]", fontsize=8)
    ax1.set_ylabel("E [J]", fontsize=8)
    ax1.legend(fontsize=7)
    ax1.grid(True, alpha=0.3)
    scale = abs(E0) if E0 != 0 else 1.0
    ax2.plot(t, _positive((E - E0 + diss) / scale), lw=1, label="|E − E(0) + ∫diss| / E(0)")
    tol = _certificate_value(res, "balance_tolerance")
    if tol is not None:
        ax2.axhline(tol, color="r", lw=1, ls=":", label=f"tolerance {tol:.2g}")
    ax2.set_yscale("log")
    ax2.set_title("balance residual", fontsize=9)
    ax2.set_xlabel("t [s]", fontsize=8)
    ax2.legend(fontsize=7)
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
    fig = _figure(11, 4)
    ax1, ax2 = fig.subplots(1, 2)
    _panel(ax1, t, [(f"f_{f}", res.output(f"f_{f}")) for f in model.fingers],
           "normal forces f_j (21)", "f [N]")
    _panel(ax2, t, [(f"λ_{c}", res.output(f"lambda_{c}")) for c in model.manifest["constraints"]],
           "rolling-constraint forces λ", "λ [N]")
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))


def write_all(res: Result, folder: str | Path) -> list[Path]:
    """Every plot of a run into `folder`; returns the paths written."""
    folder = Path(folder)
    out = []
    for key, make in (("fig6", delta_D), ("fig7", velocities), ("energy", energy),
                      ("forces", contact_forces)):
        fig = make(res)
        if fig is not None:
            out.append(save(fig, folder / FILES[key]))
    return out
