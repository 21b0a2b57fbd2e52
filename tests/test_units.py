"""Units from dimensions (docs/model.md §3): the manifest's units are checked against
the generated equations themselves by a change of the unit system.

If every declared unit is right, measuring lengths, masses and times in other units (scale
factors L, M, T) maps every parameter and state block by L^a M^b T^c of its unit, and then
every output and the state derivative must come out scaled by the factor of its own unit.
One wrong label (ξ's coefficient as N·s/m², N̂_j as dimensionless, Γ_N as N·m·rad, ...) makes
the scaled model a different model, and the outputs disagree at order one.
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import random_state
from tripfinger.config import params as tp

BASE = {"m": (1, 0, 0), "kg": (0, 1, 0), "s": (0, 0, 1), "N": (1, 1, -2), "J": (2, 1, -2),
        "W": (2, 1, -3), "rad": (0, 0, 0), "1": (0, 0, 0)}
L, M, T = 7.0, 3.0, 0.2   # not powers of 2, so a wrong exponent cannot cancel in rounding


def dims(unit: str) -> np.ndarray:
    """Exponents of (m, kg, s) of a unit like "N m s/rad", "kg m^2", "N s/m^3", "" (none)."""
    num, _, den = unit.partition("/")
    out = np.zeros(3)
    for part, sign in ((num, 1), (den, -1)):
        for tok in part.split():
            base, _, exp = tok.partition("^")
            out += sign * (int(exp) if exp else 1) * np.array(BASE[base])
    return out


def factor(unit: str) -> float:
    a, b, c = dims(unit)
    return L**a * M**b * T**c


def test_dims_parser():
    assert list(dims("N m s/rad")) == [2, 1, -1]
    assert list(dims("N s/m^3")) == [-2, 1, -1]
    assert list(dims("")) == [0, 0, 0] and list(dims("1/s")) == [0, 0, -1]


def _scale(vec: np.ndarray, layout: list[dict]) -> np.ndarray:
    out = vec.copy()
    for b in layout:
        out[b["offset"]:b["offset"] + b["size"]] *= factor(b["unit"])
    return out


@pytest.mark.parametrize("name", ["three_finger", "two_finger"])
def test_outputs_scale_with_their_units(name, model3, model2):
    """Outputs (energies, powers, forces, torques, ΔD∞, ...) and ẋ at scaled parameters and
    states equal the unscaled ones times their unit's factor, to 1e-12 relative (rounding of a
    few hundred operations); |v| ("mixed": rad/s and m/s in one norm) is skipped."""
    model = model3 if name == "three_finger" else model2
    rng = np.random.default_rng(13)
    P = tp.from_dict({"fingers": 3 if name == "three_finger" else 2,
                      "model": {"gravity": [0.5, -1.0, -9.81]}})
    state, outs = model.manifest["state"]["layout"], model.manifest["outputs"]["layout"]
    for _ in range(5):
        x, p = random_state(model, P, rng, consistent=False)
        y, xdot = model.outputs_of(x, p), model.c_rhs(x, p)
        xs, ps = _scale(x, state), _scale(p, model.manifest["parameters"]["layout"])
        y_s, xdot_s = model.outputs_of(xs, ps), model.c_rhs(xs, ps)
        for b in outs:
            if b["unit"] == "mixed":
                continue
            sl = slice(b["offset"], b["offset"] + b["size"])
            want = y[sl] * factor(b["unit"])
            scale = max(np.abs(want).max(), 1e-300)
            assert np.abs(y_s[sl] - want).max() <= 1e-12 * scale, (b["name"], b["unit"])
        for b in state:
            sl = slice(b["offset"], b["offset"] + b["size"])
            want = xdot[sl] * factor(b["unit"]) / T     # d/dt: one more 1/s
            scale = max(np.abs(want).max(), 1e-300)
            assert np.abs(xdot_s[sl] - want).max() <= 1e-12 * scale, (b["name"], b["unit"])


def test_a_wrong_unit_label_is_caught(model3):
    """The check above fails for the paper's printed unit of ξ's coefficient (N·s/m²)."""
    rng = np.random.default_rng(1)
    P = tp.table1()
    layout = [dict(b) for b in model3.manifest["parameters"]["layout"]]
    for b in layout:
        if b["name"].endswith(".xi"):
            b["unit"] = "N s/m^2"
    x, p = random_state(model3, P, rng, consistent=False)
    y = model3.outputs_of(x, p)
    y_s = model3.outputs_of(_scale(x, model3.manifest["state"]["layout"]), _scale(p, layout))
    d = model3.outputs["dissipation"].offset
    assert abs(y_s[d] - y[d] * factor("W")) > 1e-3 * abs(y[d] * factor("W"))
