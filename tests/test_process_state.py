"""No hidden process state: the environment is read where it is used, at call time, and what
a process caches has an explicit reset; nothing changes the working directory."""
from __future__ import annotations

import ast
import os
from pathlib import Path

import pytest

from tripfinger.compiled import build
from tripfinger.analysis import jacobians
from tripfinger.compiled import model
from tripfinger.config import schema

ROOT = Path(__file__).resolve().parent.parent


def test_cflags_follow_tripfinger_portable_at_call_time(monkeypatch):
    monkeypatch.setenv("TRIPFINGER_PORTABLE", "1")
    assert build.cflags() == build.BASE_CFLAGS
    monkeypatch.delenv("TRIPFINGER_PORTABLE")
    if not build.X86_64_V3 <= build._cpu_flags() or os.uname().machine != "x86_64":
        pytest.skip("this CPU has no x86-64-v3 flags: both settings give the base flags")
    assert "-march=x86-64-v3" in build.cflags()


def test_compiler_identity_follows_cc_at_call_time(monkeypatch, tmp_path):
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\necho 'fakecc 9.9 (a test compiler)'\n")
    fake.chmod(0o755)
    real = build.compiler_identity()
    monkeypatch.setenv("CC", str(fake))
    assert build.compiler() == str(fake)
    assert build.compiler_identity() == "fakecc 9.9 (a test compiler)"
    monkeypatch.delenv("CC")
    assert build.compiler_identity() == real


def test_cache_dir_follows_tripfinger_cache_at_call_time(monkeypatch, tmp_path):
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / "a"))
    assert model.cache_dir() == tmp_path / "a"
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / "b"))
    assert model.cache_dir() == tmp_path / "b"


def test_reset_caches_forgets_what_the_process_loaded():
    first = model.load("two_finger")
    assert model.load("two_finger") is first
    sch = schema.schema("two_finger")
    f = jacobians.rhs_function("two_finger")
    model.reset_caches()
    schema.reset_caches()
    jacobians.reset_caches()
    assert model.load("two_finger") is not first
    assert schema.schema("two_finger") is not sch
    assert jacobians.rhs_function("two_finger") is not f


def _calls_chdir(path: Path) -> list[int]:
    tree = ast.parse(path.read_text())
    return [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Attribute) and n.func.attr in ("chdir", "fchdir")]


def test_no_chdir_in_the_runtime_or_the_derivation():
    found = {str(p.relative_to(ROOT)): lines for folder in ("tripfinger", "derive")
             for p in sorted((ROOT / folder).rglob("*.py")) if (lines := _calls_chdir(p))}
    assert not found, f"os.chdir changes the process's working directory: {found}"
