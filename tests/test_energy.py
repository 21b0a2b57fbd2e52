"""The energy identity of docs/model.md §7 and the constraint acceleration of §5, at random states."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import random_params, random_state, valid_state
from tripfinger.config.state import velocity_indices

N = 20


def _y(model, y, name):
    return float(y[model.outputs[name].slice][0])


@pytest.mark.parametrize("fingers", [3, 2])
def test_dE_dt_is_minus_dissipation_where_the_model_holds(fingers, model3, model2):
    """At random consistent states with 0 < Δr_j < r_j (so ξ_j, η_j > 0 and the dissipation
    D is positive, asserted first), dE/dt = ∇E·f equals −D to rounding: 1e-9·D, a bound that
    cannot go negative because D > 0 is checked before it is used."""
    model = model3 if fingers == 3 else model2
    rng = np.random.default_rng(21 + fingers)
    for _ in range(N):
        prm, x, p = valid_state(model, random_params(rng, fingers=fingers), rng)
        y = model.outputs_of(x, p)
        for f in model.fingers:
            assert 0 < _y(model, y, f"delta_r_{f}") < prm.finger(f).r
        assert np.abs(model.kinematics(x, p)["A"] @ x[velocity_indices(model)]).max() < 1e-12
        dE, D = _y(model, y, "dE_dt"), _y(model, y, "dissipation")
        assert D > 0
        assert abs(dE + D) <= 1e-9 * D


@pytest.mark.parametrize("fingers", [3, 2])
def test_dE_dt_with_constraint_power_at_inconsistent_states(fingers, model3, model2):
    """Where A v ≠ 0 the multipliers do work: dE/dt = −D − λᵀ A v, with λ and A v from the
    KKT terms (not the generated constraint_power). The bound 1e-9·(|D| + |λᵀAv|) is a sum of
    magnitudes, never negative; the λ term is checked to matter (≫ the bound)."""
    model = model3 if fingers == 3 else model2
    rng = np.random.default_rng(31 + fingers)
    iv = velocity_indices(model)
    terms = model.function("terms")
    for _ in range(N):
        prm, x, p = valid_state(model, random_params(rng, fingers=fingers), rng)
        x[iv] = rng.normal(0, 0.5, len(iv))
        t = {k: np.asarray(v).ravel() for k, v in terms.call({"x": x, "p": p}).items()
             if k in ("lambda", "Av")}
        y = model.outputs_of(x, p)
        dE, D = _y(model, y, "dE_dt"), _y(model, y, "dissipation")
        work = float(t["lambda"] @ t["Av"])
        bound = 1e-9 * (abs(D) + abs(work))
        assert abs(dE + D + work) <= bound
        assert abs(dE + D) > 1e3 * bound, "constraint power should not vanish here"
        assert _y(model, y, "constraint_power") == pytest.approx(-work, rel=1e-9)


@pytest.mark.parametrize("fingers", [3, 2])
def test_accelerations_satisfy_differentiated_constraints(fingers, model3, model2):
    """A v̇ + Ȧ v = −α A v, with Ȧ v checked by central differences of A·v along the flow."""
    model3 = model3 if fingers == 3 else model2
    rng = np.random.default_rng(9 + fingers)
    terms = model3.function("terms")
    iv = velocity_indices(model3)
    for _ in range(N):
        prm = random_params(rng, fingers=fingers)
        x, p = random_state(model3, prm, rng, consistent=False)
        t = {k: np.asarray(v) for k, v in terms.call({"x": x, "p": p}).items()}
        A, v = t["A"], x[iv]
        vdot = t["vdot"].ravel()
        lhs = A @ vdot + t["Adot_v"].ravel()
        np.testing.assert_allclose(lhs, -prm.block("model.alpha") * (A @ v), rtol=0,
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
