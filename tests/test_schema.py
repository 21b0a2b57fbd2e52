"""The manifest is the runtime's schema: no hand is re-typed in tripfinger/."""
from __future__ import annotations

import ctypes
import re
from pathlib import Path

import numpy as np
import pytest

from tripfinger.config import params
from tripfinger.base.errors import CallerError
from tripfinger.compiled import integrator_abi as abi
from tripfinger.config.state import initial_state

from tripfinger.run import statuses as sim  # noqa: E402  (the statuses and the C codes)
ROOT = Path(__file__).resolve().parents[1]
FINGER_LITERAL = re.compile(r"[\"'](index|middle|thumb)[\"']")


def test_runtime_names_no_finger():
    """Finger names come from the manifest: no line of tripfinger/ spells one as a string."""
    hits = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
            for p in sorted((ROOT / "tripfinger").rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if FINGER_LITERAL.search(line)]
    assert not hits, "\n".join(hits)


def test_grep_pattern_catches_a_literal():
    """The pattern of the test above finds the kind of line it must forbid."""
    assert FINGER_LITERAL.search('FINGERS = ("index", "middle", "thumb")')
    assert not FINGER_LITERAL.search("for f in model.fingers:")


@pytest.mark.parametrize("name", ["three_finger", "two_finger"])
def test_manifest_records(name, model3, model2):
    model = model3 if name == "three_finger" else model2
    m = model.manifest
    assert m["format"] == 3
    kinds = m["parameters"]["constraints"]
    for b in m["parameters"]["layout"]:
        assert b["unit"] and b["doc"] and b["constraint"] in kinds, b["name"]
    fingers = {f["name"] for f in m["fingers"]}
    for c in m["validity"]:
        assert c["finger"] in fingers and c["bound"] in ("lower", "upper")
        assert sim.Status(c["status"]).hint
    assert len(m["validity"]) == 6 * len(fingers)


def test_status_enum_carries_hints_and_compares_as_text():
    assert sim.Status.CONTACT_LOST == "contact_lost" and f"{sim.Status.CONTACT_LOST}" == \
        "contact_lost"
    assert all(s.hint for s in sim.Status)
    assert sim.STATUSES == tuple(s.value for s in sim.Status)


def test_full_output_buffer_is_a_caller_error(model3):
    """A too-small output buffer returns TF_OUT_FULL from the C integrator; the runtime calls
    that a bug (CallerError), never integrator_failed (stiffness)."""
    P = params.table1()
    p = params.pack(P, model3.manifest)
    x = np.ascontiguousarray(initial_state(model3, P).x)
    opt = abi.Options(abi.METHODS["dop853"], 1e-8, 1e-10, 1e-3, 1e-2, 100000)
    cur, stats = abi.Cursor(0.0, 1e-5, 0, -1), abi.Stats()
    out = abi.samples(np.empty(1), np.empty((1, model3.nx)), np.empty((1, model3.ny)))
    rc = model3.integrate(ctypes.byref(opt), abi.ptr(p), abi.ptr(x), 0.01, ctypes.byref(cur),
                          ctypes.byref(out), ctypes.byref(stats))
    assert rc == abi.CODES["TF_OUT_FULL"]
    with pytest.raises(CallerError, match="TF_OUT_FULL"):
        sim.c_status(rc)
    assert sim.c_status(abi.CODES["TF_STEP_FAILED"]) == sim.Status.INTEGRATOR_FAILED


def test_constraints_come_from_the_manifest():
    """A block's constraint is the manifest's: xi may be zero (nonnegative), r may not."""
    assert params.from_dict(overrides={"index.xi": 0.0}).finger("index").xi == 0.0
    with pytest.raises(params.ConfigError, match=r"index\.r = -0\.01: must be > 0"):
        params.from_dict(overrides={"index.r": -0.01})


def test_fingers_alias_and_model_name_agree():
    assert params.from_dict({"fingers": 2}).model == "two_finger"
    assert params.from_dict({"model": {"name": "two_finger"}}).fingers == 2
    with pytest.raises(params.ConfigError, match="disagree"):
        params.from_dict({"fingers": 2, "model": {"name": "three_finger"}})
    with pytest.raises(params.ConfigError, match="unknown model"):
        params.from_dict({"model": {"name": "no_such_hand"}})


def test_model_blocks_survive_the_round_trip_through_plain_data():
    """The model's own blocks (Params.blocks: control.f_d, model.alpha, model.gravity) are
    written by to_dict under their manifest keys and read back unchanged: a result folder
    stores the configuration this way."""
    P = params.from_dict(None, {"control.f_d": 0.7, "model.alpha": 55.0,
                                "model.gravity": [0.0, 0.0, -9.81]})
    d = P.to_dict()
    assert d["control"]["f_d"] == 0.7 and d["model"]["alpha"] == 55.0
    assert d["model"]["gravity"] == [0.0, 0.0, -9.81] and d["model"]["name"] == "three_finger"
    back = params.from_dict(d)
    assert back == P and back.block("model.gravity") == (0.0, 0.0, -9.81)
