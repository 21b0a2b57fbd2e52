"""Long-horizon variants (`make test-slow`): the certificate and the settled grasp over 30 s."""
from __future__ import annotations

import numpy as np
import pytest

from tripfinger import simulate, table1

pytestmark = pytest.mark.slow


def test_table1_30s_creep_and_certificate():
    """After settling, |v| keeps a creep of order 1e-5 (docs/model.md §9) that neither grows nor
    breaks the certificate; the grasp stays valid throughout."""
    r = simulate(table1(), t_end=30.0)
    assert r.status == "success", r.message
    assert r.certificate.balance_residual <= 1e-6 and r.certificate.passed
    late = r.speed[r.t >= 10.0]
    assert late.max() < 1e-4 and late.min() > 1e-6
    assert late[-1] <= 1.05 * late[0]


def test_table1_tight_tolerance_agrees_over_10s(table1_run):
    """rtol 1e-11 over 10 s ends where the default run ends, to 100·rtol of the default."""
    r = simulate(table1(), t_end=10.0, rtol=1e-11, atol=1e-13)
    tol = 100 * table1_run.params.integrator.rtol
    np.testing.assert_allclose(r["object.x"][-1], table1_run["object.x"][-1], rtol=tol)
    for f in ("index", "middle", "thumb"):
        np.testing.assert_allclose(r[f"f_{f}"][-1], table1_run[f"f_{f}"][-1], rtol=tol)
