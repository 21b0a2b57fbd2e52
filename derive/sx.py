"""SymPy expressions into CasADi SX, and the SX pieces of the right-hand side: R from the
state's quaternion, the quaternion's rate, and the Cholesky factor and solve that the KKT
system of docs/model.md §5 uses on each block of M.

The walker is memoised and raises on any SymPy node it does not know, so a missing
translation fails loudly instead of producing wrong C.
"""
from __future__ import annotations

import math

import casadi as ca
import sympy as sp

from .friction import ramp


class SympyToCasadi:
    """Memoised SymPy → CasADi SX walker; unknown nodes raise (no silent NaN)."""

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self.memo: dict[sp.Basic, ca.SX] = dict(symbols)

    def __call__(self, e):
        if isinstance(e, sp.MatrixBase):
            out = ca.SX(e.rows, e.cols)
            for i in range(e.rows):
                for j in range(e.cols):
                    out[i, j] = self(e[i, j])
            return out
        if isinstance(e, (int, float)):
            return ca.SX(float(e))
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        out = self._convert(e)
        self.memo[e] = out
        return out

    def _convert(self, e):
        if e.is_Symbol:
            raise KeyError(f"unbound symbol {e}")
        if e.is_Integer or e.is_Rational or e.is_Float:
            return ca.SX(float(e))
        if e is sp.pi:
            return ca.SX(math.pi)
        if e.is_Add:
            args = [self(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out + a
            return out
        if e.is_Mul:
            args = [self(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if e.is_Pow:
            base, ex = e.args
            b = self(base)
            if not ex.is_number:   # a parameter exponent (derive/surface.py's shape)
                return ca.power(b, self(ex))
            if ex == 2:
                return b * b
            if ex == -1:
                return 1 / b
            if ex == sp.Rational(1, 2):
                return ca.sqrt(b)
            if ex == sp.Rational(-1, 2):
                return 1 / ca.sqrt(b)
            if ex.is_Integer and int(ex) > 0:
                out = b
                for _ in range(int(ex) - 1):
                    out = out * b
                return out
            if ex.is_Integer and int(ex) < 0:
                out = b
                for _ in range(-int(ex) - 1):
                    out = out * b
                return 1 / out
            raise NotImplementedError(f"power {e}")
        if isinstance(e, sp.sin):
            return ca.sin(self(e.args[0]))
        if isinstance(e, sp.cos):
            return ca.cos(self(e.args[0]))
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if isinstance(e, ramp):
            return ca.fmax(self(e.args[0]), 0)
        raise NotImplementedError(f"SymPy node {type(e).__name__} in {e}")


def quat_to_R(qw):
    """R(q) = R̃(q)/|q|², exactly orthogonal for any q ≠ 0; q = (w, x, y, z), body→world."""
    w, x, y, z = qw[0], qw[1], qw[2], qw[3]
    n2 = w * w + x * x + y * y + z * z
    R = ca.vertcat(
        ca.horzcat(w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z),
    )
    return R / n2


def quat_rate(qw, w_body, gain):
    """q̇ = ½ q ⊗ (0, w) plus a norm-restoring term gain·(1 − |q|²)·q (leaves R unchanged)."""
    a, b, c, d = qw[0], qw[1], qw[2], qw[3]
    p, q, r = w_body[0], w_body[1], w_body[2]
    prod = ca.vertcat(-b * p - c * q - d * r, a * p + c * r - d * q, a * q + d * p - b * r,
                      a * r + b * q - c * p) / 2
    return prod + gain * (1 - ca.dot(qw, qw)) * qw


def chol(Msx: ca.SX) -> ca.SX:
    """Lower Cholesky factor of a small symmetric positive-definite SX matrix."""
    n = Msx.shape[0]
    L = ca.SX(n, n)
    for j in range(n):
        s = Msx[j, j]
        for k in range(j):
            s = s - L[j, k] * L[j, k]
        L[j, j] = ca.sqrt(s)
        for i in range(j + 1, n):
            s = Msx[i, j]
            for k in range(j):
                s = s - L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


def chol_solve(L: ca.SX, B: ca.SX) -> ca.SX:
    """Solve (L Lᵀ) X = B by forward and back substitution."""
    n = L.shape[0]
    Y = ca.SX(n, B.shape[1])
    for i in range(n):
        s = B[i, :]
        for k in range(i):
            s = s - L[i, k] * Y[k, :]
        Y[i, :] = s / L[i, i]
    X = ca.SX(n, B.shape[1])
    for i in range(n - 1, -1, -1):
        s = Y[i, :]
        for k in range(i + 1, n):
            s = s - L[k, i] * X[k, :]
        X[i, :] = s / L[i, i]
    return X
