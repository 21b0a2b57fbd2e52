"""`tripfinger hand show FILE` and `tripfinger hand export --urdf|--mjcf FILE`: look at a hand
file (or the URDF/MJCF it imports) before deriving it, and write its fingers as URDF or MJCF.

`show` prints each finger's chain (joint names, axes, origins), DOFs, link masses and the
tip-sphere centre at q0, computed from the hand file alone (no SymPy). `export --urdf` writes
the URDF of every finger (derive/urdf.py), which Pinocchio or any URDF reader loads;
`export --mjcf` the MJCF (derive/mjcf.py), which MuJoCo loads.
Both read the hand file with derive/'s reader (derive/hand.py), imported only here.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import Any

from .derive_command import derive_package
from ..base.errors import ConfigError, EnvironmentFailure
from .arguments import common_options


def _modules() -> tuple[Any, Any, Any, Any, Any]:
    pkg = derive_package().__name__
    return tuple(importlib.import_module(f"{pkg}.{m}")  # type: ignore[return-value]
                 for m in ("hand", "chain", "handfile", "urdf", "mjcf"))


def read_hand(path: str) -> Any:
    hand_mod = _modules()[0]
    try:
        return hand_mod.load_hand(path)
    except hand_mod.HandError as exc:
        raise ConfigError(str(exc)) from None
    except hand_mod.HandEnvironmentError as exc:
        raise EnvironmentFailure(str(exc)) from None


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def show_lines(hand: Any) -> list[str]:
    """What `tripfinger hand show` prints."""
    _, chain_mod, handfile, *_ = _modules()
    lines = [f"{hand.name}: {len(hand.fingers)} fingers, controller {hand.controller}, "
             f"object {hand.object}"]
    faces = handfile.box_face_names(hand)
    for f in hand.fingers:
        ch = handfile.finger_chain(f)
        tip, _ = chain_mod.tip_pose(ch, f.q0)
        face = faces[f.name]
        mass = sum(j.link.mass for j in ch.joints)
        lines.append(f"  {f.name}: {ch.dof} DOF, face {face}, root {_fmt(ch.root)} m, "
                     f"links {mass:.6g} kg, tip at q0 {_fmt(tip)} m")
        for j, q in zip(ch.joints, f.q0):
            lines.append(f"    {j.name}: axis {_fmt(j.axis)} origin {_fmt(j.xyz)} m"
                         + (f" rpy {_fmt(j.rpy)}" if any(j.rpy) else "")
                         + f", link {j.link.mass:.6g} kg, q0 {q:.6g} rad")
    return lines


def cmd_show(args: argparse.Namespace) -> int:
    print("\n".join(show_lines(read_hand(args.file))))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    hand = read_hand(args.file)
    if args.mjcf:
        mjcf = _modules()[4]
        try:
            text = mjcf.hand_mjcf(hand)
        except mjcf.ExportError as exc:
            raise ConfigError(str(exc)) from None
    else:
        text = _modules()[3].hand_urdf(hand)
    if args.out in (None, "-"):
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    if out.exists() and not args.overwrite:
        raise ConfigError(f"--out {str(out)!r} exists; pass --overwrite to replace it")
    try:
        out.write_text(text)
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r}: cannot be written ({exc.strerror})") from None
    if not getattr(args, "quiet", False):
        print(f"wrote {out} ({len(hand.fingers)} fingers, "
              f"{sum(f.dof for f in hand.fingers)} joints)")
    return 0


def register(subparsers: Any) -> None:
    """Add `tripfinger hand show FILE` and `tripfinger hand export --urdf|--mjcf FILE`."""
    p = subparsers.add_parser("hand", parents=[common_options()],
                              help="show a hand file, or export it as URDF or MJCF",
                              description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="hand_command", required=True, metavar="COMMAND")
    s = sub.add_parser("show", parents=[common_options()],
                       help="each finger's chain, DOFs, masses and tip at q0")
    s.add_argument("file", metavar="FILE", help="a hand file (TOML)")
    s.set_defaults(func=cmd_show)
    e = sub.add_parser("export", parents=[common_options()],
                       help="write the hand's fingers as URDF or MJCF")
    e.add_argument("file", metavar="FILE", help="a hand file (TOML)")
    fmt = e.add_mutually_exclusive_group(required=True)
    fmt.add_argument("--urdf", action="store_true", help="URDF (Pinocchio, ROS)")
    fmt.add_argument("--mjcf", action="store_true", help="MJCF (MuJoCo)")
    e.add_argument("--out", metavar="PATH", help="the file to write (default: stdout)")
    e.add_argument("--overwrite", action="store_true", help="replace an existing file")
    e.set_defaults(func=cmd_export)
