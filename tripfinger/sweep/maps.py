"""Maps of a sweep: the class of every run over two axes (slices over the others)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..plotting.figures import FigureOutput
from ..compiled.model import model_dir, read_manifest
from ..base.units import key_unit
from .design import CLASSES, COLOURS
from .spec import Sweep


def _map_axes(sw: Sweep, df: Any) -> tuple[str | None, str | None]:
    cand = [a.name for a in sw.axes if a.name != "fingers" and a.scalar
            and df[a.name].nunique() > 1]
    mx, my = sw.map_axes
    rest = [c for c in cand if c not in (mx, my)]
    mx = mx or (rest.pop(0) if rest else None)
    my = my or (rest.pop(0) if rest else None)
    return mx, my


def _label(sw: Sweep, name: str, manifest: dict) -> str:
    """An axis label with its unit (from the manifest): "object.xd0[0] [m/s]"."""
    a = next(a for a in sw.axes if a.name == name)
    units = {key_unit(manifest, str(t)) for t in a.targets}
    unit = units.pop() if len(units) == 1 else None
    label = f"{name} [{unit}]" if unit and unit != "1" else name
    return f"{label} (offset from the base)" if a.relative else label


def _edges(v: np.ndarray) -> np.ndarray:
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def write_maps(df: Any, sw: Sweep, out: Path, max_slices: int = 8,
               figures: Any = None) -> list[Path]:
    """Maps (PNG at 150 dpi, or as `figures` says): for each slice (the other axes fixed),
    class and settling time over the two map axes, one column per finger count."""
    figures = figures or FigureOutput()
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    mx, my = _map_axes(sw, df)
    if mx is None:
        return []
    manifest = read_manifest(model_dir(sw.base_data.get("model", {}).get("name", "three_finger")))
    if my is None:
        df = df.assign(_y=0.0)
        my_col = "_y"
    else:
        my_col = my
    others = [a.name for a in sw.axes if a.name not in (mx, my, "fingers")]
    grid = sw.design == "grid"
    slices = list(df.groupby(others, sort=False)) if (grid and others) else [((), df)]
    fingers = sorted(df["fingers"].unique())
    present = [c for c in CLASSES if c in set(df["class"])]
    cmap = ListedColormap([COLOURS[c] for c in CLASSES])
    files = []
    for k, (key, sl) in enumerate(slices[:max_slices]):
        fig = Figure(figsize=(4.2 * len(fingers) + 1.2, 7.4), layout="constrained")
        axs = fig.subplots(2, len(fingers), squeeze=False)
        st_max = float(np.nanmax(df["settling_time"].to_numpy(dtype=float))) \
            if df["settling_time"].notna().any() else 1.0
        for j, f in enumerate(fingers):
            g = sl[sl["fingers"] == f]
            cls_idx = g["class"].map({c: i for i, c in enumerate(CLASSES)}).to_numpy(float)
            st = g["settling_time"].to_numpy(dtype=float)
            for row, (vals, kw) in enumerate(((cls_idx, dict(cmap=cmap, vmin=-0.5,
                                                             vmax=len(CLASSES) - 0.5)),
                                              (st, dict(cmap="viridis", vmin=0, vmax=st_max)))):
                ax = axs[row][j]
                ax.set_facecolor("white" if row == 0 else "#d9d9d9")
                if grid:
                    xs = np.unique(g[mx].to_numpy(float))
                    ys = np.unique(g[my_col].to_numpy(float))
                    Z = np.full((len(ys), len(xs)), np.nan)
                    ix = np.searchsorted(xs, g[mx].to_numpy(float))
                    iy = np.searchsorted(ys, g[my_col].to_numpy(float))
                    Z[iy, ix] = vals
                    im = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(Z), **kw)
                else:
                    ok = ~np.isnan(vals)
                    ax.scatter(g[mx][~ok], g[my_col][~ok], s=16, c="#777777", marker="x")
                    im = ax.scatter(g[mx][ok], g[my_col][ok], c=vals[ok], s=22, **kw)
                ax.set_xlabel(_label(sw, mx, manifest))
                ax.set_ylabel(_label(sw, my, manifest) if my else "")
                n_conv = int((g["class"] == "converged").sum())
                ax.set_title(f"{f} fingers: " + (f"class ({n_conv}/{len(g)} converged)" if row == 0
                                                 else "settling time [s] (grey: not converged)"),
                             fontsize=9)
            if j == len(fingers) - 1:
                fig.colorbar(im, ax=axs[1][j], label="settling time [s]")
        fig.legend(handles=[Patch(color=COLOURS[c], label=c) for c in present],
                   loc="outside lower center", ncol=min(len(present), 6), fontsize=8)
        desc = ", ".join(f"{o} = {v:g}" if isinstance(v, float) else f"{o} = {v}"
                         for o, v in zip(others, key if isinstance(key, tuple) else (key,))) \
            if (grid and others) else ("projection of all samples" if others else "")
        fig.suptitle(f"sweep {sw.name}: |v| < {sw.threshold:g} by t_end = {sw.t_end:g} s"
                     + (f" ({desc})" if desc else ""), fontsize=10)
        name = figures.name("map" if len(slices) == 1 else f"map-{k + 1:02d}")
        files.append(figures.save(fig, out / name))
    return files
