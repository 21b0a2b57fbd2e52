"""The values of a hand file, checked before `tripfinger derive` derives anything: every
default the runtime would refuse in a configuration (NaN or infinite numbers, zero or
negative lengths, masses, radii and stiffness, inertias that are not physical, a mass centre
off its link; tripfinger.config.params.check_constraint, the rules of the manifest's parameter
constraints) and the hand's size (at most MAX_FINGERS fingers of at most MAX_JOINTS joints:
the derivation's time grows steeply with both).

Without this a bad value is derived for a minute and refused only at `simulate --model`.
The hand file's structure (keys, axes, faces) is derive/hand.py's to check; this module reads
only the Hand it returns and derive/parameters.py's block declarations.
"""
from __future__ import annotations

import math
from types import ModuleType
from typing import Any

from ..base.errors import ConfigError
from .params import _parse, check_constraint

MAX_FINGERS = 8
MAX_JOINTS = 8


def check_size(hand: Any) -> None:
    """At most MAX_FINGERS fingers, each with at most MAX_JOINTS joints."""
    if len(hand.fingers) > MAX_FINGERS:
        raise ConfigError(f"hand {hand.name!r}: {len(hand.fingers)} fingers; derive handles at "
                          f"most {MAX_FINGERS} (its time grows steeply with the fingers)")
    for f in hand.fingers:
        if f.dof > MAX_JOINTS:
            raise ConfigError(f"hand {hand.name!r}: finger {f.name!r} has {f.dof} joints; derive "
                              f"handles at most {MAX_JOINTS} per finger")


def check_hand(hand: Any, parameters: ModuleType, hand_error: type[Exception]) -> None:
    """Refuse (one ConfigError line naming the key and value) a hand whose size or default
    values the runtime would refuse. `parameters` is the derivation's parameters module
    (its block declarations), `hand_error` derive's HandError (a missing or misshapen value)."""
    check_size(hand)
    for f in hand.fingers:
        for i, q in enumerate(f.q0):
            if not math.isfinite(q):
                raise ConfigError(f"finger {f.name!r}.q0[{i}] = {q!r}: must be a finite number")
    try:
        layout = parameters.hand_parameters(hand).layout()
    except hand_error as exc:
        raise ConfigError(str(exc)) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"hand {hand.name!r}: a default value is not a number ({exc})") from None
    values = {b["name"]: _parse(b["name"], b["default"], b["shape"]) for b in layout}
    for b in layout:
        check_constraint(b["name"], values[b["name"]], b["constraint"], values)
