"""Table I under gravity (0, 0, −9.81) m/s²: the certificate with V_g in E, V_g by
an independent formula, and the outcome, event time, sag and energies docs/README-spin.md
shows, recomputed from a fresh run and compared with docs/numbers/gravity.json (written from
the runs by `python -m docsgen --only gravity`, docsgen/sources/gravity.py)."""
from __future__ import annotations


import numpy as np
import pytest

from docsgen.compare import assert_matches, stored
from docsgen.sources import gravity as gravity_doc
from tripfinger.studies import gravity
from tripfinger.base.errors import ConfigError
from tripfinger.config.params import pack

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
    g = np.array(params.block("model.gravity"))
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


# A fresh run against docs/numbers/gravity.json, by the tolerances stored there (declared with
# their reasons in docsgen/sources/gravity.py, TOLERANCE): they assume the runs' defaults.
RTOL, ATOL = 1e-8, 1e-10


def assert_matches_stored(fresh: dict) -> None:
    """Every number of `fresh` against docs/numbers/gravity.json and its stored tolerances."""
    assert_matches("gravity", fresh)


def test_gravity_outcome_matches_the_docs(grav):
    """The outcome, event, sag and energies of docs/README-spin.md and the README (docsgen's
    gravity source, from gravity.json's summary) recomputed from this run."""
    opts = grav.with_g.params.integrator
    assert (opts.rtol, opts.atol) == (RTOL, ATOL)
    assert grav.without_g.status == "success"
    assert grav.without_g.t[-1] == pytest.approx(grav.with_g.t[-1])
    fresh = gravity_doc.summary_numbers(grav.summary())
    old = stored("gravity")
    variants = {k for k in old if k.split("_")[0] in ("light", "fd5", "g001", "g03", "g1")}
    assert set(old) - set(fresh) == variants
    assert_matches_stored(fresh)


@pytest.mark.slow
def test_gravity_variants_match_the_docs():
    """The lighter object, f_d = 5 N and the small gravities of docs/README-spin.md (runs up
    to 10 s each), against gravity.json."""
    fresh = gravity_doc.variant_numbers(gravity_doc.variant_runs())
    assert_matches_stored(fresh)


def test_run_gravity_writes_files(tmp_path):
    s = gravity.run_gravity(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(gravity.GRAVITY_FILES)
    assert s["certificate"]["passed"] and "V_g" in (tmp_path / "gravity.md").read_text()
    with pytest.raises(ConfigError, match="--overwrite"):
        gravity.run_gravity(tmp_path)
