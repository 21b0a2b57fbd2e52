"""Notes around a compile (one line before, the elapsed time while it runs, one after, on
stderr; -q: none) and no library warnings on the command line's stderr."""
from __future__ import annotations

import re

from tripfinger.compiled import build
from tripfinger.commands import cli
from tripfinger.compiled import model as tf_model


def _compile_tiny(tmp_path, monkeypatch, tag: str) -> None:
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / f"cache-{tag}"))
    src = tmp_path / f"tiny_{tag}.c"
    src.write_text(f"int tiny_{tag}(void) {{ return 1; }}\n")
    build.compile_cached(f"tiny_{tag}", [src], ("-shared", "-fPIC"), tmp_path)


def test_a_compile_is_announced_before_and_after(tmp_path, monkeypatch, capsys):
    _compile_tiny(tmp_path, monkeypatch, "a")
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2, err
    # no estimate: the time depends on the machine's load far more than on the source
    assert err[0] == "tripfinger: compiling tiny_a for first use (once per model and machine)"
    assert re.fullmatch(r"tripfinger: compiled tiny_a in \d+\.\d s", err[1])
    _compile_tiny(tmp_path, monkeypatch, "a")      # cached: silent
    assert capsys.readouterr().err == ""


def test_quiet_silences_the_compile_notes(tmp_path, monkeypatch, capsys):
    with cli._quiet_compiles(True):
        _compile_tiny(tmp_path, monkeypatch, "b")
    assert capsys.readouterr().err == ""
    assert build.compile_notes is build._stderr_note   # restored afterwards


def test_a_slow_compile_shows_its_elapsed_time(tmp_path, monkeypatch, capsys):
    """Off a terminal, a note every PROGRESS_EVERY seconds while the compiler runs: a compiler
    that takes 2.5 s with notes every 1 s gives 2 such notes, their times increasing."""
    slow = tmp_path / "slow-cc"
    slow.write_text('#!/bin/sh\ncase "$1" in --version) exec gcc --version;; esac\n'
                    'sleep 2.5\nexec gcc "$@"\n')
    slow.chmod(0o755)
    monkeypatch.setenv("CC", str(slow))
    monkeypatch.setattr(build, "PROGRESS_EVERY", 1.0)
    tf_model.reset_caches()
    try:
        _compile_tiny(tmp_path, monkeypatch, "c")
    finally:
        tf_model.reset_caches()
    err = capsys.readouterr().err.splitlines()
    ticks = [int(m.group(1)) for line in err
             if (m := re.fullmatch(r"tripfinger: still compiling tiny_c: (\d+) s so far", line))]
    assert len(ticks) == 2 and ticks[0] < ticks[1], err
    assert re.fullmatch(r"tripfinger: compiled tiny_c in \d+\.\d s", err[-1])


def test_a_failed_compile_reports_the_compiler_message(tmp_path, monkeypatch):
    """The compiler's own message reaches the error (it goes through a file, not a pipe)."""
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / "cache-d"))
    src = tmp_path / "broken.c"
    src.write_text("int broken(void) { return }\n")
    try:
        build.compile_cached("broken", [src], ("-shared", "-fPIC"), tmp_path)
    except tf_model.CompileError as exc:
        assert "error" in str(exc) and "broken.c" in str(exc)
    else:
        raise AssertionError("a broken source compiled")
