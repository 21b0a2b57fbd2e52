"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida).

Every command ends with one of the exit codes below; every non-zero exit
prints one line on stderr, and --debug adds the traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

from . import __version__, results
from . import model as tf_model
from .animate import animate, parse_view
from .arguments import parse_set
from .arguments import positive_int as _positive_int
from .errors import (CONTRACT, EXIT_BAD_INPUT, EXIT_FAILED_RUN, EXIT_INTERRUPTED, ConfigError,
                     Interrupted, RunFailed, TripfingerError, exit_code, status_exit_code)
from .figures import add_arguments as add_figure_arguments
from .figures import from_args as figures_from_args
from .limits import explain_once, warning_line
from .model import load as load_model
from .params import Params, flatten, from_dict, load_toml
from .phases import pause_point
from .resultdir import check_replaceable, describe_oserror, locked
from .results import check_writable
from .simulate import Result, check_sample_count, simulate
from .state import initial_state

PROG = "tripfinger"
PLUGINS = ("tripfinger.sweep", "tripfinger.spin", "tripfinger.derive_command",
           "tripfinger.stability", "tripfinger.tune_command", "tripfinger.analyze_command",
           "tripfinger.trust_command", "tripfinger.hand_command")
DEFAULT_OUT = {"three_finger": Path("results") / "table1",
               "two_finger": Path("results") / "two_finger"}  # else results/<model name>


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {self.prog}: {message} (see --help)\n")


# ---------------------------------------------------------------------------------------------
# simulate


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

    figures = figures_from_args(args)  # a bad --dpi is refused before the run
    if args.out:   # an --out that cannot work is refused before anything is compiled
        check_output(Path(args.out), args.overwrite)
    params = build_params(args.config, args.set or [], args.t_end, args.fingers, args.model)
    check_sample_count(params.t_end, params.integrator.dt_out)
    model = load_model(params.model_name)
    initial_state(model, params)  # InitialStateError before any file
    out = Path(args.out) if args.out else DEFAULT_OUT.get(model.name,
                                                          Path("results") / model.name)
    check_output(out, args.overwrite)
    with locked(out):  # a second writer to the same --out is refused at once
        check_output(out, args.overwrite)
        bar = _Progress(params.t_end, sys.stderr.isatty() and not args.quiet)
        try:
            res = simulate(params, progress=bar)
        finally:
            bar.close()
        # the folder is replaced as a whole: no older animation survives beside the new run
        files = results.write(res, out, command=results.command_line([PROG, *args.argv]),
                              overwrite=args.overwrite, figures=figures)
    warn_crossings(res)
    if not args.quiet:
        print(human_summary(res, out, files))
    code = status_exit_code(res.status)
    if code == EXIT_INTERRUPTED:
        raise Interrupted(f"interrupted: {res.message}; the samples so far are in {out}/ "
                          "(status interrupted)")
    if code == EXIT_FAILED_RUN:
        status = getattr(res.status, "value", res.status)
        raise RunFailed(f"run failed ({status}): {res.message}; the samples so far are in "
                        f"{out}/")
    return code


# ---------------------------------------------------------------------------------------------
# animate


def cmd_animate(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if not folder.is_dir():
        raise ConfigError(f"{str(folder)!r}: no such result folder")
    camera = parse_view(args.view) if args.view is not None else None
    out = animate(folder, fps=args.fps, every=args.every, camera=camera,
                  figures=figures_from_args(args))
    if out["mp4_error"]:
        print(f"{PROG}: warning: no MP4 ({out['mp4_error']}); the GIF is written",
              file=sys.stderr)
    if not args.quiet:
        names = [p.name for p in (out["gif"], out["mp4"], out["still"]) if p is not None]
        cam = out["camera"]
        print(f"{folder}/: {out['frames']} frames, view {cam.elevation:g},{cam.azimuth:g} "
              "(--view ELEV,AZIM); wrote " + " ".join(names))
    return 0


# ---------------------------------------------------------------------------------------------


def contract_text() -> str:
    """The exit codes, for --help (the README has the same table)."""
    import textwrap
    lines = ["exit codes:"]
    for code, meaning in CONTRACT:
        lines += textwrap.wrap(meaning, 88, initial_indent=f"  {code:<4} ",
                               subsequent_indent="       ")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    # SUPPRESS: given before or after the command, a subparser's default cannot reset it
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no summary on stdout, no progress bar")
    parser = _Parser(prog=PROG, description=__doc__, epilog=contract_text(),
                     formatter_class=argparse.RawDescriptionHelpFormatter, parents=[common])
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    s = sub.add_parser(
        "simulate", parents=[common], help="run the closed loop and write a result folder",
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
    add_figure_arguments(s)
    s.set_defaults(func=cmd_simulate)

    a = sub.add_parser(
        "animate", parents=[common], help="draw Fig. 5 from a result folder",
        description="Fig. 5: an animation (GIF; MP4 too where ffmpeg is installed) of the "
        "fingers and the box, with a time stamp, and a still of the initial and final poses "
        "from the same viewpoint. Reads only the result folder.")
    a.add_argument("dir", metavar="DIR", help="a result folder written by `tripfinger simulate`")
    a.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    a.add_argument("--every", type=_positive_int, metavar="K",
                   help="draw every K-th sample (default: at most 100 frames, spaced half by "
                   "time and half by motion, so a fast transient gets its share)")
    a.add_argument("--view", metavar="ELEV,AZIM", help="camera elevation and azimuth in "
                   "degrees (azimuth from +X towards +Y; default: a view that hides no "
                   "fingertip behind the object)")
    add_figure_arguments(a)
    a.set_defaults(func=cmd_animate)

    for name in PLUGINS:
        _register(name, sub)
    return parser


def _register(name: str, sub: Any) -> None:
    """Add the subcommands of an optional module that has `register(subparsers)`."""
    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:
            return
        print(f"{PROG}: warning: {name} not loaded ({exc})", file=sys.stderr)
        return
    except Exception as exc:  # a broken plugin must not take the other commands down
        print(f"{PROG}: warning: {name} not loaded ({type(exc).__name__}: {exc})",
              file=sys.stderr)
        return
    register = getattr(mod, "register", None)
    if callable(register):
        register(sub)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `tripfinger` console script; returns the exit code. The exit-code
    contract (errors.CONTRACT) is enforced here and only here."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    if signal.getsignal(signal.SIGINT) is getattr(sys.modules.get("tripfinger"),
                                                  "_interrupted_while_starting", None):
        signal.signal(signal.SIGINT, signal.default_int_handler)   # Ctrl-C: KeyboardInterrupt
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version (0) or a usage error (2, already printed)
            return int(exc.code or 0)
        args.argv = argv
        args.debug = debug = getattr(args, "debug", False)
        args.quiet = getattr(args, "quiet", False)
        with _quiet_compiles(args.quiet):
            return int(args.func(args))
    except (Exception, KeyboardInterrupt) as exc:
        if debug:
            traceback.print_exc()
        print(f"{PROG}: {error_line(exc)}", file=sys.stderr)
        return exit_code(exc)


def entry() -> None:
    """The `tripfinger` console script: `main`, with third-party warnings (a library's
    warnings.warn, matplotlib's notes on its caches) held back so that they never precede or
    replace the tool's own line: after a success each is one line after the output, after a
    failure they are dropped (the one error line stands alone)."""
    import logging
    import warnings

    held: list[str] = []

    class _Hold(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            held.append(f"{record.name}: {_one_line(record.getMessage())}")

    mpl, hold = logging.getLogger("matplotlib"), _Hold(logging.WARNING)
    mpl.addHandler(hold)
    mpl.propagate = False
    try:
        with warnings.catch_warnings(record=True) as caught:
            code = main()
    finally:
        mpl.removeHandler(hold)
        mpl.propagate = True
    held += [f"{w.category.__name__}: {_one_line(w.message)}" for w in caught]
    if code == 0:
        for line in held:
            print(f"{PROG}: note (from a library): {line}", file=sys.stderr)
    sys.exit(code)


def error_line(exc: BaseException) -> str:
    """The one stderr line for an exception that ends a command."""
    if isinstance(exc, (RunFailed, Interrupted)):
        return _one_line(exc)
    if isinstance(exc, TripfingerError):
        return f"error: {_one_line(exc)}"
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    if isinstance(exc, OSError):
        return f"error: I/O: {describe_oserror(exc)}"
    if isinstance(exc, MemoryError):
        return "error: out of memory"
    return (f"internal error: {type(exc).__name__}: {_one_line(exc)} (a bug; --debug shows "
            "the traceback)")


@contextlib.contextmanager
def _quiet_compiles(quiet: bool):
    """-q: no notes before and after a compile (tripfinger.model.compile_notes) meanwhile."""
    if not quiet:
        yield
        return
    saved, tf_model.compile_notes = tf_model.compile_notes, None
    try:
        yield
    finally:
        tf_model.compile_notes = saved


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
