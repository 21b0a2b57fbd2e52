"""What every subcommand's parser shares: the parser class whose usage errors are one line,
the parent parsers of the common options (-q, --debug) and the figure options (--fig-format,
--dpi), and the argument types."""
from __future__ import annotations

import argparse
import tomllib
from typing import Any

from ..base.errors import EXIT_BAD_INPUT, ConfigError
from ..plotting.figures import add_arguments as _add_figure_arguments

PROG = "tripfinger"


class Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {self.prog}: {message} (see --help)\n")


def common_options() -> argparse.ArgumentParser:
    """The parent parser of every command: --debug and -q. SUPPRESS: given before or after
    the command, a subparser's default cannot reset the value."""
    common = Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                        help="no summary on stdout, no progress bar")
    return common


def figure_options() -> argparse.ArgumentParser:
    """The parent parser of every command that draws: --fig-format and --dpi."""
    figures = Parser(add_help=False)
    _add_figure_arguments(figures)
    return figures


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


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
