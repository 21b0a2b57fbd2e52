"""Argument types shared by the command line's subcommands (tripfinger/cli.py and its plug-ins)."""
from __future__ import annotations

import argparse
import tomllib
from typing import Any

from .errors import ConfigError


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
