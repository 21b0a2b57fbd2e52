"""The energy identity of docs/model.md §7 and the constraint acceleration of §5, at random states."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import random_params, random_state
from tripfinger.state import velocity_indices

N = 20


def _y(model, y, name):
    return float(y[model.outputs[name].slice][0])


@pytest.mark.parametrize("fingers", [3, 2])
def test_dE_dt_is_minus_dissipation(fingers, model3, model2):
    """dE/dt as E's gradient times the state derivative equals −dissipation (rel 1e-9) where
    A v = 0; where A v ≠ 0 the multipliers do work −λᵀ A v, and the identity needs it."""
    model = model3 if fingers == 3 else model2
    rng = np.random.default_rng(21 + fingers)
    for _ in range(N):
        prm = random_params(rng, fingers=fingers)
        x, p = random_state(model, prm, rng, consistent=True)
        y = model.outputs_of(x, p)
        dE, D = _y(model, y, "dE_dt"), _y(model, y, "dissipation")
        assert D > 0
        assert abs(dE + D) <= 1e-9 * D
        # Inconsistent velocities: the identity holds only with the constraint power.
        x_bad, _ = random_state(model, prm, rng, consistent=False)
        y = model.outputs_of(x_bad, p)
        dE, D, Pc = (_y(model, y, k) for k in ("dE_dt", "dissipation", "constraint_power"))
        assert abs(dE + D - Pc) <= 1e-9 * (D + abs(Pc))
        assert abs(dE + D) > 1e-6 * D, "constraint power should not vanish here"


def test_accelerations_satisfy_differentiated_constraints(model3):
    """A v̇ + Ȧ v = −α A v, with Ȧ v checked by central differences of A·v along the flow."""
    rng = np.random.default_rng(9)
    terms = model3.function("terms")
    iv = velocity_indices(model3)
    for _ in range(N):
        prm = random_params(rng)
        x, p = random_state(model3, prm, rng, consistent=False)
        t = {k: np.asarray(v) for k, v in terms.call({"x": x, "p": p}).items()}
        A, v = t["A"], x[iv]
        vdot = t["vdot"].ravel()
        lhs = A @ vdot + t["Adot_v"].ravel()
        np.testing.assert_allclose(lhs, -prm.alpha * (A @ v), rtol=0,
                                   atol=1e-9 * np.abs(A @ vdot).max())
        # Ȧ v independently: d/dt [A(config(t)) v] with v frozen, config moved along xdot.
        xdot = model3.c_rhs(x, p)
        h = 1e-6
        def Av_at(s):
            xs = x + s * xdot
            xs[iv] = v
            return model3.kinematics(xs, p)["A"] @ v
        fd = (Av_at(h) - Av_at(-h)) / (2 * h)
        # central differences: error ~h²·|d³(Av)/dt³| + rounding ~eps·|A v|/h; ~1e-6 relative
        np.testing.assert_allclose(t["Adot_v"].ravel(), fd, rtol=0,
                                   atol=1e-6 * np.abs(fd).max())
