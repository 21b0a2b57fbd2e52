"""Notes around a compile (one line before, one after, on stderr; -q: none) and no library
warnings on the command line's stderr."""
from __future__ import annotations

import re

from tripfinger import cli
from tripfinger import model as tf_model


def _compile_tiny(tmp_path, monkeypatch, tag: str) -> None:
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path / f"cache-{tag}"))
    src = tmp_path / f"tiny_{tag}.c"
    src.write_text(f"int tiny_{tag}(void) {{ return 1; }}\n")
    tf_model.compile_cached(f"tiny_{tag}", [src], ("-shared", "-fPIC"), tmp_path)


def test_a_compile_is_announced_before_and_after(tmp_path, monkeypatch, capsys):
    _compile_tiny(tmp_path, monkeypatch, "a")
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2, err
    assert re.fullmatch(r"tripfinger: compiling tiny_a for first use, about \d+ s", err[0])
    assert re.fullmatch(r"tripfinger: compiled tiny_a in \d+\.\d s", err[1])
    _compile_tiny(tmp_path, monkeypatch, "a")      # cached: silent
    assert capsys.readouterr().err == ""


def test_quiet_silences_the_compile_notes(tmp_path, monkeypatch, capsys):
    with cli._quiet_compiles(True):
        _compile_tiny(tmp_path, monkeypatch, "b")
    assert capsys.readouterr().err == ""
    assert tf_model.compile_notes is tf_model._stderr_note   # restored afterwards


def test_estimate_follows_the_source_size(tmp_path):
    """About 10 s for the 1 MB three_finger source (SECONDS_PER_SOURCE_BYTE's measurement)."""
    big = tmp_path / "big.c"
    big.write_bytes(b" " * 1_040_000)
    assert round(tf_model.compile_estimate([big])) == 10
