"""Three backends agree: SymPy (lambdify), the CasADi interpreter and the compiled library.

SymPy evaluates the derived expressions directly (Ȧ·v by SymPy's own time derivative of
A·v, independent of CasADi's directional derivative); CasADi's interpreter runs the SX
graph that was code-generated; the compiled library is that graph as C.
"""
from __future__ import annotations

import sys

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from conftest import random_params, random_state
from tripfinger.config.state import R_from_quat

sys.setrecursionlimit(100000)
N = 20


@pytest.fixture(scope="module")
def derived():
    from derive.codegen import Generated
    from derive.equations import build
    from derive.hand import shipped
    from derive.state import time_derivative
    m = build(shipped("three_finger"))
    gen = Generated(m)
    s = m.s
    args = list(s.q_all) + list(s.x) + list(s.R) + list(s.qd_all) + list(s.xd) + list(s.w) \
        + [n for f in s.fingers.values() for n in f.N_hat] + list(m.P.symbols)
    Av = m.A * s.v
    exprs = {
        "H": m.H_blocks[:3], "A": m.A, "bias": m.bias, "F": m.F,
        "Adot_v": time_derivative(Av, s),
    }
    lam = {k: sp.lambdify(args, v, modules="numpy", cse=True) for k, v in exprs.items()}
    interp = ca.Function("terms_sx", [gen.xs, gen.ps],
                         [*gen.H[:3], gen.A, gen.cv(m.bias), gen.F, gen.Adot_v, gen.xdot])
    return m, lam, interp


def _sympy_args(model, x, p):
    st = model.state
    R = R_from_quat(x[st["object.quat"].slice])
    parts = [x[st[f"{f}.q"].slice] for f in model.fingers] + [x[st["object.x"].slice], R.ravel()]
    parts += [x[st[f"{f}.qd"].slice] for f in model.fingers]
    parts += [x[st["object.xd"].slice], x[st["object.w"].slice]]
    parts += [x[st[f"{f}.N_hat"].slice] for f in model.fingers]
    return list(np.concatenate(parts)) + list(p)


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def test_sympy_casadi_compiled_agree(model3, derived):
    m, lam, interp = derived
    rng = np.random.default_rng(3)
    compiled = model3.function("terms")
    for _ in range(N):
        prm = random_params(rng)
        x, p = random_state(model3, prm, rng, consistent=False)
        a = _sympy_args(model3, x, p)
        sym = {k: f(*a) for k, f in lam.items()}
        it = [np.asarray(v) for v in interp(x, p)]
        c = {k: np.asarray(v) for k, v in compiled.call({"x": x, "p": p}).items()}
        for j, f in enumerate(model3.fingers):
            assert _rel(it[j], sym["H"][j]) < 1e-10
            assert _rel(c[f"H_{f}"], sym["H"][j]) < 1e-10
        for k, i in (("A", 3), ("bias", 4), ("F", 5), ("Adot_v", 6)):
            ref = np.asarray(sym[k], float).reshape(it[i].shape)
            assert _rel(it[i], ref) < 1e-10, k
            assert _rel(c[k].reshape(it[i].shape), ref) < 1e-10, k


def test_compiled_rhs_matches_interpreter(model3, derived):
    m, lam, interp = derived
    rng = np.random.default_rng(5)
    for _ in range(N):
        prm = random_params(rng)
        x, p = random_state(model3, prm, rng)
        ref = np.asarray(interp(x, p)[7]).ravel()
        assert _rel(model3.c_rhs(x, p), ref) < 1e-12
        assert _rel(np.asarray(model3.function("rhs")(x, p)).ravel(), ref) < 1e-12
