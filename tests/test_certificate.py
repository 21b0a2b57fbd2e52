"""The certificate's rules (45) on synthetic series, just above and just below each threshold,
through both callers of the one implementation: the run's chunked Monitor and `certify`.

The thresholds are written here as the README states them ("The energy certificate"):
balance and increase 100·rtol relative to |E(0)|, drift 100·(atol + rtol·max(1e-3, running
max |v|)). Margins of 1 ± 1e-6 around a threshold are far above rounding (1e-16 relative).
"""
from __future__ import annotations

import numpy as np
import pytest

from tripfinger.run import certificate as cert

RTOL, ATOL = 1e-8, 1e-10
BAL = 100 * RTOL                       # the README's balance / increase tolerance


def drift(v_run: float) -> float:
    """The README's drift tolerance for a running max speed v_run."""
    return 100 * (ATOL + RTOL * max(v_run, 1e-3))


def series(n: int = 12, E0: float = 2.0):
    """A clean run: E falls, ∫dissipation rises by the same amount, A v = 0, |v| = 0.5."""
    D = np.linspace(0.0, 0.3, n) + 0.7            # D starts at an offset: only changes count
    E = E0 - (D - D[0])
    return E, D, np.zeros((n, 6)), np.full(n, 0.5), -np.ones(n)


def both(E, D, Av, speed, dE=None, chunks=(5, 3)):
    """First violation found by a chunked Monitor, and the certificate of the whole series."""
    m = cert.Monitor(RTOL, ATOL)
    first, start = None, 0
    bounds = list(np.cumsum(chunks)) + [len(E)]
    for stop in bounds:
        hit = m.update(E[start:stop], D[start:stop], Av[start:stop], speed[start:stop])
        if hit is not None and first is None:
            first = (start + hit[0], hit[1])
        start = stop
    c = cert.certify(E, dE if dE is not None else np.zeros(len(E)), D, Av, speed, RTOL, ATOL)
    assert m.first == first == cert.first_violation(E, D, Av, speed, RTOL, ATOL) or \
        (m.first is None and first is None)
    assert c.passed == (first is None)
    return first, c


def test_tolerances_are_the_documented_functions():
    for rtol, atol, v in ((1e-8, 1e-10, 0.5), (1e-6, 1e-9, 2e-4), (3e-9, 0.0, 1e-3),
                          (1e-10, 1e-12, 0.0), (1e-7, 1e-11, 7.0)):
        b, d = cert.tolerances(rtol, atol, v)
        assert b == 100 * rtol
        assert d == 100 * (atol + rtol * max(v, 1e-3))
    assert cert.drift_tolerance(1e-8, 0.0, 0.0) == 100 * 1e-8 * 1e-3      # the floor


def test_clean_series_passes_and_reports_its_maxima():
    E, D, Av, v, dE = series()
    first, c = both(E, D, Av, v, dE)
    assert first is None and c.passed
    assert c.balance_residual <= 1e-15 and c.max_energy_increase == 0.0
    assert c.max_dE_dt == -1.0 and c.E0 == 2.0
    assert c.balance_tolerance == BAL and c.drift_tolerance == drift(0.5)


def _balance_case(factor: float):
    """E falls by the dissipation plus an extra e = factor·tol·|E0| from sample 7 on:
    energy is lost without being dissipated (no increase, only a balance error)."""
    E, D, Av, v, _ = series()
    E[7:] -= factor * BAL * abs(E[0])
    return E, D, Av, v


@pytest.mark.parametrize("factor", [1 - 1e-6, 1 + 1e-6])
def test_balance_residual_rule(factor):
    first, c = both(*_balance_case(factor))
    if factor < 1:
        assert first is None and c.passed
    else:
        assert first[0] == 7 and "energy balance residual" in first[1]
        assert not c.passed
    assert c.balance_residual == pytest.approx(factor * BAL, rel=1e-6)
    assert c.max_energy_increase == 0.0


@pytest.mark.parametrize("E0", [2.0, -3.0])
def test_balance_is_relative_to_abs_E0_and_signed_correctly(E0):
    """Energy that falls exactly as ∫dissipation rises is no error, however large the fall;
    the same fall with dissipation of the wrong sign is an error of twice the fall."""
    E, D, Av, v, _ = series(E0=E0)
    assert both(E, D, Av, v)[0] is None
    first, c = both(E, -D, Av, v)
    assert first is not None and first[0] == 1 and "balance" in first[1]
    assert c.balance_residual == pytest.approx(2 * 0.3 / abs(E0), rel=1e-12)


@pytest.mark.parametrize("factor", [1 - 1e-6, 1 + 1e-6])
def test_energy_increase_rule(factor):
    """At rest (E constant), E rises by factor·tol·|E0| at sample 9 while ∫dissipation falls
    by as much, so the balance stays exact and only the increase rule can see it."""
    n, E0 = 12, 4.0
    E, D = np.full(n, E0), np.zeros(n)
    e = factor * BAL * E0
    E[9:] += e
    D[9:] -= e
    first, c = both(E, D, np.zeros((n, 6)), np.full(n, 0.1))
    assert c.balance_residual <= 1e-15            # rounding of E0 + e − e
    assert (first is None) == (factor < 1)
    if first is not None:
        assert first[0] == 9 and "energy increase" in first[1]
    assert c.max_energy_increase == pytest.approx(factor * BAL, rel=1e-9)


@pytest.mark.parametrize("factor", [1 - 1e-6, 1 + 1e-6])
def test_increase_over_the_running_minimum(factor):
    """E falls to a minimum, then creeps back up in steps each far below tol: the rule measures
    from the running minimum, so the accumulated rise is what counts."""
    n = 30
    E = np.empty(n)
    E[:10] = np.linspace(1.0, 0.5, 10)
    rise = factor * BAL
    E[10:] = 0.5 + rise * np.linspace(0, 1, n - 10) ** 2     # ends at exactly 0.5 + rise
    D = -(E - E[0])                                          # the balance is exact throughout
    first, c = both(E, D, np.zeros((n, 6)), np.full(n, 0.1), chunks=(4, 11, 6))
    assert (first is None) == (factor < 1)
    if first is not None:
        assert first[0] == n - 1 and "energy increase" in first[1]
    assert c.max_energy_increase == pytest.approx(rise, rel=1e-9)


@pytest.mark.parametrize("factor", [1 - 1e-6, 1 + 1e-6])
@pytest.mark.parametrize("speed", [0.5, 2e-4])
def test_constraint_drift_rule_and_floor(factor, speed):
    """|A v| of factor·tol in one of the six rows at sample 4; below 1e-3 m/s the speed
    in the tolerance is the floor 1e-3."""
    E, D, Av, v, _ = series()
    v[:] = speed
    Av[4, 3] = -factor * drift(speed)
    first, c = both(E, D, Av, v)
    assert (first is None) == (factor < 1)
    if first is not None:
        assert first[0] == 4 and "constraint residual" in first[1]
    assert c.max_constraint_residual == pytest.approx(factor * drift(speed), rel=1e-12)
    assert c.drift_tolerance == drift(speed)


def test_drift_uses_the_running_max_speed():
    """A speed peak counts for later samples only: the same |A v| passes after the peak and
    fails before it."""
    E, D, Av, v, _ = series(n=10)
    v[:] = 0.01
    v[6] = 1.0
    level = 0.5 * (drift(0.01) + drift(1.0))
    Av[8, 0] = level                     # after the peak: allowed
    assert both(E, D, Av, v)[0] is None
    Av[3, 0] = level                     # before it: a violation
    first, c = both(E, D, Av, v)
    assert first[0] == 3 and not c.passed


@pytest.mark.parametrize("where", ["E", "D", "Av"])
def test_non_finite_values_fail(where):
    E, D, Av, v, _ = series()
    {"E": E, "D": D, "Av": Av[:, 2]}[where][5] = np.nan
    first, c = both(E, D, Av, v)
    assert first is not None and first[0] == 5 and not c.passed
    shown = c.max_constraint_residual if where == "Av" else c.balance_residual
    assert np.isnan(shown)                  # the reported maximum shows the NaN


def test_chunking_does_not_change_the_first_violation():
    rng = np.random.default_rng(5)
    n = 200
    for _ in range(20):
        E, D, Av = np.full(n, 2.0), np.zeros(n), np.zeros((n, 6))    # at rest: E flat
        v = rng.uniform(0, 2e-3, n)
        k = int(rng.integers(1, n))
        rule = rng.integers(3)
        if rule == 0:
            E[k:] -= 1.5 * BAL * 2.0
        elif rule == 1:
            E[k:] += 1.5 * BAL * 2.0
            D[k:] -= 1.5 * BAL * 2.0
        else:
            Av[k, rng.integers(6)] = 1.01 * drift(np.max(v[:k + 1]))
        whole = cert.first_violation(E, D, Av, v, RTOL, ATOL)
        assert whole is not None and whole[0] == k
        cuts = np.sort(rng.choice(np.arange(1, n), size=int(rng.integers(1, 8)), replace=False))
        first, c = both(E, D, Av, v, chunks=np.diff(np.concatenate([[0], cuts])))
        assert first == whole


def test_nothing_fed_is_not_a_pass():
    assert not cert.Monitor(RTOL, ATOL).certificate().passed
    assert not cert.certify(np.empty(0), np.empty(0), np.empty(0), np.empty((0, 6)),
                            np.empty(0), RTOL, ATOL).passed


# ------------------------------------------------------------------ the run's path

def test_run_stops_at_the_first_sample_over_the_balance_tolerance(table1, monkeypatch):
    """Table I's own balance residual (~1e-13) against a tolerance set between two of its
    samples: the run-time monitor stops exactly at the first sample over it, the kept series
    ends there, and the run's certificate fails. The residual is recomputed here from E and
    ∫dissipation by the README's formula; runs are bit-identical, so the index is exact."""
    from tripfinger.run.simulate import simulate
    free = simulate(table1, t_end=0.6, check_certificate=False)
    E, D = free["E"], free["dissipated"][:, 0]
    bal = np.abs(E - E[0] + D - D[0]) / abs(E[0])
    inc = (E - np.minimum.accumulate(E)) / abs(E[0])
    worst = np.maximum(bal, inc)
    peak = np.maximum.accumulate(worst)
    k = 300 + int(np.flatnonzero(peak[300:] > peak[299])[0])   # a new maximum after 0.3 s
    tol = 0.5 * (peak[k - 1] + worst[k])
    rtol = free.params.integrator.rtol
    monkeypatch.setattr(cert, "BALANCE_FACTOR", tol / rtol)
    r = simulate(table1, t_end=0.6)
    assert r.status == "certificate_failed" and "energy" in r.message
    assert len(r.t) == k + 1 and r.t[-1] == free.t[k]
    assert not r.certificate.passed
    assert r.certificate.balance_tolerance == pytest.approx(tol, rel=1e-15)


def test_run_certificate_is_certify_of_its_samples(table1):
    """A passing run's certificate is the after-the-fact check of its stored series."""
    from tripfinger.run.simulate import simulate
    r = simulate(table1, t_end=0.3)
    o = r.params.integrator
    Av = np.stack([r[f"Av_{c}"] for c in r.model.manifest["constraints"]], axis=1)
    c = cert.certify(r["E"], r["dE_dt"], r["dissipated"][:, 0], Av, r.speed, o.rtol, o.atol)
    assert r.status == "success" and c == r.certificate and c.passed
    E, D = r["E"], r["dissipated"][:, 0]
    assert c.balance_residual == np.abs(E - E[0] + D - D[0]).max() / abs(E[0])
    assert c.drift_tolerance == drift(r.speed.max())
