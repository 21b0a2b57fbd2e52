"""`tripfinger sweep`: the subcommand (registered by tripfinger/commands/cli.py's plug-in list)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .arguments import parse_set, positive_int
from ..base.errors import ConfigError, RunFailed
from ..plotting.figures import from_args
from ..sweep.orchestrate import check_scheduler, run
from ..sweep.spec import TABLE
from ..sweep.stats import summary_text
from ..sweep.sweepfile import load_sweep
from .arguments import common_options, figure_options


# ---------------------------------------------------------------------------------------------
# Command line

def cmd_sweep(args: argparse.Namespace) -> int:
    figures = from_args(args)  # a bad --dpi is refused before any run
    try:
        with np.errstate(over="raise"):
            sets = parse_set(args.set or [])
            if args.model:
                sets["base.model.name"] = args.model
            sw = load_sweep(args.config, sets)
    except (OverflowError, FloatingPointError) as exc:
        raise ConfigError(f"sweep file {args.config!r}: a value is so large that a derived "
                          f"quantity overflows ({exc}); give physical values") from None
    out = Path(args.out) if args.out else Path("results") / f"sweep-{sw.name}"
    if args.analyze_mu is not None and not (np.isfinite(args.analyze_mu) and args.analyze_mu >= 0):
        raise ConfigError(f"--analyze-mu {args.analyze_mu!r}: must be a finite number ≥ 0")
    if args.analyze_mu is not None and not args.analyze:
        raise ConfigError("--analyze-mu needs --analyze")
    sw.analyze, sw.analyze_mu = args.analyze, args.analyze_mu
    if args.scheduler:
        check_scheduler(args.scheduler)
    quiet = getattr(args, "quiet", False)
    res = run(sw, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
              overwrite=args.overwrite, progress=not quiet and sys.stderr.isatty(), figures=figures)
    if not quiet:
        print(summary_text(res.summary, out))
    for column, n in res.summary.get("check_crossings", {}).items():
        print(f"tripfinger: warning: {n} of {sw.n} runs crossed an output check in warn mode "
              f"(column {column} of {out / TABLE}: the first time; docs/model.md §12)",
              file=sys.stderr)
    errors = int((res.table["class"] == "error").sum())
    if errors:
        raise RunFailed(f"sweep {sw.name!r}: {errors} of {sw.n} runs failed with an unexpected "
                        f"error (class \"error\" in {out / TABLE}); the table is complete")
    return 0


def register(subparsers: Any) -> None:
    """Add `tripfinger sweep` to an argparse subparsers object (called by tripfinger.commands.cli)."""
    p = subparsers.add_parser(
        "sweep", parents=[common_options(), figure_options()], help="map the stable region: many runs on Dask, classified",
        description="Run every combination of a sweep file's axes (a grid or a Latin "
        "hypercube) on Dask, classify each run (converged with its settling time, not "
        "settled, contact lost, ...), and write runs.parquet, summary.json and maps. "
        "See docs/README-sweep.md for the sweep-file format.")
    p.add_argument("--config", required=True, metavar="SWEEP.toml", help="the sweep file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of the sweep file (repeatable; VALUE is TOML), e.g. "
                   "--set samples=20, --set axes.control.f_d.num=3, --set max_runs=50, "
                   "--set t_end=5, --set base.control.f_d=0.5")
    p.add_argument("--model", metavar="NAME|DIR",
                   help="the model the runs use (sets base.model.name; default: the base's)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/sweep-NAME)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a "
                   "LocalCluster over the local cores)")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="LocalCluster worker processes (default: the number of cores)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep in --out (finished runs are kept)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.add_argument("--analyze", action="store_true",
                   help="record each run's final-state grasp quality (columns grasp_*: ε_L1, "
                   "ε_L∞, force closure, μ_min, |internal force|; docs/README-analysis.md)")
    p.add_argument("--analyze-mu", type=float, metavar="MU",
                   help="μ for --analyze (default: each run's contact.mu_static, else 0.5)")
    # SUPPRESS: as tripfinger.commands.cli's common options, given before or after the command
    p.set_defaults(func=cmd_sweep)
