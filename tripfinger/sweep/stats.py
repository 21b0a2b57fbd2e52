"""The statistics of a finished sweep: counts per class, paired comparisons, the summary text."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..config.paramtypes import CHECK_KINDS
from .runs import crossing_column
from .spec import SUMMARY, Sweep, TABLE


# ---------------------------------------------------------------------------------------------
# Summary and maps

def _paired(df: Any, axes: list[str]) -> dict[str, int] | None:
    """Points run with both two and three fingers: where each converges."""
    others = [a for a in axes if a != "fingers"]
    if set(df["fingers"].unique()) != {2, 3}:
        return None
    conv = df.assign(ok=df["class"] == "converged")
    if others:
        piv = conv.pivot_table(index=others, columns="fingers", values="ok", aggfunc="first")
    else:
        piv = conv.set_index("fingers")[["ok"]].T
    piv = piv.dropna()
    two, three = piv[2].astype(bool), piv[3].astype(bool)
    return {"points": int(len(piv)), "three_only": int((three & ~two).sum()),
            "two_only": int((two & ~three).sum()), "both": int((two & three).sum()),
            "neither": int((~two & ~three).sum())}


def summarise(df: Any, sw: Sweep) -> dict[str, Any]:
    axes = [a.name for a in sw.axes]
    by: dict[str, Any] = {}
    for f, g in df.groupby("fingers"):
        counts = {c: int(n) for c, n in g["class"].value_counts().items()}
        st = g["settling_time"].dropna()
        conv = g[g["class"] == "converged"]
        spread = None if conv.empty else {  # where the converged runs came to rest
            "x_mm": [round(1e3 * float(np.ptp(conv[f"x_final_{c}"])), 4) for c in "XYZ"],
            "rotvec_rad": [round(float(np.ptp(conv[f"rotvec_final_{c}"])), 5) for c in "XYZ"]}
        by[str(f)] = {"runs": int(len(g)), "classes": counts, "final_pose_range": spread,
                      "converged_fraction": round(counts.get("converged", 0) / len(g), 4),
                      "settling_time_s": None if st.empty else {
                          "median": float(st.median()), "min": float(st.min()),
                          "max": float(st.max())}}
    events = df[df["event_finger"].notna()].groupby(["fingers", "class", "event_finger"]).size()
    crossings = {c: int(df[c].notna().sum()) for c in
                 (crossing_column(k, f) for k in CHECK_KINDS for f in sw.fingers)
                 if c in df and df[c].notna().any()}
    return {"sweep": sw.name, "runs": sw.n, "design": sw.design, "axes": axes,
            "t_end": sw.t_end, "threshold": sw.threshold, "by_fingers": by,
            "events": {f"{k[0]} fingers, {k[1]}, {k[2]}": int(v) for k, v in events.items()},
            "paired": _paired(df, axes), "notes": sw.notes,
            "check_crossings": crossings}   # runs that crossed a check in warn mode, by column


def summary_text(s: dict, out: Path) -> str:
    lines = [f"sweep {s['sweep']!r}: {s['runs']} runs ({s['design']}), t_end {s['t_end']:g} s, "
             f"|v| threshold {s['threshold']:g}; {s.get('wall_time_s', 0):.1f} s"
             + (f" ({s['resumed_runs']} runs resumed from part files)"
                if s.get("resumed_runs") else "")]
    for f, b in s["by_fingers"].items():
        cl = ", ".join(f"{c} {n}" for c, n in sorted(b["classes"].items(), key=lambda x: -x[1]))
        st = b["settling_time_s"]
        lines.append(f"  {f} fingers: {b['runs']} runs, converged {100 * b['converged_fraction']:.1f}%"
                     f" ({cl})" + (f"; settling median {st['median']:.2f} s" if st else ""))
        sp = b.get("final_pose_range")
        if sp:
            lines.append("    converged runs rest within a range of "
                         + " x ".join(f"{v:.3g}" for v in sp["x_mm"]) + " mm (centre), "
                         + " x ".join(f"{v:.3g}" for v in sp["rotvec_rad"]) + " rad (rotation "
                         "vector)")
    p = s.get("paired")
    if p:
        lines.append(f"  paired points ({p['points']}): three converge and two do not "
                     f"{p['three_only']}, two and not three {p['two_only']}, both {p['both']}, "
                     f"neither {p['neither']}")
    cr = s.get("check_crossings")
    if cr:
        lines.append("  output checks crossed (docs/model.md §12; first times in these columns): "
                     + ", ".join(f"{c} in {n} runs" for c, n in cr.items()))
    lines += [f"  note: {n}" for n in s.get("notes", [])]
    lines.append(f"  wrote {out / TABLE}, {out / SUMMARY}"
                 + "".join(f", {out / m}" for m in s.get("maps", [])))
    return "\n".join(lines)
