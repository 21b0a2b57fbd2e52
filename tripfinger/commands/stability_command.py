"""`tripfinger stability DIR [--time T]`: the closed loop's spectrum at a state of a result
folder (the analysis itself: tripfinger/analysis/stability.py)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..analysis.stability import (EIGENVALUES_STEM, STABILITY_JSON, not_at_rest, stability,
                                  summary_lines)
from ..base.errors import ConfigError
from ..storage import results
from ..plotting.figures import from_args
from .arguments import common_options, figure_options


def cmd_stability(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if not folder.is_dir():
        raise ConfigError(f"{str(folder)!r}: no such result folder")
    figures = from_args(args)  # a bad --dpi is refused before the analysis
    results.check_writable(folder)
    d = stability(folder, args.time, figures=figures)
    warning = not_at_rest(d)
    if warning:
        print(f"tripfinger: warning: {warning}", file=sys.stderr)
    if not args.quiet:
        print("\n".join(summary_lines(d)))
        print(f"  wrote {folder}/: {STABILITY_JSON} {figures.name(EIGENVALUES_STEM)}")
    return 0


def register(subparsers: Any) -> None:
    """Add `tripfinger stability DIR [--time T]`."""
    p = subparsers.add_parser(
        "stability", parents=[common_options(), figure_options()], help="eigenvalues, equilibrium and creep at a state of a result folder",
        description="Linearise the closed loop at the last sample of a result folder (or the "
                    "one nearest --time) on the constraint-consistent tangent space; write "
                    "stability.json and the eigenvalues figure (eigenvalues.png, or as "
                    "--fig-format says) into the folder.")
    p.add_argument("dir", metavar="DIR", help="a result folder written by `tripfinger simulate`")
    p.add_argument("--time", type=float, metavar="T", help="sample time [s] (default: last)")
    p.set_defaults(func=cmd_stability)
