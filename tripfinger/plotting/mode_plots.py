"""The contact-mode timeline of a Coulomb run (docs/model.md §15): each finger's mode over
time (stick, slip, separated, from the located transitions) and its slip speed."""
from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..run.modes import MODE_NAMES
from ..run.result import Result

STEM = "contact_modes"
MODE_COLORS = {"stick": "#4c9a2a", "slip": "#e0a800", "separated": "#c0392b"}


def intervals(res: Result, finger: str) -> list[tuple[float, float, str]]:
    """(start, end, mode) of one finger from t = 0 to the last sample, by the transitions."""
    t_end = float(res.t[-1]) if len(res.t) else 0.0
    out, mode, since = [], MODE_NAMES[0], 0.0
    for tr in res.contact["transitions"]:
        if tr["finger"] != finger:
            continue
        if tr["t"] > since:
            out.append((since, tr["t"], mode))
        mode, since = tr["to"], tr["t"]
    out.append((since, t_end, mode))
    return out


def contact_modes(res: Result) -> Figure | None:
    """Mode bars per finger above the slip speeds |u_j| (log axis); None for a rolling run."""
    if res.contact is None or not len(res.t):
        return None
    fingers = res.model.fingers
    fig = Figure(figsize=(11, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    for k, f in enumerate(fingers):
        for a, b, mode in intervals(res, f):
            ax1.broken_barh([(a, max(b - a, 0.0))], (k - 0.4, 0.8), color=MODE_COLORS[mode])
    ax1.set_yticks(range(len(fingers)), fingers, fontsize=8)
    ax1.set_title("contact modes (located transitions)", fontsize=9)
    for mode, color in MODE_COLORS.items():
        ax1.plot([], [], color=color, lw=6, label=mode)
    ax1.legend(fontsize=7, ncols=3, loc="upper right")
    for f in fingers:
        s = np.asarray(res.output(f"slip_speed_{f}"), dtype=float)
        ax2.plot(res.t, np.where(s > 0, s, np.nan), lw=1, label=f)
    ax2.set_yscale("log")
    ax2.set_ylabel("|u_j| [m/s]", fontsize=8)
    ax2.set_xlabel("t [s]", fontsize=8)
    ax2.set_title("slip speed at the contact centre", fontsize=9)
    ax2.legend(fontsize=7)
    return fig
