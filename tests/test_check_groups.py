"""The certificate and the output checks run once per group of CHECK_EVERY chunks; a group
with a violation or a stop is re-checked chunk by chunk. The result must be exactly that of
checking every chunk (CHECK_EVERY = 1, how simulate worked before): samples, status, message,
the integrator's counters at the stop, the warnings and the certificate."""
from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

import tripfinger.run.certificate as cert
from tripfinger import simulate, simulate_batch, table1
sim_module = importlib.import_module("tripfinger.run.simulate")   # the module, not the function

T_END = 1.0


def _same(a, b) -> None:
    assert (a.status, a.message) == (b.status, b.message)
    for name in ("t", "x", "y"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.stats == b.stats and a.event == b.event and a.warnings == b.warnings
    assert dataclasses.asdict(a.certificate) == dataclasses.asdict(b.certificate)


CASES = {
    # rim crossings in "warn" mode recorded (Table I's default), run to the end
    "success": {},
    # an output check in "stop" mode ends the run at 0.1 s, inside the first group
    "rim-stop": {"checks.rim": "stop"},
    # a contact lost: an event located in C ends the run in the first chunk
    "contact-lost": {"object.w0": [0.0, 0.0, 30.0]},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_grouped_checks_equal_per_chunk_checks(case, monkeypatch):
    P = table1().with_values(**CASES[case])
    monkeypatch.setattr(sim_module, "CHECK_EVERY", 1)
    ref = simulate(P, T_END)
    monkeypatch.setattr(sim_module, "CHECK_EVERY", 10)
    _same(ref, simulate(P, T_END))
    _same(ref, simulate_batch([P], T_END)[0])


def _balance_residual_until(t_stop: float) -> float:
    """Table I's energy-balance residual (the certificate's running maximum) over its samples
    up to t_stop, on this machine: the residual is rounding, so it differs between builds
    (the portable one's stays below a fixed 2e-13 all second long)."""
    r = simulate(table1(), T_END)
    k = int(np.searchsorted(r.t, t_stop, side="right"))
    m, o = r.model, r.model.outputs
    av = slice(o[f"Av_{m.manifest['constraints'][0]}"].offset,
               o[f"Av_{m.manifest['constraints'][-1]}"].offset + 1)
    opts = r.params.integrator
    return cert.certify(r.output("E")[:k], r.output("dE_dt")[:k], r.state("dissipated")[:k, 0],
                        r.y[:k, av], r.speed[:k], opts.rtol, opts.atol).balance_residual


def test_a_certificate_violation_inside_a_group(monkeypatch):
    """A balance tolerance just below the residual Table I reaches by 0.35 s (in the 8th
    chunk of the first group of 10) stops the run at the same sample with the counters of
    that chunk, not of the group's last."""
    tol = 0.999 * _balance_residual_until(0.35)
    monkeypatch.setattr(cert, "balance_tolerance", lambda rtol: tol)
    monkeypatch.setattr(sim_module, "CHECK_EVERY", 1)
    ref = simulate(table1(), T_END)
    assert ref.status == "certificate_failed" and 0.05 < ref.t[-1] < 0.45
    monkeypatch.setattr(sim_module, "CHECK_EVERY", 10)
    _same(ref, simulate(table1(), T_END))
    _same(ref, simulate_batch([table1()], T_END)[0])
