"""The compiled-code cache: 0700, hash-checked, rebuilt when stale or corrupt,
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
    from tripfinger.compiled import model
    m = model.load("two_finger")
    import numpy as np
    from tripfinger.config import params, state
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
    from tripfinger.compiled.build import _sha256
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


# --------------------------------------------------------------------------------------------
# Trust: the cache is as trusted as the user's home


def test_cache_that_is_a_file_is_exit_3_naming_the_cache(tmp_path):
    """Through the console script: one line, exit 3, names the cache and the fix."""
    bad = tmp_path / "cachefile"
    bad.write_text("")
    env = dict(os.environ, TRIPFINGER_CACHE=str(bad))
    proc = subprocess.run([str(Path(sys.executable).with_name("tripfinger")), "simulate",
                           "--t-end", "0.01", "--out", "o"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 3 and len(lines) == 1, proc.stderr
    assert "compile cache" in lines[0] and str(bad) in lines[0] and "TRIPFINGER_CACHE" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cachefile"]


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o702])
def test_cache_writable_by_others_is_refused_and_left_alone(tmp_path, monkeypatch, mode):
    from tripfinger.base.errors import CacheError
    from tripfinger.compiled.model import cache_dir
    cache = tmp_path / "shared"
    cache.mkdir()
    os.chmod(cache, mode)
    monkeypatch.setenv("TRIPFINGER_CACHE", str(cache))
    with pytest.raises(CacheError, match="writable by group or others.*chmod go-w"):
        cache_dir()
    assert stat.S_IMODE(os.stat(cache).st_mode) == mode  # never chmod'ed


def test_existing_private_cache_keeps_its_mode(tmp_path, monkeypatch):
    from tripfinger.compiled.model import cache_dir
    cache = tmp_path / "mine"
    cache.mkdir()
    os.chmod(cache, 0o755)
    monkeypatch.setenv("TRIPFINGER_CACHE", str(cache))
    assert cache_dir() == cache and stat.S_IMODE(os.stat(cache).st_mode) == 0o755


def test_new_cache_is_0700_whatever_the_umask(tmp_path, monkeypatch):
    from tripfinger.compiled.model import cache_dir
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / "a" / "b"))
    old = os.umask(0)
    try:
        path = cache_dir()
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o700


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_cache_owned_by_another_user_is_refused(tmp_path, monkeypatch):
    from tripfinger.base.errors import CacheError
    from tripfinger.compiled.model import cache_dir
    cache = tmp_path / "theirs"
    cache.mkdir(mode=0o700)
    os.chown(cache, 4242, -1)
    monkeypatch.setenv("TRIPFINGER_CACHE", str(cache))
    with pytest.raises(CacheError, match="owned by uid 4242"):
        cache_dir()


def test_lock_that_is_a_folder_names_the_cache(warm_cache, tmp_path, monkeypatch):
    from tripfinger.base.errors import CacheError
    from tripfinger.compiled.build import compile_cached
    cache = tmp_path / "c"
    cache.mkdir(mode=0o700)
    (cache / "x.lock").mkdir()
    monkeypatch.setenv("TRIPFINGER_CACHE", str(cache))
    src = tmp_path / "x.c"
    src.write_text("int x(void) { return 1; }\n")
    with pytest.raises(CacheError, match=f"compile cache '{cache}'.*x.lock"):
        compile_cached("x", [src], ("-shared", "-fPIC"), tmp_path)


def test_planted_library_with_a_matching_record_is_not_trusted_blindly(warm_cache, tmp_path):
    """What is checkable: the record's SHA-256 is the library's own (re-hashed on load), and
    both are regular files of this user that nobody else may write. A library planted
    writable by others, or as a link to elsewhere, is rebuilt even with a matching record."""
    from tripfinger.compiled.build import _sha256, _valid_record
    lib = _library(warm_cache)
    key = json.loads(lib.with_suffix(".json").read_text())["key"]
    plant = tmp_path / "p"
    plant.mkdir(mode=0o700)
    planted = plant / lib.name
    planted.write_bytes(b"\x7fELF planted code")
    rec = planted.with_suffix(".json")
    rec.write_text(json.dumps({"key": key, "sha256": _sha256(planted)}))
    os.chmod(planted, 0o644)
    assert _valid_record(planted, rec, key)          # same user, private: as trusted as home
    os.chmod(planted, 0o666)
    assert not _valid_record(planted, rec, key)      # writable by others: not loaded
    os.chmod(planted, 0o644)
    os.chmod(rec, 0o646)
    assert not _valid_record(planted, rec, key)      # its record writable by others
    os.chmod(rec, 0o644)
    link = plant / "link.so"
    link.symlink_to(planted)
    link_rec = link.with_suffix(".json")
    link_rec.write_text(rec.read_text())
    assert not _valid_record(link, link_rec, key)    # a link to a library elsewhere
    planted.write_bytes(b"\x7fELF other bytes")
    assert not _valid_record(planted, rec, key)      # bytes changed after the record


def test_compiler_failure_is_exit_3(tmp_path):
    """No usable C compiler on an empty cache: an environment failure, one line, exit 3."""
    env = dict(os.environ, TRIPFINGER_CACHE=str(tmp_path / "empty"), CC="false")
    proc = subprocess.run([str(Path(sys.executable).with_name("tripfinger")), "simulate",
                           "--t-end", "0.01", "--out", "o"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 3 and len(lines) == 1, proc.stderr
    assert "C compiler 'false' not usable" in lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write a read-only folder")
def test_read_only_cache_names_the_cache(tmp_path, monkeypatch):
    from tripfinger.base.errors import CacheError
    from tripfinger.compiled.model import cache_dir
    cache = tmp_path / "ro"
    cache.mkdir(mode=0o500)
    monkeypatch.setenv("TRIPFINGER_CACHE", str(cache))
    with pytest.raises(CacheError, match="compile cache .*not writable"):
        cache_dir()


def test_reading_a_result_compiles_nothing(tmp_path):
    """A result folder is data: loading it (layout from the manifest, parameters from the
    file) needs no compiler and builds no library, on an empty cache with CC unusable."""
    from tripfinger.config import params
    from tripfinger.run.simulate import simulate
    from tripfinger.storage import results
    folder = tmp_path / "run"
    r = simulate(params.from_dict({"fingers": 2}), t_end=0.02)
    results.write(r, folder)
    cache = tmp_path / "empty"
    code = ("import sys; from tripfinger.storage import results; "
            "r = results.load(sys.argv[1]); print(r.status, r.x.shape[0], len(r.p))")
    env = dict(os.environ, TRIPFINGER_CACHE=str(cache), CC="false")
    proc = subprocess.run([sys.executable, "-c", code, str(folder)], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-800:]
    assert proc.stdout.split() == [str(r.status), str(r.x.shape[0]), str(len(r.p))]
    assert not list(cache.rglob("*.so")), "a library was compiled to read a result"
