"""Table I under gravity (0, 0, −9.81) m/s² (issue 6): the certificate with V_g in E, and the
outcome docs/README-spin.md states (read from that file, compared with a fresh run)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tripfinger import spin
from tripfinger.errors import ConfigError
from tripfinger.params import pack

README = Path(__file__).resolve().parent.parent / "docs" / "README-spin.md"


@pytest.fixture(scope="module")
def grav():
    return spin.gravity_run()


@pytest.fixture(scope="module")
def stated():
    """The gravity outcome as docs/README-spin.md states it."""
    text = README.read_text()
    section = text[text.index("### Gravity"):]
    holds = re.search(r"\*\*the grasp (holds|does not hold)\*\*", section)
    lost = re.search(r"the (\w+) fingertip loses contact at t = ([0-9.]+) s", section)
    sag = re.search(r"sag at that moment: Δz = (-?[0-9.]+) mm", section)
    assert holds and lost and sag, "docs/README-spin.md: gravity outcome lines not found"
    return {"holds": holds.group(1) == "holds", "finger": lost.group(1),
            "t": float(lost.group(2)), "sag_z_mm": float(sag.group(1))}


def test_certificate_holds_with_gravity(grav):
    """Balance residual as for Table I (≤ 1e-6 at rtol 1e-8), E never increases, A v ≈ 0."""
    c = grav.with_g.certificate
    assert c.passed
    assert c.balance_residual <= 1e-6
    assert c.max_energy_increase <= 1e-6
    assert c.max_constraint_residual <= c.drift_tolerance


def test_energy_contains_gravity_potential(grav):
    """E = K + P + V_g + φ + V_N, and V_g really moves: gravity's work is in the balance."""
    r = grav.with_g
    E0 = r.output("E")[0]
    assert np.abs(grav.energy_parts()).max() <= 1e-12 * E0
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


def test_outcome_is_what_the_readme_states(grav, stated):
    """Event time to one output step (1 ms) of the stated 3-digit value; the sag to the
    0.1 mm the README rounds it to."""
    r = grav.with_g
    assert grav.holds == stated["holds"]
    if not stated["holds"]:
        assert r.status == "contact_lost", r.message
        assert r.event["finger"] == stated["finger"]
        assert r.event["t"] == pytest.approx(stated["t"], abs=1e-3)
    sag_mm = 1e3 * grav.displacement[-1, 2]
    assert sag_mm == pytest.approx(stated["sag_z_mm"], abs=0.05 + 1e-3)
    assert grav.without_g.status == "success"
    assert grav.without_g.t[-1] == pytest.approx(r.t[-1])


def test_run_gravity_writes_files(tmp_path):
    s = spin.run_gravity(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(spin.GRAVITY_FILES)
    assert s["certificate"]["passed"] and "V_g" in (tmp_path / "gravity.md").read_text()
    with pytest.raises(ConfigError, match="--overwrite"):
        spin.run_gravity(tmp_path)
