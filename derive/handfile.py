"""Write a hand as a format-2 hand file (general chains, derive/chain.py).

A format-1 finger's link parameters (l, lg, m, I1..In, root) become its chain's numbers;
every other default (r, k, xi, eta, C, Gamma_N, face_*, q0) and the [object], [control] and
[model] tables are written as they were. `tripfinger hand convert` prints it; an importer
(derive/importer.py) writes the same for a URDF or MJCF hand.
"""
from __future__ import annotations

from typing import Any

from .chain import Chain, chain_toml, from_format1
from .hand import BOX_FACES, Finger, Hand

LINK_KEYS = ("l", "lg", "m")


def finger_chain(f: Finger) -> Chain:
    """The finger's chain: its own (format 2) or its format-1 links with their defaults."""
    if f.chain is not None:
        return f.chain
    return from_format1(f.joints, f.link_axis, f.root, f.defaults)


def _value(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def _is_link_key(f: Finger, key: str) -> bool:
    return f.chain is None and (key in LINK_KEYS or (
        key.startswith("I") and key[1:].isdigit() and 1 <= int(key[1:]) <= f.n_links))


def hand_toml(hand: Hand, face_names: dict[str, str], header: str = "") -> str:
    """The format-2 hand file of `hand`; `face_names[finger]` is the face each touches."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += ["format = 2", f'name = "{hand.name}"', f'controller = "{hand.controller}"']
    if hand.polyhedral:
        max_edges = next(f.face.max_edges for f in hand.fingers)  # type: ignore[union-attr]
        lines += ['object_shape = "polyhedron"', f"max_edges = {max_edges}"]
    for f in hand.fingers:
        lines += ["", "[[finger]]", f'name = "{f.name}"', f'face = "{face_names[f.name]}"']
        for k, v in f.defaults.items():
            if not _is_link_key(f, k):
                lines.append(f"{k} = {_value(v)}")
        lines.append(f"q0 = {_value(list(f.q0))}")
        lines += chain_toml(finger_chain(f))
    for sec in ("object", "control", "model"):
        lines += ["", f"[{sec}]"] + [f"{k} = {_value(v)}" for k, v in hand.defaults[sec].items()]
    return "\n".join(lines) + "\n"


def box_face_names(hand: Hand) -> dict[str, str]:
    """Each finger's face by the name a hand file gives it."""
    names = {face: name for name, face in BOX_FACES.items()}
    return {f.name: getattr(f.face, "name", None) or names[f.face] for f in hand.fingers}
