"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida).

Commands:
  simulate   run the closed loop (Table I by default) and write a result folder
  animate    draw Fig. 5 (animation and still) from a result folder
  spin       two fingers against three: spin about the opposition axis; and gravity
  sweep      stable-region maps: many closed loops on Dask, classified

Bad input is reported as one line `tripfinger: error: ...` with exit code 2 and nothing
written; a run that fails (contact lost, certificate violated, ...) writes what it has and
exits 1; Ctrl-C writes what has been computed and exits 130. --debug shows tracebacks.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import tomllib
import traceback
from pathlib import Path
from typing import Any

from .errors import ConfigError, TripfingerError
from .figures import add_arguments as add_figure_arguments
from .figures import all_names
from .figures import from_args as figures_from_args

PROG = "tripfinger"
EXIT_FAILED_RUN = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
PLUGINS = ("tripfinger.sweep", "tripfinger.spin", "tripfinger.derive_command",
           "tripfinger.stability", "tripfinger.tune")
DEFAULT_OUT = {"three_finger": Path("results") / "table1",
               "two_finger": Path("results") / "two_finger"}  # else results/<model name>


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {self.prog}: {message} (see --help)\n")


# ---------------------------------------------------------------------------------------------
# simulate


def parse_set(items: list[str]) -> dict[str, Any]:
    """--set KEY=VALUE pairs; VALUE is read as a TOML value (number, array, bool, string),
    and a bare word that is not valid TOML is kept as a string. Nothing is evaluated."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. --set object.m=0.06")
        if not text:
            raise ConfigError(f"--set {item!r}: no value after '='")
        try:
            out[key] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = text
    return out


def build_params(config: str | None, sets: list[str], t_end: float | None,
                 fingers: int | None, model: str | None = None) -> Any:
    """Params from Table I < the config file < --set < --t-end / --fingers / --model."""
    from .params import from_dict, load_toml
    data = load_toml(config) if config else None
    overrides = parse_set(sets)
    if t_end is not None:
        overrides["t_end"] = t_end
    if fingers is not None:
        overrides["fingers"] = fingers
    if model is not None:
        overrides["model.name"] = model
    return from_dict(data, overrides)


def check_output(out: Path, overwrite: bool) -> None:
    """Refuse an output path that is a file, an existing non-empty folder (unless
    `overwrite`), or a place that cannot be written — before anything is created."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise ConfigError(f"--out {str(out)!r}: the result folder exists; use --overwrite to "
                          "replace it or --out to choose another")
    from .results import check_writable
    check_writable(out)


def _make_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r}: cannot be created ({exc.strerror})") from None


class _Progress:
    """A tqdm bar of simulated time, only when stderr is a terminal."""

    def __init__(self, t_end: float, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=t_end, unit="s", desc="simulated", file=sys.stderr,
                            bar_format="{desc} {n:.3f}/{total:.3f} s |{bar}| {elapsed}<{remaining}")

    def __call__(self, t: float, t_end: float) -> None:
        if self.bar is not None:
            self.bar.n = min(t, t_end)
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def human_summary(res: Any, out: Path, files: list[Path]) -> str:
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
    for note in res.params.notes:
        lines.append(f"  note: {note}")
    lines.append(f"  wrote {out}/: " + " ".join(p.name for p in files))
    return "\n".join(lines)


def warn_crossings(res: Any) -> None:
    """One line on stderr per output check crossed in "warn" mode (docs/model.md §12)."""
    from .limits import describe
    for w in res.warnings:
        print(f"{PROG}: warning: {describe(w)}; checks.{w['kind']} = \"stop\" ends the run "
              "there, \"off\" silences this", file=sys.stderr)


STALE = ("fig5_animation.gif", "fig5_animation.mp4", *all_names("fig5_poses"))


def cmd_simulate(args: argparse.Namespace) -> int:
    from . import results
    from .model import load as load_model
    from .simulate import simulate
    from .state import initial_state

    figures_from_args(args)  # a bad --dpi is refused before the run
    params = build_params(args.config, args.set or [], args.t_end, args.fingers, args.model)
    model = load_model(params.model_name)
    initial_state(model, params)  # InitialStateError before any file
    out = Path(args.out) if args.out else DEFAULT_OUT.get(model.name,
                                                          Path("results") / model.name)
    check_output(out, args.overwrite)
    _make_dir(out)
    bar = _Progress(params.t_end, sys.stderr.isatty() and not args.quiet)
    try:
        res = simulate(params, progress=bar)
    finally:
        bar.close()
    files = results.write(res, out, command=results.command_line([PROG, *args.argv]),
                          figures=figures_from_args(args))
    for name in STALE:  # an older animation no longer matches this trajectory
        (out / name).unlink(missing_ok=True)
    warn_crossings(res)
    if not args.quiet:
        print(human_summary(res, out, files))
    if res.status == "interrupted":
        print(f"{PROG}: interrupted: {res.message}; the samples so far are in {out}/",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if res.status != "success":
        print(f"{PROG}: run failed ({res.status}): {res.message}; the samples so far are in "
              f"{out}/", file=sys.stderr)
        return EXIT_FAILED_RUN
    return 0


# ---------------------------------------------------------------------------------------------
# animate


def cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate
    folder = Path(args.dir)
    if not folder.is_dir():
        raise ConfigError(f"{str(folder)!r}: no such result folder")
    out = animate(folder, fps=args.fps, every=args.every, figures=figures_from_args(args))
    if out["mp4_error"]:
        print(f"{PROG}: warning: no MP4 ({out['mp4_error']}); the GIF is written",
              file=sys.stderr)
    if not args.quiet:
        names = [p.name for p in (out["gif"], out["mp4"], out["still"]) if p is not None]
        print(f"{folder}/: {out['frames']} frames; wrote " + " ".join(names))
    return 0


# ---------------------------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    # SUPPRESS: given before or after the command, a subparser's default cannot reset it
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no summary on stdout, no progress bar")
    parser = _Parser(prog=PROG, description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter, parents=[common])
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
                   help="draw every K-th sample (default: at most 100 frames)")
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
    """Entry point of the `tripfinger` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2, already printed)
        return int(exc.code or 0)
    args.argv = argv
    args.debug = getattr(args, "debug", False)
    args.quiet = getattr(args, "quiet", False)
    debug = args.debug
    try:
        with _quiet_compiles(args.quiet):
            return int(args.func(args))
    except TripfingerError as exc:
        if debug:
            traceback.print_exc()
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        if debug:
            traceback.print_exc()
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"{PROG}: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


@contextlib.contextmanager
def _quiet_compiles(quiet: bool):
    """-q: no notes before and after a compile (tripfinger.model.compile_notes) meanwhile."""
    if not quiet:
        yield
        return
    from . import model as tf_model
    saved, tf_model.compile_notes = tf_model.compile_notes, None
    try:
        yield
    finally:
        tf_model.compile_notes = saved


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
