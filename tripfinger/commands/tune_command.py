"""`tripfinger tune`: the command and its folder (tune.json, tuned.toml, the figure) for
tripfinger/analysis/tune.py's optimiser."""
from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..storage import results
from .arguments import parse_set
from ..base.errors import ConfigError
from ..plotting.figures import FigureOutput, all_names, from_args, legend_outside
from ..run.limits import describe_over_runs, over_runs
from ..config.params import Params, from_dict, load_toml
from ..plotting.plots import _figure
from ..storage.outfolder import TUNE_FORMAT, check_replaceable
from ..storage.resultdir import building, locked
from ..analysis.tune import THRESHOLD, Tuning, check_names, tune
from .arguments import common_options, figure_options

TUNE_JSON = "tune.json"   # the folder's marker (format TUNE_FORMAT, its files listed), last
TUNE_STEM = "tune"        # the figure: tune.png, or as --fig-format says
TUNE_FILES = (TUNE_JSON, "tuned.toml", TUNE_STEM + ".png")   # with the default PNG figure
KNOWN_FILES = (TUNE_JSON, "tuned.toml", *all_names(TUNE_STEM))   # folders before the marker


# ---------------------------------------------------------------- files

def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(float(v)) if isinstance(v, float) else repr(v)


def toml_text(params: Params, theta: dict[str, float]) -> str:
    """The whole tuned configuration (params.to_dict) as TOML, readable by --config."""
    lines = [f"# tuned by `tripfinger tune`: {theta}"]

    def tables_of(v: Any) -> bool:
        return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(e, dict) for e in v)

    def table(name: str, data: dict, header: str = "[{}]") -> None:
        if name:
            lines.extend(["", header.format(name)])
        subs = {k: v for k, v in data.items() if isinstance(v, dict)}
        arrays = {k: v for k, v in data.items() if tables_of(v)}
        for k, v in data.items():
            if not isinstance(v, dict) and k not in arrays:
                lines.append(f"{k} = {_toml_value(v)}")
        for k, v in subs.items():
            table(f"{name}.{k}" if name else k, v)
        for k, v in arrays.items():   # [[object.faces]]: one table per element
            for element in v:
                table(f"{name}.{k}" if name else k, element, "[[{}]]")

    table("", params.to_dict())
    return "\n".join(lines) + "\n"


def figure(tn: Tuning) -> Figure:
    """|v|(t) of the base and tuned runs beside the settling-time model."""
    fig = _figure(7.0, 4.2)
    ax = fig.add_subplot(111)
    s = tn.summary()
    for run, lab, pt in ((tn.base_run, "base", tn.base), (tn.tuned_run, "tuned", tn.tuned)):
        line, = ax.semilogy(run.t, run.speed, label=f"{lab}: σ = {pt.rate:.3g} 1/s")
        tt = np.linspace(tn.t0, run.t[-1], 50)
        ax.semilogy(tt, tn.speed_t0 * np.exp(-pt.rate * (tt - tn.t0)), ":",
                    color=line.get_color(), label=f"{lab}: model")
        ts = s[lab]["measured_settling"]
        if ts is not None:
            ax.axvline(ts, color=line.get_color(), lw=0.8)
    ax.axhline(THRESHOLD, color="0.5", lw=0.8, ls="--")
    ax.set_ylim(bottom=0.1 * min(float(tn.base_run.speed[-1]), float(tn.tuned_run.speed[-1])))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|v| (rad/s and m/s in one norm)")
    ax.set_title(f"tune {', '.join(tn.names)}: settling {s['measured_factor'] or float('nan'):.3g}x "
                 f"faster (predicted {s['predicted_factor']:.3g}x)")
    legend_outside(ax, fontsize=8, max_cols=2)
    return fig


def plot(tn: Tuning, path: Path, figures: FigureOutput | None = None) -> Path:
    return (figures or FigureOutput()).save(figure(tn), path)


def check_saveable(params: Params) -> None:
    """Refuse, before optimising, a configuration tuned.toml could not hold: its TOML must
    read back (--config) as the same configuration."""
    text = toml_text(params, {})
    try:
        again = from_dict(tomllib.loads(text))
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        raise ConfigError(f"tuned.toml could not hold this configuration ({exc}); nothing "
                          "tuned") from None
    if again.to_dict() != params.to_dict():
        changed = sorted(k for k, v in again.to_dict().items() if params.to_dict().get(k) != v)
        raise ConfigError(f"tuned.toml would not read back as this configuration (differs in "
                          f"{', '.join(changed) or 'its values'}); nothing tuned")


def check_out(out: Path, overwrite: bool) -> None:
    """Refuse --out before anything runs: a file, an existing folder without --overwrite, or a
    folder holding anything tripfinger did not write (`outfolder.check_replaceable`)."""
    check_replaceable(out, overwrite, known=KNOWN_FILES)
    results.check_writable(out)


def write(tn: Tuning, out: Path, figures: FigureOutput | None = None,
          overwrite: bool = False) -> list[Path]:
    """tune.json, tuned.toml and the figure as one result folder (`resultdir`): under OUT's
    lock, built beside it and renamed into place; an existing folder is replaced only with
    `overwrite` and only if tripfinger wrote it. tune.json, the marker listing the files,
    comes last."""
    figures = figures or FigureOutput()
    out = Path(out)
    names = [TUNE_JSON, "tuned.toml", figures.name(TUNE_STEM)]
    with locked(out):
        check_out(out, overwrite)
        with building(out) as staged:
            results.atomic_write_text(staged / names[1],
                                      toml_text(tn.tuned.params, tn.tuned.theta))
            plot(tn, staged / names[2], figures)
            marker = {"format": TUNE_FORMAT, "files": names, **tn.summary()}
            results.atomic_write_text(staged / TUNE_JSON, results.dumps(marker))
    return [out / n for n in names]


def parse_param(text: str) -> tuple[str, tuple[float, float]]:
    """NAME=LO:HI."""
    name, sep, rng = text.partition("=")
    lo, sep2, hi = rng.partition(":")
    try:
        if not (sep and sep2):
            raise ValueError
        return name.strip(), (float(lo), float(hi))
    except ValueError:
        raise ConfigError(f"--param {text!r}: expected NAME=LO:HI, e.g. scale.C=0.25:4") from None


def _fmt(v: float | None) -> str:
    return "never" if v is None else f"{v:.4g}"


def _cmd_tune(args: argparse.Namespace) -> int:
    data = load_toml(args.config) if args.config else None
    sets = parse_set(args.set or [])
    base = from_dict(data, sets)
    bounds = dict(parse_param(s) for s in args.param)
    check_names(base, bounds)
    figures = from_args(args)  # a bad --dpi is refused before the runs
    check_saveable(base)       # tuned.toml can hold it: nothing optimised in vain
    out = Path(args.out)
    check_out(out, args.overwrite)  # before the lock: nothing written on bad input
    with locked(out):  # a second writer to the same --out is refused at once
        check_out(out, args.overwrite)
        tn = tune(base, bounds, t_settle=args.t_settle)
        files = write(tn, out, figures, overwrite=args.overwrite)
    s = tn.summary()
    runs = [tn.base_run, tn.tuned_run]
    for rec in over_runs([r.warnings for r in runs]):
        print(f"tripfinger: warning: {describe_over_runs(rec, len(runs), 'runs (base, tuned)')} "
              "(docs/model.md §12)", file=sys.stderr)
    if not args.quiet:
        print(f"tuned {s['tuned']['theta']}: slowest decay {s['base']['rate']:.4g} -> "
              f"{s['tuned']['rate']:.4g} 1/s; settling (|v| < {THRESHOLD:g}) predicted "
              f"{s['base']['predicted_settling']:.3g} -> {s['tuned']['predicted_settling']:.3g} s "
              f"({s['predicted_factor']:.3g}x), measured {_fmt(s['base']['measured_settling'])} -> "
              f"{_fmt(s['tuned']['measured_settling'])} s ({_fmt(s['measured_factor'])}x)")
        print(f"wrote {out}/: " + " ".join(p.name for p in files))
    return 0


def register(subparsers: Any) -> None:
    """Add `tripfinger tune --param NAME=LO:HI ... [--out DIR]`."""
    p = subparsers.add_parser(
        "tune", parents=[common_options(), figure_options()], help="choose gains that maximise the slowest decay rate; verify by simulation",
        description="Maximise the slowest decay rate of the closed loop over the named "
                    "run-time parameters within bounds, by eigenvalue sensitivities; simulate "
                    f"base and tuned and compare the settling time (|v| < {THRESHOLD:g}) with the "
                    "prediction. Writes tune.json, tuned.toml and tune.png (or as --fig-format "
                    "says) as one result folder.")
    p.add_argument("--param", action="append", required=True, metavar="NAME=LO:HI",
                   help="a parameter and its bounds, e.g. scale.C=0.25:4, control.f_d=0.5:2; "
                        "repeatable")
    p.add_argument("--config", metavar="FILE", help="base configuration (default Table I)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", help="base override")
    p.add_argument("--t-settle", type=float, default=30.0, metavar="S",
                   help="simulated time of the base and tuned runs (default 30)")
    p.add_argument("--out", default="results/tune", metavar="DIR",
                   help="output folder (default results/tune)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing folder tripfinger wrote")
    p.set_defaults(func=_cmd_tune)
