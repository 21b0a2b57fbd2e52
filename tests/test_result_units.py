"""Units in every file of a result folder (tripfinger/base/units.py): each trajectory.h5 dataset
carries a unit and a description from the manifest, summary.json a unit for every number."""
from __future__ import annotations

import json

import h5py
import pytest

from tripfinger.config import params as tp
from tripfinger.storage import results
from tripfinger.run.simulate import simulate
from tripfinger.base.units import unit_of


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("units") / "run"
    # rim stop at 0.2 s: the summary then holds an event with a limit as well as a warning
    # (friction, at t = 0), so every kind of record is present
    res = simulate(tp.table1().with_values(**{"checks.rim": "stop", "checks.mu_max": 5.0}),
                   t_end=0.2)
    assert res.status == "past_rim" and res.warnings
    results.write(res, out, plots=False)
    return out


def test_every_dataset_has_a_unit_and_a_description(folder, model3):
    manifest = {e["name"]: e for e in model3.manifest["state"]["layout"]
                + model3.manifest["outputs"]["layout"]}
    with h5py.File(folder / "trajectory.h5") as h5:
        assert set(h5) == set(manifest) | {"t"}
        assert h5["t"].attrs["unit"] == "s"
        for name, ds in h5.items():
            assert ds.attrs["unit"] and ds.attrs["description"], name
            if name != "t":
                assert ds.attrs["unit"] == (manifest[name]["unit"] or "1"), name
                assert ds.attrs["description"] == manifest[name]["doc"], name
        assert h5["f_index"].attrs["unit"] == "N" and h5["rim_angle_middle"].attrs["unit"] == "rad"


def _numbers(data, path=""):
    if isinstance(data, bool) or data is None or isinstance(data, str):
        return
    if isinstance(data, (int, float)):
        yield path
    elif isinstance(data, dict):
        for k, v in data.items():
            yield from _numbers(v, f"{path}.{k}" if path else k)
    elif isinstance(data, list):
        for v in data:
            yield from _numbers(v, path)


def test_summary_gives_the_unit_of_every_number(folder):
    summary = json.loads((folder / "summary.json").read_text())
    numbers = {p for p in _numbers({k: v for k, v in summary.items() if k != "units"})}
    assert {"t_end", "final.f.index", "event.t", "event.limit", "warnings.t"} <= numbers
    missing = sorted(p for p in numbers if unit_of(p, summary["units"]) is None)
    assert not missing, missing
    assert unit_of("final.f.middle", summary["units"]) == "N"
    assert "mixed" in unit_of("final.speed", summary["units"])


def test_warnings_read_back(folder):
    back = results.load(folder)
    assert back.warnings == back.summary["warnings"] and back.warnings
