"""Checked configuration values: numbers, vectors, matrices and their constraints.

Each checker takes the configuration key it reads and raises ConfigError naming the key, the
value and what is allowed (one line). Units are the caller's (SI throughout).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ConfigError

Vec = tuple[float, ...]
Mat = tuple[tuple[float, ...], ...]


def _fmt(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 80 else s[:77] + "..."


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a number")
    x = float(v)
    if not math.isfinite(x):
        raise ConfigError(f"{key} = {_fmt(v)}: must be a finite number")
    return x


def _vector(key: str, v: Any, n: int) -> Vec:
    if not isinstance(v, (list, tuple, np.ndarray)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a list of {n} numbers")
    if len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected {n} numbers, got {len(v)}")
    return tuple(_number(f"{key}[{i}]", x) for i, x in enumerate(v))


def _matrix(key: str, v: Any, n: int) -> Mat:
    """An n×n matrix, given in full or as its diagonal."""
    if isinstance(v, (list, tuple, np.ndarray)) and len(v) == n and all(
            not isinstance(x, (list, tuple, np.ndarray)) for x in v):
        d = _vector(key, v, n)
        return tuple(tuple(d[i] if i == j else 0.0 for j in range(n)) for i in range(n))
    if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected a {n}x{n} matrix or its {n} diagonal "
                          "entries")
    return tuple(_vector(f"{key}[{i}]", row, n) for i, row in enumerate(v))


def _positive(key: str, x: float) -> float:
    if not x > 0:
        raise ConfigError(f"{key} = {x!r}: must be > 0")
    return x


def _nonnegative(key: str, x: float) -> float:
    if not x >= 0:
        raise ConfigError(f"{key} = {x!r}: must be >= 0 (zero switches it off)")
    return x


def _symmetric(key: str, M: Mat) -> np.ndarray:
    A = np.array(M)
    if not np.allclose(A, A.T, rtol=1e-12, atol=1e-15 * max(1.0, np.abs(A).max())):
        raise ConfigError(f"{key} = {_fmt(M)}: must be symmetric")
    return A


def _spd(key: str, M: Mat, semi: bool = False) -> None:
    A = _symmetric(key, M)
    ev = np.linalg.eigvalsh(A)
    scale = max(np.abs(ev).max(), 1e-300)
    if semi and ev.min() < -1e-12 * scale:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive semi-definite (smallest "
                          f"eigenvalue {ev.min():.3g})")
    if not semi and not ev.min() > 0:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive definite (smallest "
                          f"eigenvalue {ev.min():.3g})")


def _inertia(key: str, M: Mat) -> None:
    _spd(key, M)
    a, b, c = np.sort(np.linalg.eigvalsh(np.array(M)))
    if a + b < c * (1 - 1e-9):
        raise ConfigError(f"{key} = {_fmt(M)}: principal moments {a:.3g}, {b:.3g}, {c:.3g} break "
                          "the triangle inequality (no rigid body has them)")



def _unit_vector(key: str, v: Vec) -> None:
    norm = float(np.linalg.norm(v))
    if abs(norm - 1) > 1e-9:
        raise ConfigError(f"{key} = {_fmt(v)}: must be a unit vector (|v| = {norm:.12g})")


def _fingers_word(n: int) -> str:
    return {2: "two", 3: "three", 4: "four", 5: "five"}.get(n, str(n))
