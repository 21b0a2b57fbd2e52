"""The energy certificate, the paper's inequality (45) (docs/model.md §7).

E = K + P + V_g + φ + V_N must satisfy dE/dt = −dissipation ≤ 0 along every solution. With
∫dissipation integrated as a state, E(t) − E(0) + ∫dissipation = 0 up to the integration
error, so a run is certified when every output sample i satisfies the three rules

  balance   |E_i − E_0 + (D_i − D_0)| / s                  ≤ BALANCE_FACTOR · rtol
  increase  (E_i − min_{k<i} E_k) / s                      ≤ BALANCE_FACTOR · rtol
  drift     max_c |(A v)_c,i|                   [m/s]      ≤ DRIFT_FACTOR · (atol + rtol · V_i)

with D = ∫dissipation, s = |E_0| (1 if E_0 = 0), V_i = max(SPEED_FLOOR, max_{k≤i} |v|_k) the
running maximum of the speed floored at SPEED_FLOOR, and every value finite. The factors bound
how far a global error may grow beyond the local per-step tolerance over the ~10⁴–10⁵ steps of
a run; they were set from the measured Table I residuals (README, "The energy certificate")
with a margin of ≥ 10, and are not tuned per test.

One implementation, two callers: the run feeds `Monitor` chunk by chunk and stops at the
first violating sample; `certify` is the after-the-fact check of a whole series, a `Monitor`
fed in one chunk. Every rule is a function of the samples up to i only, so both find the same
first violation however the series is chunked.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

BALANCE_FACTOR = 100.0
DRIFT_FACTOR = 100.0
SPEED_FLOOR = 1e-3      # m/s: the floor of V_i in the drift rule (a run at rest keeps atol's scale)


@dataclass(frozen=True)
class Certificate:
    max_dE_dt: float              # max of dE/dt = ∇E·f along the run [W]
    balance_residual: float       # max |E − E0 + ∫dissipation| / |E0|
    max_energy_increase: float    # max E(t) − min_{s<t} E(s), relative to |E0|
    max_constraint_residual: float  # max |A v| [m/s]
    balance_tolerance: float      # BALANCE_FACTOR · rtol
    drift_tolerance: float        # the drift rule's tolerance at the last sample
    passed: bool                  # no sample broke a rule
    E0: float

    def to_dict(self) -> dict:
        return asdict(self)


def balance_tolerance(rtol: float) -> float:
    """Tolerance of the balance and increase rules (relative to |E(0)|)."""
    return BALANCE_FACTOR * rtol


def drift_tolerance(rtol: float, atol: float, v_max: float | np.ndarray) -> float | np.ndarray:
    """Tolerance of the drift rule for a running maximum speed v_max (floored at SPEED_FLOOR)."""
    return DRIFT_FACTOR * (atol + rtol * np.maximum(v_max, SPEED_FLOOR))


def tolerances(rtol: float, atol: float, v_max: float) -> tuple[float, float]:
    """(balance tolerance, drift tolerance) of a run with tolerances rtol, atol and max |v|."""
    return balance_tolerance(rtol), float(drift_tolerance(rtol, atol, v_max))


class Monitor:
    """The certificate's rules applied to a series fed chunk by chunk (each sample once)."""

    def __init__(self, rtol: float, atol: float):
        self.rtol, self.atol = rtol, atol
        self.n = 0                     # samples seen
        self.E0: float | None = None
        self.D0 = 0.0
        self.E_min = np.inf            # min of E over the samples seen
        self.v_max = 0.0               # max |v| over the samples seen
        self.first: tuple[int, str] | None = None   # first violation (index in the series)
        self.max_balance = self.max_increase = self.max_av = 0.0
        self.max_dE_dt = -np.inf
        self.finite = True

    def update(self, E: np.ndarray, dissipated: np.ndarray, Av: np.ndarray, speed: np.ndarray,
               dE_dt: np.ndarray | None = None) -> tuple[int, str] | None:
        """Index (within this chunk) and description of the first violating sample, if any.

        Av is samples × constraints (or one value per sample)."""
        E = np.asarray(E, dtype=float)
        if not len(E):
            return None
        if self.E0 is None:
            self.E0, self.D0 = float(E[0]), float(dissipated[0])
        scale = abs(self.E0) if self.E0 != 0 else 1.0
        balance = np.abs(E - self.E0 + (np.asarray(dissipated) - self.D0)) / scale
        before = np.minimum.accumulate(np.concatenate([[self.E_min], E]))[:-1]
        increase = np.where(np.isfinite(before), E - before, 0.0) / scale
        increase[~np.isfinite(E)] = np.nan
        av = np.abs(np.asarray(Av, dtype=float)).reshape(len(E), -1).max(axis=1)
        v_run = np.maximum.accumulate(np.concatenate([[self.v_max], np.asarray(speed)]))[1:]
        bal_tol = balance_tolerance(self.rtol)
        drift_tol = drift_tolerance(self.rtol, self.atol, v_run)
        hit = None
        for vals, tol, what in ((balance, bal_tol, "energy balance residual"),
                                (increase, bal_tol, "energy increase"),
                                (av, drift_tol, "constraint residual |A v|")):
            bad = np.flatnonzero(~(vals <= tol))       # NaN counts as a violation
            if bad.size and (hit is None or bad[0] < hit[0]):
                i = int(bad[0])
                t = float(np.broadcast_to(tol, vals.shape)[i])
                hit = (i, f"{what} {vals[i]:.3g} > {t:.3g}")
        self._record(E, balance, increase, av, v_run, dE_dt, hit)
        return hit

    def _record(self, E, balance, increase, av, v_run, dE_dt, hit) -> None:
        # the reported maxima propagate NaN (a NaN anywhere shows); E_min and v_max skip it
        self.finite &= bool(np.all(np.isfinite(E)))
        self.max_balance = float(np.maximum(self.max_balance, np.max(balance)))
        self.max_increase = float(np.maximum(self.max_increase, np.max(increase)))
        self.max_av = float(np.maximum(self.max_av, np.max(av)))
        if dE_dt is not None:
            self.max_dE_dt = float(np.maximum(self.max_dE_dt, np.max(dE_dt)))
        self.E_min = float(np.nanmin(E, initial=self.E_min))
        self.v_max = float(np.nanmax(v_run, initial=self.v_max))
        if hit is not None and self.first is None:
            self.first = (self.n + hit[0], hit[1])
        self.n += len(E)

    def certificate(self) -> Certificate:
        """The certificate of everything fed so far (failed if nothing was fed)."""
        bal_tol, drift_tol = tolerances(self.rtol, self.atol, self.v_max)
        passed = self.n > 0 and self.first is None and self.finite
        return Certificate(max_dE_dt=float(self.max_dE_dt) if self.n else float("nan"),
                           balance_residual=self.max_balance,
                           max_energy_increase=self.max_increase,
                           max_constraint_residual=self.max_av, balance_tolerance=bal_tol,
                           drift_tolerance=drift_tol, passed=bool(passed),
                           E0=float(self.E0) if self.E0 is not None else float("nan"))


def certify(E: np.ndarray, dE_dt: np.ndarray, dissipated: np.ndarray, Av: np.ndarray,
            speed: np.ndarray, rtol: float, atol: float) -> Certificate:
    """The after-the-fact check of a whole series: a Monitor fed in one chunk."""
    m = Monitor(rtol, atol)
    m.update(E, dissipated, Av, speed, dE_dt)
    return m.certificate()


def first_violation(E: np.ndarray, dissipated: np.ndarray, Av: np.ndarray, speed: np.ndarray,
                    rtol: float, atol: float) -> tuple[int, str] | None:
    """Index and description of the first sample of a whole series that breaks a rule."""
    m = Monitor(rtol, atol)
    m.update(E, dissipated, Av, speed)
    return m.first
