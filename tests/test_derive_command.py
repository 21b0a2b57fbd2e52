"""`tripfinger derive` and `--model`: a hand file in, a model folder out, run by
folder; bad hand files and unknown models are one-line errors with exit code 2."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from test_generated_current import folder_differences
from tripfinger.commands import cli

ROOT = Path(__file__).resolve().parents[1]


def test_derive_then_simulate_by_folder(tmp_path, capsys):
    """Deriving the shipped pair from its hand file reproduces generated/two_finger byte for
    byte, every file (this is two_finger's regenerate-and-diff check; its first compile is a
    cache hit), and `simulate --model DIR` runs it and records the model in summary.json."""
    model = tmp_path / "pair"
    assert cli.main(["derive", "--hand", str(ROOT / "hands" / "two_finger.toml"),
                     "--out", str(model), "-q"]) == 0
    problems = folder_differences(model, ROOT / "generated" / "two_finger")
    assert not problems, "generated/ is out of date; run `make derive`\n" + "\n".join(problems)
    out = tmp_path / "run"
    assert cli.main(["simulate", "--model", str(model), "--t-end", "0.2", "--out", str(out),
                     "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    shipped = json.loads((ROOT / "generated" / "two_finger" / "manifest.json").read_text())
    assert summary["model"] == "two_finger" and summary["model_source"] == str(model)
    assert summary["manifest_hash"] == shipped["c_sources_sha256"]
    assert summary["status"] == "success" and summary["certificate"]["passed"]
    # an existing model folder is replaced only with --overwrite
    assert cli.main(["derive", "--hand", str(ROOT / "hands" / "two_finger.toml"),
                     "--out", str(model), "-q"]) == 2
    assert "--overwrite" in capsys.readouterr().err


@pytest.mark.parametrize("text, words", [
    ('format = 1\nname = "h"\ncontroller = "pid"\n', ["controller", "pid", "tahara"]),
    ('format = 7\nname = "h"\ncontroller = "pair"\n', ["format", "7"]),
    ('format = 1\nname = "h"\ncontroller = "pair"\n[[finger]]\nname = "a"\n'
     'root = [0, 0, 0]\njoints = [["w"]]\nlink_axis = "x"\nface = "+X"\nq0 = [0.0]\n',
     ["joints", "axes"]),
    ('format = 1\nname = "h"\ncontroller = "pair"\n[[finger]]\nname = "a"\n'
     'root = [0, 0, 0]\njoints = [["x"]]\nlink_axis = "x"\nface = "+W"\nq0 = [0.0]\n',
     ["face", "+W", "-Y", "+Z", "-Z"]),
    ("format = 1\nname = [\n", ["TOML syntax"]),
])
def test_bad_hand_file_is_one_line(tmp_path, capsys, text, words):
    hand = tmp_path / "hand.toml"
    hand.write_text(text)
    assert cli.main(["derive", "--hand", str(hand), "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tripfinger: error:"), err
    assert all(w in err for w in words), err
    assert not (tmp_path / "m").exists()


def test_unknown_model_is_one_line(tmp_path, capsys):
    assert cli.main(["simulate", "--model", str(tmp_path / "nowhere"), "--t-end", "0.1",
                     "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tripfinger derive" in err, err
    assert not (tmp_path / "r").exists()


def test_other_manifest_format_is_refused(tmp_path, capsys):
    folder = tmp_path / "old"
    folder.mkdir()
    man = json.loads((ROOT / "generated" / "two_finger" / "manifest.json").read_text())
    man["format"] = 1
    (folder / "manifest.json").write_text(json.dumps(man))
    assert cli.main(["simulate", "--model", str(folder), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "format 1" in err and "re-derive" in err, err


def test_derive_out_rules_and_missing_sympy(tmp_path, capsys, monkeypatch):
    """--overwrite never replaces a folder that is not a model folder; without SymPy the
    command is one line, exit 3 (an environment failure), nothing written."""
    hand = str(ROOT / "hands" / "two_finger.toml")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert cli.main(["derive", "--hand", hand, "--out", str(mine), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a model folder" in err, err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    monkeypatch.setitem(sys.modules, "sympy", None)   # import sympy raises ModuleNotFoundError
    assert cli.main(["derive", "--hand", hand, "--out", str(tmp_path / "m")]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tripfinger: error:") and "pip install" in err
    assert not (tmp_path / "m").exists()
