"""Notation: the state and generalized velocity as SymPy symbols.

Generalized velocity (docs/model.md §4): v = (q̇_i, q̇_m, q̇_t, ẋ, w), w the object's angular
velocity in the OBJECT frame (a quasi-velocity, Ṙ = R[w×]).

The orientation is held here as nine independent symbols R_ab (docs/model.md §5): generalized
forces on the rotation are directional derivatives along R[δθ×]. The generated code feeds
R from a unit quaternion in the state (see codegen.py); the state layout is

    q (all fingers) | x (3) | quat (4: w, x, y, z) | q̇ (all fingers) | ẋ (3) | w (3)
    | N̂_j (3 per finger, tahara controller only) | ∫dissipation (1)
    | σ_j (2 per finger, on a smooth surface only: derive/surface.py)
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from .hand import Hand


def _syms(prefix: str, n: int) -> list[sp.Symbol]:
    return [sp.Symbol(f"{prefix}{k + 1}", real=True) for k in range(n)]


@dataclass
class FingerState:
    q: sp.Matrix
    qd: sp.Matrix
    N_hat: sp.Matrix | None
    sigma: sp.Matrix | None = None     # surface contact coordinates (derive/surface.py)


@dataclass
class State:
    """Symbols of one hand's state; `fingers` in the hand's order."""

    fingers: dict[str, FingerState]
    x: sp.Matrix
    R: sp.Matrix
    xd: sp.Matrix
    w: sp.Matrix

    @property
    def q_all(self) -> list[sp.Symbol]:
        return [s for f in self.fingers.values() for s in f.q]

    @property
    def qd_all(self) -> list[sp.Symbol]:
        return [s for f in self.fingers.values() for s in f.qd]

    @property
    def v(self) -> sp.Matrix:
        """The generalized velocity v = (q̇_j..., ẋ, w)."""
        return sp.Matrix(self.qd_all + list(self.xd) + list(self.w))

    @property
    def config(self) -> list[sp.Symbol]:
        return self.q_all + list(self.x) + list(self.R)


def make_state(hand: Hand) -> State:
    fingers = {}
    for f in hand.fingers:
        n = f.dof
        N_hat = sp.Matrix(_syms(f"Nhat_{f.name}_", 3)) if hand.adaptive else None
        sigma = sp.Matrix(_syms(f"sigma_{f.name}_", 2)) if hand.curved else None
        fingers[f.name] = FingerState(sp.Matrix(_syms(f"q_{f.name}_", n)),
                                      sp.Matrix(_syms(f"qd_{f.name}_", n)), N_hat, sigma)
    R = sp.Matrix(3, 3, [sp.Symbol(f"R{i}{j}", real=True) for i in range(3) for j in range(3)])
    return State(fingers, sp.Matrix(_syms("x", 3)), R, sp.Matrix(_syms("xd", 3)),
                 sp.Matrix(_syms("w", 3)))


def skew(a) -> sp.Matrix:
    """[a×], the cross-product matrix (4)."""
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def gradient(expr, v: sp.Matrix) -> sp.Matrix:
    """∂expr/∂v as a 1 × len(v) row, entry i expr.diff(v_i) as Matrix.jacobian forms it.
    Memoised: the rolling rows (A), the damping forces of both contact models and the grasp
    rows differentiate the same contact rates, once per derivation."""
    return sp.Matrix([_gradient(sp.sympify(expr), tuple(v))])


@functools.lru_cache(maxsize=4096)
def _gradient(expr: sp.Expr, v: tuple) -> tuple:
    return tuple(expr.diff(x) for x in v)


def time_derivative(expr, state: State):
    """d/dt of an expression of the configuration (q, x, R) along the velocities.

    Ṙ = R[w×] (4); q̇ and ẋ enter directly. Works elementwise on matrices.
    """
    Rdot = state.R * skew(state.w)
    pairs = list(zip(state.q_all, state.qd_all)) + list(zip(state.x, state.xd)) \
        + list(zip(list(state.R), list(Rdot)))

    def d(e):
        return sum((sp.diff(e, s) * sd for s, sd in pairs if e.has(s)), sp.Integer(0))

    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(d)
    return d(expr)


def rotation_force(V, state: State) -> sp.Matrix:
    """Generalized force components of a scalar V(R) on the quasi-velocity w.

    ∂V/∂θ_k = Σ_ab ∂V/∂R_ab (R[e_k×])_ab, the directional derivative along R[δθ×].
    """
    out = []
    for k in range(3):
        e = sp.zeros(3, 1)
        e[k] = 1
        dR = state.R * skew(e)
        out.append(sum((sp.diff(V, state.R[a, b]) * dR[a, b]
                        for a in range(3) for b in range(3) if dR[a, b] != 0), sp.Integer(0)))
    return sp.Matrix(out)
