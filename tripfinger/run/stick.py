"""A Coulomb-contact state seen through the rolling model.

While every contact sticks, the Coulomb model's equations are the rolling model's: the
rolling rows hold and λ is the static force (docs/model.md §15; tests/test_coulomb.py checks
the two right-hand sides agree). The analyses that linearise or project a state (stability,
tune, spin's start) therefore take an all-stick Coulomb sample to the rolling model: its
state is the Coulomb state without the friction-work entries, its parameter vector the same
parameters without the mode inputs. A sample where a contact is separated is taken as it
is, to the Coulomb model with its mode inputs set to the sample's modes (`linear_view`): there
the separated contacts' rows are released and they exert nothing. A sample where a contact
slips is refused with one line naming the finger: its friction force −μ_k f u/|u| has no
derivative at u = 0, the rest every equilibrium of the analyses needs.
"""
from __future__ import annotations

import numpy as np

from ..base.errors import ConfigError
from ..compiled.model import Model, load
from ..config.params import Params, pack
from .modes import (SEPARATED, SLIP, STICK, cone, mode_input_offsets, mode_offsets,
                    modes_at, with_modes)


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


def refuse_slip(modes: dict[str, str], t: float, what: str) -> None:
    """Refuse a sample where a contact slips (no smooth linearisation at rest)."""
    slipping = [f for f, m in modes.items() if m == "slip"]
    if slipping:
        raise ConfigError(f"{what}: at t = {t:.6g} s {', '.join(f + ' slips' for f in slipping)}"
                          "; the kinetic friction force "
                          "−μ_k f u/|u| has no derivative at rest (u = 0), so a slipping sample "
                          "is not linearised; choose another --time (a sample where the "
                          "contacts stick or are separated)")


def modes_hold(model: Model, x: np.ndarray, p: np.ndarray) -> dict[str, dict]:
    """Whether each contact's mode input at p is consistent at state x (an equilibrium found
    with the modes held): a sticking contact presses (f_j > 0) inside its static cone
    (|λ_j| ≤ μ_s f_j), a separated one does not penetrate (Δr_j ≤ 0). Per finger: the mode,
    `holds`, and the numbers it was judged by."""
    y = model.outputs_of(x, p)
    mu_static = mode_input_offsets(model, "mu_static")
    out: dict[str, dict] = {}
    for f, i in mode_offsets(model).items():
        mode = int(round(float(p[i])))
        if mode == STICK:
            lam_j, limit = cone(model, y, p, f)
            lam = float(np.linalg.norm(lam_j))
            f_n, mu = float(y[model.outputs[f"f_law_{f}"].offset]), float(p[mu_static[f]])
            out[f] = {"mode": "stick", "holds": bool(f_n > 0 and lam <= limit),
                      "normal_force_N": f_n, "tangential_force_N": lam, "mu_static": mu}
        elif mode == SEPARATED:
            dr = float(y[model.outputs[f"delta_r_{f}"].offset])
            out[f] = {"mode": "separated", "holds": bool(dr <= 0), "delta_r_m": dr}
        else:
            assert mode == SLIP
            out[f] = {"mode": "slip", "holds": False}
    return out


def _rolling(params: Params, coulomb: Model, x: np.ndarray) -> tuple[Model, np.ndarray,
                                                                      np.ndarray]:
    rolling = load(params.model, "rolling")
    return rolling, rolling_state(coulomb, rolling, x), pack(params, rolling.manifest)


def rolling_view(params: Params, coulomb: Model, x: np.ndarray, y: np.ndarray, t: float,
                 what: str) -> tuple[Model, np.ndarray, np.ndarray, dict[str, str]]:
    """(rolling model, its state, its parameter vector, the modes) of an all-stick Coulomb
    sample (x, y) at time t; ConfigError naming the finger otherwise."""
    modes = modes_at(coulomb, y)
    require_all_stick(modes, t, what)
    return (*_rolling(params, coulomb, x), modes)


def linear_view(params: Params, coulomb: Model, x: np.ndarray, y: np.ndarray, t: float,
                what: str) -> tuple[Model, np.ndarray, np.ndarray, dict[str, str]]:
    """(model, state, parameter vector, modes) to linearise a Coulomb sample in its modes:
    the rolling view where every contact sticks; where one is separated, the Coulomb model
    itself with its mode inputs set to the sample's (those contacts' rows released);
    ConfigError naming the finger where one slips."""
    modes = modes_at(coulomb, y)
    refuse_slip(modes, t, what)
    if all(m == "stick" for m in modes.values()):
        return (*_rolling(params, coulomb, x), modes)
    p = with_modes(coulomb, pack(params, coulomb.manifest), modes)
    return coulomb, np.array(x, dtype=float), p, modes
