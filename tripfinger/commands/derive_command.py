"""`tripfinger derive --hand FILE --out DIR`: derive, generate and check a model folder for a
user's hand (SymPy → CasADi → C), which `tripfinger simulate --model DIR` then runs.

The derivation (derive/, shipped in the wheel as tripfinger._derive) is imported only here, and
only when the command runs: the runtime never needs SymPy. Without SymPy the command says how
to install it and exits 3 (an environment failure). The model folder is written as a unit
(`resultdir`: under a lock, built beside --out, renamed into place).
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from ..base import textfile
from ..compiled import trust
from ..base.errors import ConfigError, EnvironmentFailure
from ..config.hand_values import check_hand
from ..compiled.modelfiles import foreign_entries, is_derived
from ..storage.outfolder import check_out_path
from ..storage.resultdir import building, locked
from ..storage.results import check_writable
from .arguments import common_options

INSTALL_HINT = "pip install 'tripfinger[derive]' (or: pip install sympy==1.14.0)"


def derive_package() -> ModuleType:
    """The derivation package: derive/ of a source checkout or tripfinger._derive of a wheel."""
    try:
        return importlib.import_module("tripfinger._derive")
    except ModuleNotFoundError as exc:
        if exc.name not in ("tripfinger._derive",):
            raise
    return importlib.import_module("derive")


def check_out(out: Path, overwrite: bool) -> None:
    """Refuse --out before anything is written: a path that cannot work
    (outfolder.check_out_path), a file, an existing non-empty folder without --overwrite, or
    (with it) a folder without derive's format marker or holding files derive does not write."""
    check_out_path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a file, not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise ConfigError(f"--out {str(out)!r} exists and is not empty; pass --overwrite to "
                              "replace it")
        if not is_derived(out):
            raise ConfigError(f"--out {str(out)!r} is not a model folder (no manifest.json "
                              "written by `tripfinger derive`); refusing to replace it")
        foreign = foreign_entries(out)
        if foreign:
            raise ConfigError(f"--out {str(out)!r}: holds files derive did not write "
                              f"({', '.join(foreign[:5])}); --overwrite replaces only a model "
                              "folder: move them or choose another --out")
    check_writable(out)


def read_hand(hand_mod: ModuleType, path: str) -> Any:
    """The hand file through the bounded reader (size, file type, UTF-8, nesting), parsed
    and its values checked (tripfinger.config.hand_values) before anything is derived."""
    text = textfile.read_text(path, textfile.HAND.max_bytes, textfile.where(path, textfile.HAND),
                              textfile.HAND.too_large)
    textfile.parse(text, textfile.HAND, textfile.where(path, textfile.HAND))  # depth, syntax
    try:
        hand = hand_mod.parse_hand(text, f"hand file {Path(path).name!r}", Path(path).parent)
    except hand_mod.HandError as exc:
        raise ConfigError(str(exc)) from None
    except RecursionError:
        raise ConfigError(f"hand file {path!r}: nested too deeply") from None
    check_hand(hand, importlib.import_module(f"{hand_mod.__package__}.parameters"),
               hand_mod.HandError)
    return hand


def cmd_derive(args: argparse.Namespace) -> int:
    try:
        importlib.import_module("sympy")
    except ModuleNotFoundError:
        raise EnvironmentFailure("`tripfinger derive` needs SymPy, which is not installed: "
                                 f"{INSTALL_HINT}") from None
    pkg = derive_package()
    hand_mod = importlib.import_module(f"{pkg.__name__}.hand")
    model_folder = importlib.import_module(f"{pkg.__name__}.model_folder")
    out = Path(args.out)
    check_out_path(out)
    hand = read_hand(hand_mod, args.hand)
    check_out(out, args.overwrite)  # before the lock: nothing written on bad input
    t0 = time.perf_counter()
    with locked(out):  # built beside --out and renamed into place when complete
        check_out(out, args.overwrite)
        with building(out) as staged:
            limit = sys.getrecursionlimit()
            sys.setrecursionlimit(max(limit, 100000))   # SymPy's deep expression trees
            try:
                model_folder.generate(hand, staged)
            except hand_mod.HandError as exc:
                raise ConfigError(str(exc)) from None
            finally:
                sys.setrecursionlimit(limit)   # the rest of the process keeps Python's limit
        trust.record(out, "derived")   # this user derived it: --model may compile it
    if not args.quiet:
        print(f"derived {hand.name} ({len(hand.fingers)} fingers, controller {hand.controller}) "
              f"in {time.perf_counter() - t0:.1f} s -> {out}/; run it with "
              f"`tripfinger simulate --model {out}`")
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "derive", parents=[common_options()], help="derive a model folder for a hand file (needs SymPy)",
        description="Derive the equations of motion, controller and energy of the hand "
        "described by a hand file (TOML, like hands/three_finger.toml or "
        "examples/hands/four_finger.toml) and write a model folder: generated C, manifest and "
        "default parameters. Run it with `tripfinger simulate --model DIR`.")
    p.add_argument("--hand", required=True, metavar="FILE", help="the hand file (TOML)")
    p.add_argument("--out", required=True, metavar="DIR", help="the model folder to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing model folder")
    p.set_defaults(func=cmd_derive)
