"""The compiled-code cache (issue 8): 0700, hash-checked, rebuilt when stale or corrupt,
compiled once when many processes start together."""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LOAD = textwrap.dedent("""
    import sys
    from tripfinger import model
    m = model.load("two_finger")
    import numpy as np
    from tripfinger import params, state
    P = params.from_dict({"fingers": 2})
    x = state.initial_state(m, P).x
    print(float(m.c_rhs(x, params.pack(P, m.manifest))[0]))
""")


def _run(cache: Path) -> subprocess.Popen:
    env = dict(os.environ, TRIPFINGER_CACHE=str(cache))
    return subprocess.Popen([sys.executable, "-c", LOAD], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _builds(cache: Path) -> list[str]:
    log = cache / "build.log"
    return log.read_text().splitlines() if log.exists() else []


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory):
    """Three processes start at once on an empty cache: one compiles, all load."""
    cache = tmp_path_factory.mktemp("cache") / "tf"
    procs = [_run(cache) for _ in range(3)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    assert len({o[0] for o in outs}) == 1
    return cache


def test_concurrent_first_use_compiles_once(warm_cache):
    assert len(_builds(warm_cache)) == 1
    mode = stat.S_IMODE(os.stat(warm_cache).st_mode)
    assert mode == 0o700
    assert not list(warm_cache.glob(".*.so")), "a temporary build file was left behind"


def _library(cache: Path) -> Path:
    libs = sorted(cache.glob("two_finger-*.so"))
    assert len(libs) == 1
    return libs[0]


def test_truncated_library_is_rebuilt(warm_cache):
    lib = _library(warm_cache)
    n = len(_builds(warm_cache))
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 3])
    p = _run(warm_cache)
    out, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-500:]
    assert len(_builds(warm_cache)) == n + 1
    rec = json.loads(lib.with_suffix(".json").read_text())
    from tripfinger.model import _sha256
    assert rec["sha256"] == _sha256(lib) and len(lib.read_bytes()) > len(data) // 3


def test_foreign_or_stale_record_is_rebuilt(warm_cache):
    lib = _library(warm_cache)
    rec = lib.with_suffix(".json")
    n = len(_builds(warm_cache))
    r = json.loads(rec.read_text())
    r["key"] = "0" * 64            # as if built from other sources, compiler or flags
    rec.write_text(json.dumps(r))
    p = _run(warm_cache)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-500:]
    assert len(_builds(warm_cache)) == n + 1
    # and a foreign file with a valid-looking name but other bytes is not loaded either
    n = len(_builds(warm_cache))
    lib.write_bytes(b"\x7fELF not a library")
    p = _run(warm_cache)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-500:]
    assert len(_builds(warm_cache)) == n + 1


def test_valid_cache_is_reused(warm_cache):
    n = len(_builds(warm_cache))
    p = _run(warm_cache)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-500:]
    assert len(_builds(warm_cache)) == n


def test_no_eval_of_user_strings():
    """No `eval`, `exec` or `sympify` anywhere in the runtime."""
    import re
    for path in (ROOT / "tripfinger").rglob("*.py"):
        text = path.read_text()
        assert not re.search(r"\b(eval|exec|sympify)\s*\(", text), path
