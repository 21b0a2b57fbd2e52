"""A Coulomb-contact state seen through the rolling model.

While every contact sticks, the Coulomb model's equations are the rolling model's: the
rolling rows hold and λ is the static force (docs/model.md §15; tests/test_coulomb.py checks
the two right-hand sides agree). The analyses that linearise or project a state (stability,
tune, spin's start) therefore take an all-stick Coulomb sample to the rolling model: its
state is the Coulomb state without the friction-work entries, its parameter vector the same
parameters without the mode inputs. A sample where a contact slips or is separated has no
such view and is refused with one line naming the finger.
"""
from __future__ import annotations

import numpy as np

from ..base.errors import ConfigError
from ..compiled.model import Model, load
from ..config.params import Params, pack
from .modes import modes_at


def rolling_state(coulomb: Model, rolling: Model, x: np.ndarray) -> np.ndarray:
    """The rolling model's state of a Coulomb state: every block of the rolling layout, by
    name (the Coulomb state adds the friction work of each contact)."""
    out = np.empty(rolling.nx)
    for name, slot in rolling.state.items():
        out[slot.slice] = x[coulomb.state[name].slice]
    return out


def with_rolling_state(coulomb: Model, rolling: Model, x_coulomb: np.ndarray,
                       x_rolling: np.ndarray) -> np.ndarray:
    """A copy of the Coulomb state with the rolling blocks replaced by x_rolling's (the
    friction-work entries kept)."""
    out = np.array(x_coulomb, dtype=float)
    for name, slot in rolling.state.items():
        out[coulomb.state[name].slice] = x_rolling[slot.slice]
    return out


def require_all_stick(modes: dict[str, str], t: float, what: str) -> None:
    """Refuse a sample where any contact slips or is separated (no rolling view)."""
    moving = {f: m for f, m in modes.items() if m != "stick"}
    if moving:
        told = ", ".join(f"{f} {m}s" if m == "slip" else f"{f} is {m}" for f, m in moving.items())
        raise ConfigError(f"{what}: at t = {t:.6g} s {told}; with contact.model = \"coulomb\" "
                          "it analyses samples where every contact sticks (there the equations "
                          "are the rolling model's); choose another --time or a grasp that "
                          "holds")


def rolling_view(params: Params, coulomb: Model, x: np.ndarray, y: np.ndarray, t: float,
                 what: str) -> tuple[Model, np.ndarray, np.ndarray, dict[str, str]]:
    """(rolling model, its state, its parameter vector, the modes) of an all-stick Coulomb
    sample (x, y) at time t; ConfigError naming the finger otherwise."""
    modes = modes_at(coulomb, y)
    require_all_stick(modes, t, what)
    rolling = load(params.model, "rolling")
    return rolling, rolling_state(coulomb, rolling, x), pack(params, rolling.manifest), modes
