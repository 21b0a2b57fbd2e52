"""generated/ is current: regenerate into a temporary folder and diff (runs in CI)."""
from __future__ import annotations

import difflib
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_generated_is_current(tmp_path):
    env = dict(os.environ, PYTHONHASHSEED="4242")  # checked-in files come from another seed
    subprocess.run([sys.executable, "-m", "derive", "--out", str(tmp_path)], cwd=ROOT, env=env,
                   check=True, capture_output=True)
    checked_in = ROOT / "generated"
    problems = []
    new_files = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert new_files, "derive wrote nothing"
    for rel in new_files:
        old = checked_in / rel
        new = tmp_path / rel
        if not old.exists():
            problems.append(f"missing in generated/: {rel}")
            continue
        if old.read_bytes() != new.read_bytes():
            diff = difflib.unified_diff(old.read_text().splitlines(), new.read_text().splitlines(),
                                        f"generated/{rel}", f"regenerated/{rel}", lineterm="", n=1)
            problems.append("\n".join(list(diff)[:40]))
    for p in checked_in.rglob("*"):
        rel = p.relative_to(checked_in)
        shipped = {h.stem for h in (ROOT / "hands").glob("*.toml")}
        if p.is_file() and rel.parts[0] in shipped and rel not in new_files:
            problems.append(f"stale file in generated/: {rel}")
    assert not problems, "generated/ is out of date; run `make derive`\n" + "\n".join(problems)
