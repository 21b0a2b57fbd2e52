"""Every mutant of `make mutants` still applies: its `old` snippet occurs exactly once in its
file, so code moved by another change breaks this test visibly (update mutants/mutants.toml)."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mutants_run", ROOT / "mutants" / "run.py")
mutants = importlib.util.module_from_spec(_spec)
sys.modules["mutants_run"] = mutants          # dataclasses look their module up there
_spec.loader.exec_module(mutants)
MUTANTS = mutants.load()


@pytest.mark.parametrize("m", MUTANTS, ids=[m.id for m in MUTANTS])
def test_mutant_applies(m):
    assert mutants.stale(m) is None, mutants.stale(m)
    assert m.derive == (m.file.startswith("derive/") and not m.unshipped), \
        "derive must be true exactly for derive/ (but code no shipped hand runs: unshipped)"


def test_stale_snippet_is_reported(tmp_path):
    m = MUTANTS[0]
    (tmp_path / m.file).parent.mkdir(parents=True)
    (tmp_path / m.file).write_text("nothing here\n")
    assert "STALE mutant " + m.id in mutants.stale(m, tmp_path)
    (tmp_path / m.file).write_text(m.old + "\n" + m.old + "\n")
    assert "occurs 2 times" in mutants.stale(m, tmp_path)
