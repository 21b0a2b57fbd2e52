"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida).

Every command ends with one of the exit codes below; every non-zero exit
prints one line on stderr, and --debug adds the traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import traceback

from ..base.errors import (CONTRACT, TripfingerError, Interrupted, RunFailed, exit_code)
from ..base.version import __version__
from ..compiled import build
from ..storage.resultdir import describe_oserror
from . import (analyze_command, animate_command, derive_command, hand_command, simulate_command,
               spin_command, stability_command, sweep_command, trust_command, tune_command)
from .arguments import PROG, Parser, common_options

# Every subcommand, in the order `tripfinger --help` lists them; each module's `register`
# adds its parser (with the common and, where it draws, the figure options).
COMMANDS = (simulate_command, animate_command, sweep_command, spin_command, derive_command,
            stability_command, tune_command, analyze_command, trust_command, hand_command)


def contract_text() -> str:
    """The exit codes, for --help (the README has the same table)."""
    import textwrap
    lines = ["exit codes:"]
    for code, meaning in CONTRACT:
        lines += textwrap.wrap(meaning, 88, initial_indent=f"  {code:<4} ",
                               subsequent_indent="       ")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    common = common_options()
    parser = Parser(prog=PROG, description=__doc__, epilog=contract_text(),
                    formatter_class=argparse.RawDescriptionHelpFormatter, parents=[common])
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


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
    """-q: no notes before and after a compile (tripfinger.compiled.build.compile_notes) meanwhile."""
    if not quiet:
        yield
        return
    saved, build.compile_notes = build.compile_notes, None
    try:
        yield
    finally:
        build.compile_notes = saved


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
