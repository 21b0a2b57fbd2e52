"""The energy certificate, the paper's inequality (45) (docs/model.md §7).

E = K + P + V_g + φ + V_N must satisfy dE/dt = −dissipation ≤ 0 along every solution. With
∫dissipation integrated as a state, E(t) − E(0) + ∫₀ᵗ dissipation = 0 up to the integration
error, so a run is certified when, at every output sample,

  balance  |E(t) − E(0) + ∫dissipation| / E(0)          ≤ BALANCE_FACTOR · rtol
  monotone E(t) − min_{s<t} E(s)           over E(0)     ≤ BALANCE_FACTOR · rtol
  drift    |A v| (rolling-constraint residual, m/s)      ≤ DRIFT_FACTOR · (atol + rtol·|v|max)

The factors bound how far a global error may grow beyond the local per-step tolerance over
the ~10⁴–10⁵ steps of a run; they were set from the measured Table I residuals (README,
"Energy certificate") with a margin of ≥ 10, and are not tuned per test.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

BALANCE_FACTOR = 100.0
DRIFT_FACTOR = 100.0


@dataclass(frozen=True)
class Certificate:
    max_dE_dt: float              # max of dE/dt = ∇E·f along the run [W]
    balance_residual: float       # max |E − E0 + ∫dissipation| / E0
    max_energy_increase: float    # max E(t) − min_{s<t} E(s), relative to E0
    max_constraint_residual: float  # max |A v| [m/s]
    balance_tolerance: float
    drift_tolerance: float
    passed: bool
    E0: float

    def to_dict(self) -> dict:
        return asdict(self)


def tolerances(rtol: float, atol: float, v_max: float) -> tuple[float, float]:
    return BALANCE_FACTOR * rtol, DRIFT_FACTOR * (atol + rtol * max(v_max, 1e-3))


def series(E: np.ndarray, dissipated: np.ndarray, E0: float) -> tuple[np.ndarray, np.ndarray]:
    """Balance residual and energy increase over the running minimum, both relative to E0."""
    scale = abs(E0) if E0 != 0 else 1.0
    balance = np.abs(E - E0 + (dissipated - dissipated[0])) / scale
    increase = (E - np.minimum.accumulate(E)) / scale
    return balance, increase


def _first_hit(balance: np.ndarray, increase: np.ndarray, av: np.ndarray, balance_tol: float,
               drift_tol: float) -> tuple[int, str] | None:
    """Index and description of the first sample over a tolerance (or non-finite)."""
    first = None
    for vals, tol, what in ((balance, balance_tol, "energy balance residual"),
                            (increase, balance_tol, "energy increase"),
                            (av, drift_tol, "constraint residual |A v|")):
        hits = np.flatnonzero((vals > tol) | ~np.isfinite(vals))
        if hits.size and (first is None or hits[0] < first[0]):
            first = (int(hits[0]), f"{what} {vals[hits[0]]:.3g} > {tol:.3g}")
    return first


def first_violation(E: np.ndarray, dissipated: np.ndarray, Av: np.ndarray, E0: float,
                    balance_tol: float, drift_tol: float) -> tuple[int, str] | None:
    """Index and description of the first sample that breaks the certificate, if any."""
    balance, increase = series(E, dissipated, E0)
    av = np.abs(Av).max(axis=1) if Av.ndim == 2 else np.abs(Av)
    return _first_hit(balance, increase, av, balance_tol, drift_tol)


def certify(E: np.ndarray, dE_dt: np.ndarray, dissipated: np.ndarray, Av: np.ndarray,
            balance_tol: float, drift_tol: float) -> Certificate:
    E0 = float(E[0])
    balance, increase = series(E, dissipated, E0)
    av = float(np.abs(Av).max()) if Av.size else 0.0
    ok = bool(balance.max() <= balance_tol and increase.max() <= balance_tol
              and av <= drift_tol and np.all(np.isfinite(E)))
    return Certificate(max_dE_dt=float(dE_dt.max()), balance_residual=float(balance.max()),
                       max_energy_increase=float(increase.max()), max_constraint_residual=av,
                       balance_tolerance=balance_tol, drift_tolerance=drift_tol, passed=ok,
                       E0=E0)


class Monitor:
    """The certificate checked chunk by chunk as a run goes (each sample looked at once)."""

    def __init__(self, rtol: float, atol: float):
        self.rtol, self.atol = rtol, atol
        self.E0: float | None = None
        self.D0 = 0.0
        self.E_min = np.inf
        self.v_max = 0.0

    def update(self, E: np.ndarray, dissipated: np.ndarray, Av: np.ndarray,
               speed: np.ndarray) -> tuple[int, str] | None:
        """Index (within this chunk) and description of the first violating sample, if any."""
        if not len(E):
            return None
        if self.E0 is None:
            self.E0, self.D0 = float(E[0]), float(dissipated[0])
        self.v_max = max(self.v_max, float(np.max(speed)))
        bal_tol, drift_tol = tolerances(self.rtol, self.atol, self.v_max)
        scale = abs(self.E0) if self.E0 != 0 else 1.0
        balance = np.abs(E - self.E0 + (dissipated - self.D0)) / scale
        running = np.minimum.accumulate(np.concatenate([[self.E_min], E]))[:-1]
        increase = np.maximum(E - running, 0.0) / scale
        increase[~np.isfinite(running)] = 0.0
        av = np.abs(Av).max(axis=1)
        self.E_min = float(min(self.E_min, np.min(E)))
        return _first_hit(balance, increase, av, bal_tol, drift_tol)
