"""Table I under gravity (0, 0, −9.81) m/s² (issue 6): the certificate with V_g in E, V_g by
an independent formula, and the outcome pinned (docs/README-spin.md states it in prose; the
test used to parse that prose, which a test must not: issue 17 generates the docs from files,
after which this pin should read the outcome from that file)."""
from __future__ import annotations

import numpy as np
import pytest

from tripfinger import gravity
from tripfinger.errors import ConfigError
from tripfinger.params import pack

@pytest.fixture(scope="module")
def grav():
    return gravity.gravity_run()


def test_certificate_holds_with_gravity(grav):
    """Balance residual as for Table I (≤ 1e-6 at rtol 1e-8), E never increases, A v ≈ 0."""
    c = grav.with_g.certificate
    assert c.passed
    assert c.balance_residual <= 1e-6
    assert c.max_energy_increase <= 1e-6
    assert c.max_constraint_residual <= c.drift_tolerance


def test_energy_contains_gravity_potential(grav):
    """V_g really moves (gravity's work is in the balance) while E still never increases (each
    part of E against its own formula: tests/test_physics_independent.py)."""
    r = grav.with_g
    E0 = r.output("E")[0]
    Vg = r.output("V_g")
    assert Vg[0] - Vg[-1] > 0.1 * E0
    assert np.all(np.diff(r.output("E")) <= 1e-9 * E0)


def test_gravity_potential_independent(grav):
    """V_g = −Σ_links m g·c − m_obj g·x, with the links' mass centres at lg along the segments
    between the generated joint origins, at the first and the last sample (1e-12 relative)."""
    r = grav.with_g
    model, params = r.model, r.params
    p = pack(params, model.manifest)
    g = np.array(params.gravity)
    for i in (0, len(r.t) - 1):
        x = r.x[i]
        kin = model.kinematics(x, p)
        V = -params.object.m * g @ x[model.state["object.x"].slice]
        for f in params.hand:
            pts = kin[f"points_{f.name}"]
            for k in range(3):
                c = pts[:, k] + f.lg[k] / f.l[k] * (pts[:, k + 1] - pts[:, k])
                V -= f.m[k] * g @ c
        assert V == pytest.approx(r.output("V_g")[i], rel=1e-12)


# Measured with `tripfinger.gravity.gravity_run()` at rtol 1e-8 (docs/README-spin.md, "Gravity").
GRAVITY_LOST = ("middle", 0.15605444706052263)
GRAVITY_SAG_Z_MM = -36.55065330322894


@pytest.mark.pin
def test_gravity_outcome_pinned(grav):
    """The middle fingertip loses contact; event time to 1e-6 s and the sag to 1e-4 mm, far
    above the run's global error (< 1e-9 relative at rtol 1e-8), far below a model change."""
    r = grav.with_g
    assert not grav.holds
    assert r.status == "contact_lost", r.message
    assert r.event["finger"] == GRAVITY_LOST[0]
    assert r.event["t"] == pytest.approx(GRAVITY_LOST[1], abs=1e-6)
    assert 1e3 * grav.displacement[-1, 2] == pytest.approx(GRAVITY_SAG_Z_MM, abs=1e-4)
    assert grav.without_g.status == "success"
    assert grav.without_g.t[-1] == pytest.approx(r.t[-1])


def test_run_gravity_writes_files(tmp_path):
    s = gravity.run_gravity(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(gravity.GRAVITY_FILES)
    assert s["certificate"]["passed"] and "V_g" in (tmp_path / "gravity.md").read_text()
    with pytest.raises(ConfigError, match="--overwrite"):
        gravity.run_gravity(tmp_path)
