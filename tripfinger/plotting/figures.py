"""How figures are written: file format and resolution, shared by every command that draws.

`--fig-format png|pdf|svg` and `--dpi N` (PNG at 150 dpi by default) reach the plot writers
(plots, animate's still, spin, sweep maps) as one `FigureOutput`. The finger colours are
here too, so that every figure draws a finger in the same colour.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..base.atomic import atomic_write
from ..base.errors import ConfigError

FORMATS = ("png", "pdf", "svg")
DEFAULT_DPI = 150
MAX_DPI = 1200
# A finger's colour follows the face it touches (the paper's index +X, middle +Y, thumb -Y),
# so every figure draws a finger in the same colour whatever the hand.
FACE_COLORS = {"+X": "#1f5fbf", "+Y": "#1e9e3a", "-Y": "#c8281e", "-X": "#8a3fb0"}
TIP_COLORS = {"+X": "#6fa0f0", "+Y": "#70d688", "-Y": "#f07a6e", "-X": "#c79be0"}
SPARE_COLORS = ("#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


def face_key(face: dict) -> str:
    """A manifest face record as "+X", "-Y", ...: a box face by its normal, a polyhedral
    model's face by the default face its hand file names."""
    if face.get("kind") in ("polyhedron", "surface"):
        return str(face["default"])
    return ("+" if face["sign"] > 0 else "-") + face["normal"]


def face_keys(model: Any) -> dict[str, str]:
    """Each finger's face as "+X", "-Y", ... (the manifest's finger records), in model order."""
    return {f["name"]: face_key(f["face"]) for f in model.manifest["fingers"]}


def finger_colors(model: Any, tips: bool = False) -> dict[str, str]:
    """Finger name -> colour (of the links, or of the fingertips with `tips`)."""
    table = TIP_COLORS if tips else FACE_COLORS
    return {f: table.get(k, SPARE_COLORS[i % len(SPARE_COLORS)])
            for i, (f, k) in enumerate(face_keys(model).items())}


@dataclass(frozen=True)
class FigureOutput:
    """`format` of every figure file and its `dpi` (for vector formats: of embedded images)."""

    format: str = "png"
    dpi: int = DEFAULT_DPI

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise ConfigError(f"--fig-format = {self.format!r}: must be one of "
                              f"{', '.join(FORMATS)}")
        if isinstance(self.dpi, bool) or not isinstance(self.dpi, int) \
                or not 1 <= self.dpi <= MAX_DPI:
            raise ConfigError(f"--dpi = {self.dpi!r}: must be an integer from 1 to {MAX_DPI}")

    def name(self, stem: str) -> str:
        """The file name of figure `stem` ("fig6_delta_D" → "fig6_delta_D.svg")."""
        return f"{stem}.{self.format}"

    def save(self, fig: Any, path: str | Path) -> Path:
        """Write a matplotlib Figure atomically in this format."""
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format=self.format,
                                                          dpi=self.dpi))


def legend_outside(ax: Any, fontsize: float = 7, max_cols: int = 4) -> None:
    """The axes' legend below its plot area, never over the data: a layout="constrained"
    figure makes room for it (every figure of the package is built so)."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16),
              ncol=min(max_cols, len(handles)), fontsize=fontsize, frameon=False,
              borderaxespad=0.0)


def all_names(stem: str) -> tuple[str, ...]:
    """Figure `stem` in every format (to remove a stale figure whatever its format)."""
    return tuple(f"{stem}.{f}" for f in FORMATS)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --fig-format and --dpi to a command that draws."""
    parser.add_argument("--fig-format", choices=FORMATS, default="png",
                        help="file format of the figures (default png)")
    parser.add_argument("--dpi", type=int, default=DEFAULT_DPI, metavar="N",
                        help=f"figure resolution in dots per inch (default {DEFAULT_DPI}; "
                        "for pdf and svg it applies to embedded images only)")


def from_args(args: argparse.Namespace) -> FigureOutput:
    return FigureOutput(format=getattr(args, "fig_format", "png"),
                        dpi=getattr(args, "dpi", DEFAULT_DPI))
