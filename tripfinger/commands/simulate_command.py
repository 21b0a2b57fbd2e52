"""`tripfinger simulate`: one closed-loop run from Table I, a configuration file and --set,
written as a result folder, with a summary on the terminal."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..base.errors import (EXIT_FAILED_RUN, EXIT_INTERRUPTED, ConfigError, Interrupted,
                           RunFailed)
from ..base.phases import pause_point
from ..compiled.model import load as load_model
from ..config.params import Params, flatten, from_dict, load_toml
from ..config.state import initial_state
from ..run.limits import explain_once, warning_line
from ..run.result import Result
from ..run.simulate import check_sample_count, simulate
from ..run.statuses import Status
from ..storage import results
from ..storage.outfolder import check_replaceable
from ..storage.resultdir import locked
from ..storage.results import check_writable
from ..plotting.figures import from_args
from .arguments import PROG, common_options, figure_options, parse_set

DEFAULT_OUT = {"three_finger": Path("results") / "table1",
               "two_finger": Path("results") / "two_finger"}  # else results/<model name>


def build_params(config: str | None, sets: list[str], t_end: float | None,
                 fingers: int | None, model: str | None = None) -> Params:
    """Params from Table I < the config file < --set < --t-end / --fingers / --model. A value
    so large that a derived quantity overflows is bad input (named), not a traceback or inf."""
    import numpy as np

    data = load_toml(config) if config else None
    overrides = parse_set(sets)
    if t_end is not None:
        overrides["t_end"] = t_end
    if fingers is not None:
        overrides["fingers"] = fingers
    if model is not None:
        overrides["model.name"] = model
    try:
        with np.errstate(over="raise", invalid="raise"):
            return from_dict(data, overrides)
    except (OverflowError, FloatingPointError) as exc:
        given = {**flatten(data or {}), **overrides}
        key, value = max(given.items(), key=lambda kv: _magnitude(kv[1]))
        raise ConfigError(f"{key} = {value!r}: too large, a derived quantity overflows "
                          f"({exc}); give physical values") from None


def _magnitude(v: Any) -> float:
    """The largest |number| in a value (lists included); 0 for anything else."""
    if isinstance(v, bool):
        return 0.0
    if isinstance(v, (int, float)):
        return abs(float(v)) if v == v else 0.0
    if isinstance(v, (list, tuple)):
        return max((_magnitude(x) for x in v), default=0.0)
    return 0.0


def check_output(out: Path, overwrite: bool) -> None:
    """Refuse an output path that is a file, an existing non-empty folder (unless
    `overwrite`, and then only one tripfinger wrote), or a place that cannot be written —
    before anything is created."""
    check_replaceable(out, overwrite)
    check_writable(out)


class _Progress:
    """A tqdm bar of simulated time, only when stderr is a terminal."""

    def __init__(self, t_end: float, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=t_end, unit="s", desc="simulated", file=sys.stderr,
                            bar_format="{desc} {n:.3f}/{total:.3f} s |{bar}| {elapsed}<{remaining}")

    def __call__(self, t: float, t_end: float) -> None:
        pause_point("simulate.integrating")
        if self.bar is not None:
            self.bar.n = min(t, t_end)
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def human_summary(res: Result, out: Path, files: list[Path]) -> str:
    """A few lines for the terminal: status, certificate, final state, files."""
    c = res.certificate
    lines = [f"{res.model_name}: {res.message}",
             f"  simulated {res.t[-1] if len(res.t) else 0.0:.4g} of {res.params.t_end:g} s in "
             f"{res.wall_time:.2f} s wall ({res.stats.get('steps', 0)} steps, "
             f"{res.stats.get('rejected', 0)} rejected)",
             f"  certificate (45): {'passed' if c.passed else 'FAILED'}; max dE/dt = "
             f"{c.max_dE_dt:.3g} W, balance residual {c.balance_residual:.3g} (tol "
             f"{c.balance_tolerance:.3g}), max |A v| = {c.max_constraint_residual:.3g} m/s "
             f"(tol {c.drift_tolerance:.3g})"]
    if len(res.t):
        fingers = res.model.fingers
        f = ", ".join(f"{n} {res.output(f'f_{n}')[-1]:.4g}" for n in fingers)
        dr = ", ".join(f"{n} {res.output(f'delta_r_{n}')[-1] * 1e3:.4g}" for n in fingers)
        lines += [f"  final: |v| = {res.output('speed')[-1]:.3g}, f [N]: {f}; "
                  f"delta_r [mm]: {dr}"]
    if res.contact is not None:   # Coulomb contact (docs/model.md §15)
        lines += contact_lines(res.contact)
    for note in res.params.notes:
        lines.append(f"  note: {note}")
    lines.append(f"  wrote {out}/: " + " ".join(p.name for p in files))
    return "\n".join(lines)


def contact_lines(contact: dict, shown: int = 12) -> list[str]:
    """The transitions of a Coulomb run (the first `shown`), the time per mode, final modes."""
    trs = contact["transitions"]
    lines = [f"  contact transitions: {len(trs)}"
             + (f" (first {shown} below; all in summary.json)" if len(trs) > shown else "")]
    lines += [f"    t = {tr['t']:.6g} s  {tr['finger']}: {tr['from']} -> {tr['to']}"
              for tr in trs[:shown]]
    for f, times in contact["mode_time"].items():
        lines.append(f"  {f}: " + ", ".join(f"{m} {v:.4g} s" for m, v in times.items())
                     + f"; final {contact['final_modes'][f]}")
    return lines


def warn_crossings(res: Any) -> None:
    """One line on stderr per output check crossed in "warn" mode (docs/model.md §12); what
    the check's settings do is said the first time only (limits.explain_once)."""
    for w in res.warnings:
        print(f"{PROG}: warning: {warning_line(w, explain_once(w['kind']))}", file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:

    figures = from_args(args)  # a bad --dpi is refused before the run
    if args.out:   # an --out that cannot work is refused before anything is compiled
        check_output(Path(args.out), args.overwrite)
    params = build_params(args.config, args.set or [], args.t_end, args.fingers, args.model)
    check_sample_count(params.t_end, params.integrator.dt_out)
    model = load_model(params.model_name, params.contact.model)
    initial = initial_state(model, params)  # InitialStateError before any file
    out = Path(args.out) if args.out else DEFAULT_OUT.get(model.name,
                                                          Path("results") / model.name)
    check_output(out, args.overwrite)
    with locked(out):  # a second writer to the same --out is refused at once
        check_output(out, args.overwrite)
        bar = _Progress(params.t_end, sys.stderr.isatty() and not args.quiet)
        try:
            res = simulate(params, progress=bar, initial=initial)
        finally:
            bar.close()
        # the folder is replaced as a whole: no older animation survives beside the new run
        files = results.write(res, out, command=results.command_line([PROG, *args.argv]),
                              overwrite=args.overwrite, figures=figures)
    warn_crossings(res)
    if not args.quiet:
        print(human_summary(res, out, files))
    code = Status(res.status).exit_code
    if code == EXIT_INTERRUPTED:
        raise Interrupted(f"interrupted: {res.message}; the samples so far are in {out}/ "
                          "(status interrupted)")
    if code == EXIT_FAILED_RUN:
        status = getattr(res.status, "value", res.status)
        raise RunFailed(f"run failed ({status}): {res.message}; the samples so far are in "
                        f"{out}/")
    return code


def register(sub: Any) -> None:
    """Add `tripfinger simulate`."""
    s = sub.add_parser(
        "simulate", parents=[common_options(), figure_options()],
        help="run the closed loop and write a result folder",
        description="Run the closed loop — controller (34), adaptive law (33) — from Table I, "
        "updated by a TOML file and --set KEY=VALUE (dotted keys as in the TOML: object.m, "
        "index.C, control.f_d, integrator.rtol, t_end, fingers). Writes trajectory.h5, "
        "summary.json and the plots (Figs. 6, 7, energy, contact forces) into --out.")
    s.add_argument("--config", metavar="FILE", help="a TOML file overriding any subset of "
                   "Table I")
    s.add_argument("--set", metavar="KEY=VALUE", action="append",
                   help="override one value (TOML syntax: 0.06, [1e-3, 1e-3, 1e-3, 1e-3], "
                   "true); repeatable")
    s.add_argument("--t-end", type=float, metavar="S", help="simulated time [s] (default 5)")
    s.add_argument("--fingers", type=int, choices=(2, 3),
                   help="3: Table I's triple-finger hand; 2: middle and thumb only (aliases of "
                   "--model three_finger / two_finger)")
    s.add_argument("--model", metavar="NAME|DIR", help="the model: three_finger (default), "
                   "two_finger, or a folder written by `tripfinger derive` (config key "
                   "model.name)")
    s.add_argument("--out", metavar="DIR", help="result folder (default results/table1, or "
                   "results/two_finger with --fingers 2)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing result folder")
    s.set_defaults(func=cmd_simulate)
