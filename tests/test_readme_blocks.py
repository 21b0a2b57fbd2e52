"""The README's and the tutorial's code runs. Fast: every `tripfinger` command in the README's
shell blocks is one the command line accepts (parsed, not run), every file it names exists,
and every Python block runs. Slow (make test-slow): every README command run as written, in
order, in a scratch folder, and examples/tutorial.py from start to end."""
from __future__ import annotations

import os
import re
import runpy
import shlex
from pathlib import Path

import pytest

from tripfinger.commands import cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.M | re.S)


def blocks(kind: str) -> list[str]:
    return [body for k, body in BLOCK.findall(README.read_text(encoding="utf-8")) if k == kind]


def commands() -> list[list[str]]:
    """Each `tripfinger ...` line of the shell blocks as argv, comments dropped."""
    out = []
    for body in blocks("sh"):
        for line in body.splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] == "tripfinger":
                out.append(words[1:])
    return out


def test_the_readme_shows_commands_and_code():
    assert len(commands()) >= 8 and blocks("python")


@pytest.mark.parametrize("argv", commands(), ids=lambda a: " ".join(a)[:50])
def test_each_readme_command_is_accepted(argv):
    """argparse accepts it (a renamed option or command fails here), and the repository files
    it names (--config, --hand, examples/...) exist."""
    args = cli.build_parser().parse_args(argv)
    assert callable(args.func)
    for word in argv:
        if word.startswith(("examples/", "hands/", "generated/")):
            assert (ROOT / word).is_file(), word


@pytest.mark.parametrize("k", range(len(blocks("python"))))
def test_each_readme_python_block_runs(k, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    exec(compile(blocks("python")[k], f"README.md python block {k + 1}", "exec"), {})
    assert capsys.readouterr().out.strip()


@pytest.mark.slow
def test_every_readme_command_runs_as_written(tmp_path, monkeypatch):
    """In a scratch folder holding the repository's examples: each command exits 0, in the
    README's order (later ones read what earlier ones wrote)."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    for argv in commands():
        assert cli.main(["-q", *argv]) == 0, argv


@pytest.mark.slow
def test_the_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("TUTORIAL_OUT", str(tmp_path / "tutorial"))
    runpy.run_path(str(ROOT / "examples" / "tutorial.py"), run_name="__main__")
    out = tmp_path / "tutorial"
    for name in ("settling.png", "table1/stability.json", "four_finger/manifest.json",
                 "sweep/map.png"):
        assert (out / name).is_file(), name
