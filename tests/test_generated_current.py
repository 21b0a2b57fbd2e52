"""generated/ is current: regenerate into a temporary folder and diff (runs in CI), one shipped
hand per test so that the test workers share the derivations."""
from __future__ import annotations

import difflib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HANDS = sorted(h.stem for h in (ROOT / "hands").glob("*.toml"))


@pytest.mark.parametrize("hand", HANDS)
def test_generated_is_current(tmp_path, hand):
    env = dict(os.environ, PYTHONHASHSEED="4242")  # checked-in files come from another seed
    subprocess.run([sys.executable, "-m", "derive", "--out", str(tmp_path), "--hand", hand],
                   cwd=ROOT, env=env, check=True, capture_output=True)
    checked_in = ROOT / "generated" / hand
    tmp_path = tmp_path / hand
    problems = []
    new_files = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert new_files, "derive wrote nothing"
    for rel in new_files:
        old = checked_in / rel
        new = tmp_path / rel
        if not old.exists():
            problems.append(f"missing in generated/{hand}/: {rel}")
            continue
        if old.read_bytes() != new.read_bytes():
            diff = difflib.unified_diff(old.read_text().splitlines(), new.read_text().splitlines(),
                                        f"generated/{hand}/{rel}", f"regenerated/{hand}/{rel}", lineterm="", n=1)
            problems.append("\n".join(list(diff)[:40]))
    for p in checked_in.rglob("*"):
        rel = p.relative_to(checked_in)
        if p.is_file() and rel not in new_files:
            problems.append(f"stale file in generated/{hand}/: {rel}")
    assert not problems, "generated/ is out of date; run `make derive`\n" + "\n".join(problems)
