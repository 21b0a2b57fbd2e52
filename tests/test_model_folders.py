"""Model folders as a trust boundary, and every command on a derived model's result: the
success paths (the refusals are cases of tests/test_bad_input.py)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from tripfinger.commands import cli
from tripfinger.compiled import modelfiles, trust
from tripfinger.config import params
from tripfinger.commands import tune_command as tc
from tripfinger.compiled.model import MODELS, generated_dir

ROOT = Path(__file__).resolve().parents[1]
PAIR = ROOT / "generated" / "two_finger"


@pytest.fixture
def derived(tmp_path):
    """A model folder as `tripfinger derive` leaves it: the pair's files (derive reproduces
    generated/two_finger byte for byte, tests/test_derive_command.py) and the trust record
    derive writes."""
    folder = tmp_path / "models" / "pair"
    shutil.copytree(PAIR, folder)
    trust.record(folder, "derived")
    return folder


def test_every_analysis_command_on_a_derived_model_from_another_folder(derived, tmp_path,
                                                                      monkeypatch, capsys):
    """simulate --model DIR in one folder; stability, animate and tune from another: the
    result records the model folder's absolute path, so each finds it; tune's tuned.toml
    names it the same way."""
    monkeypatch.chdir(derived.parent)
    assert cli.main(["-q", "simulate", "--model", "pair", "--t-end", "0.3", "--out", "run"]) == 0
    summary = json.loads((derived.parent / "run" / "summary.json").read_text())
    assert summary["model_source"] == str(derived.resolve())
    assert summary["manifest_hash"] == json.loads((PAIR / "manifest.json").read_text())[
        "c_sources_sha256"]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    run = os.path.relpath(derived.parent / "run", elsewhere)
    assert cli.main(["-q", "stability", run]) == 0
    assert json.loads((derived.parent / "run" / "stability.json").read_text())["model"] == \
        "two_finger"
    assert cli.main(["-q", "animate", run, "--every", "100"]) == 0
    assert cli.main(["-q", "tune", "--set", f"model.name={os.path.relpath(derived)}",
                     "--param", "scale.C=0.5:2", "--t-settle", "4", "--out", "tuned"]) == 0
    tuned = tomllib.loads((elsewhere / "tuned" / "tuned.toml").read_text())
    assert tuned["model"]["name"] == str(derived.resolve())
    capsys.readouterr()


def test_trust_lists_what_will_be_compiled_and_records_it(tmp_path, capsys):
    """A folder not derived here is refused; `tripfinger trust DIR` lists every file with
    its role, size and hash and records it; then it loads; a file changed afterwards is
    refused again, naming the file."""
    folder = tmp_path / "got" / "pair"
    shutil.copytree(PAIR, folder)
    sim = ["-q", "simulate", "--model", str(folder), "--t-end", "0.02", "--out",
           str(tmp_path / "r")]
    assert cli.main(sim) == 2
    assert "tripfinger trust" in capsys.readouterr().err
    assert not trust.record_path(folder).exists()
    assert cli.main(["trust", str(folder)]) == 0
    out = capsys.readouterr().out
    for name in modelfiles.FILES:
        assert name in out, name
    assert "compiled and run as you" in out and str((folder / "model.c").stat().st_size) in out
    record = json.loads(trust.record_path(folder).read_text())
    assert record["files"]["model.c"] == modelfiles.sha256(folder / "model.c")
    assert cli.main(sim) == 0
    (folder / "table1.toml").write_text((folder / "table1.toml").read_text() + "# edit\n")
    assert cli.main([*sim, "--overwrite"]) == 2
    assert "table1.toml changed since it was trusted" in capsys.readouterr().err


def test_shipped_models_are_trusted_and_match_their_manifests():
    """The shipped models need no record; their files match the manifest's hashes as
    recomputed here, and derive's stamp is the marker the runtime looks for."""
    from derive.model_folder import STAMP
    assert modelfiles.STAMP == STAMP
    for name in MODELS:
        folder = generated_dir() / name
        m = json.loads((folder / "manifest.json").read_text())
        assert modelfiles.c_sources_sha256(folder) == m["c_sources_sha256"], name
        modelfiles.verify_files(folder, m, modelfiles.FILES, shipped=True)
        trust.check(folder, shipped=True)
        assert modelfiles.is_derived(folder)


def test_derive_marker_is_the_manifest_stamp(tmp_path):
    """A folder is derive's only if its manifest carries derive's stamp and a format."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "manifest.json").write_text('{"format": 2, "model": "x"}')
    assert not modelfiles.is_derived(mine)
    (mine / "manifest.json").write_text(json.dumps({"format": "2", "stamp": modelfiles.STAMP}))
    assert not modelfiles.is_derived(mine)
    (mine / "manifest.json").write_text(json.dumps({"format": 2, "stamp": modelfiles.STAMP}))
    assert modelfiles.is_derived(mine)


def test_every_shipped_and_example_hand_passes_the_value_checks():
    """The value checks refuse only what the runtime refuses: every hand file of the project
    passes them."""
    from derive import hand, parameters
    from tripfinger.config.hand_values import check_hand
    files = sorted((ROOT / "hands").glob("*.toml")) + sorted((ROOT / "examples" / "hands")
                                                            .glob("*.toml"))
    assert len(files) >= 4
    for f in files:
        check_hand(hand.load_hand(f), parameters, hand.HandError)


def test_tuned_toml_holds_a_polyhedral_object():
    """tuned.toml of a polyhedral configuration writes its [[object.faces]] and reads back as
    the same configuration (what tune checks before it optimises)."""
    P = params.from_dict(params.load_toml(ROOT / "examples" / "objects" / "wedge.toml"))
    assert P.object.shape.faces
    text = tc.toml_text(P, {})
    assert "[[object.faces]]" in text
    again = params.from_dict(tomllib.loads(text))
    assert again.to_dict() == P.to_dict()
    assert len(again.object.shape.faces) == len(P.object.shape.faces)
    tc.check_saveable(P)


def test_tune_refuses_an_unsaveable_configuration_before_optimising(tmp_path, monkeypatch,
                                                                    capsys):
    def never(*a, **kw):
        raise AssertionError("tune ran before its output was checked")
    monkeypatch.setattr(tc, "tune", never)
    monkeypatch.setattr(tc, "toml_text", lambda p, theta: "object = [\n")
    out = tmp_path / "t"
    assert cli.main(["tune", "--param", "scale.C=0.5:2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tuned.toml could not hold" in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_ctrl_c_while_the_console_script_starts(tmp_path):
    """SIGINT during the imports before cli.main: one line, exit 130, no traceback (the
    signal arrives while numpy and casadi load; the script is the `tripfinger` command)."""
    script = tmp_path / "tripfinger"
    script.write_text("import os, signal, sys\n"
                      "class Interrupt:   # Ctrl-C as casadi starts to load, inside the import\n"
                      "    def find_spec(self, name, path=None, target=None):\n"
                      "        if name == 'casadi':\n"
                      "            os.kill(os.getpid(), signal.SIGINT)\n"
                      "            import time; time.sleep(30)\n"
                      "        return None\n"
                      "sys.meta_path.insert(0, Interrupt())\n"
                      "from tripfinger.commands.cli import entry\n"
                      "sys.exit(entry())\n")
    t0 = time.monotonic()
    # Ctrl-C as at a terminal: a shell starts background jobs with SIGINT ignored, and a
    # child inherits that (Python then installs no handler), so restore the default first
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.returncode == 130, proc
    assert proc.stderr.count("\n") == 1 and "interrupted" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and time.monotonic() - t0 < 60
    # the package imported by any other program keeps Python's own Ctrl-C
    other = subprocess.run([sys.executable, "-c", "import signal, tripfinger; print(signal."
                            "getsignal(signal.SIGINT) is signal.default_int_handler)"],
                           capture_output=True, text=True, timeout=120)
    assert other.stdout.strip() == "True", other


def test_third_party_warnings_never_precede_the_tools_line(monkeypatch, capsys):
    """A library's warning and matplotlib's note on its cache, raised during a command, come
    after the tool's output on success and are dropped after a failure (one line)."""
    import logging
    import warnings

    def command(code):
        def main(argv=None):
            logging.getLogger("matplotlib").warning("Matplotlib created a temporary cache")
            warnings.warn("a library's deprecation", UserWarning)
            print("tripfinger: error: the tool's own line" if code else "done",
                  file=sys.stderr if code else sys.stdout)
            return code
        return main
    for code in (0, 2):
        monkeypatch.setattr(cli, "main", command(code))
        with pytest.raises(SystemExit) as exc:
            cli.entry()
        assert exc.value.code == code
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        if code == 0:
            assert out == "done\n" and len(lines) == 2, err
            assert all(ln.startswith("tripfinger: note (from a library): ") for ln in lines)
        else:
            assert lines == ["tripfinger: error: the tool's own line"], err
    assert logging.getLogger("matplotlib").propagate


def test_signal_handler_is_restored_by_main(monkeypatch):
    import tripfinger
    monkeypatch.setattr(signal, "getsignal", lambda s: tripfinger._interrupted_while_starting)
    seen = []
    monkeypatch.setattr(signal, "signal", lambda s, h: seen.append(h))
    assert cli.main(["--version"]) == 0
    assert seen == [signal.default_int_handler]


def test_a_folder_edited_with_its_record_is_refused_by_the_manifest_hashes(tmp_path):
    """Even with a matching trust record (the record rewritten after the edit), a C source or
    rhs.casadi that differs from the manifest's hash is refused, naming the file group."""
    from tripfinger.base.errors import ConfigError
    folder = tmp_path / "pair"
    shutil.copytree(PAIR, folder)
    m = json.loads((folder / "manifest.json").read_text())
    for name, words in (("model.c", "model.c, model.h, outputs.c or outputs.h"),
                        ("rhs.casadi", "rhs.casadi")):
        original = (folder / name).read_bytes()
        (folder / name).write_bytes(original + b"\n")
        with pytest.raises(ConfigError, match=words):
            modelfiles.verify_files(folder, m, (name,), shipped=False)
        (folder / name).write_bytes(original)
    modelfiles.verify_files(folder, m, modelfiles.FILES, shipped=False)


def test_output_paths_that_cannot_work(tmp_path, monkeypatch):
    from tripfinger.base.errors import ConfigError
    from tripfinger.storage.outfolder import check_out_path
    monkeypatch.chdir(tmp_path)
    os.symlink("nowhere", "dangling")
    (tmp_path / "real").mkdir()
    os.symlink("real", "link")
    for bad, words in (("dangling", "symbolic link"), ("link", "symbolic link"),
                       (".", "current folder"), (str(tmp_path.parent), "current folder"),
                       ("x" * 250, "too long")):
        with pytest.raises(ConfigError, match=words):
            check_out_path(bad)
    for good in ("real", "new/sub", "x" * 200):
        check_out_path(good)


def test_leftovers_are_removed_only_with_tripfingers_marker(tmp_path):
    """A killed writer's stage (it carries the stage mark) is removed when the lock is next
    taken; a user's folder that only shares the name is refused and kept."""
    from tripfinger.base.errors import ConfigError
    from tripfinger.storage.resultdir import STAGE_MARK, locked, stage_path
    out = tmp_path / "r"
    stage = stage_path(out)
    stage.mkdir()
    (stage / STAGE_MARK).touch()
    (stage / "trajectory.h5").write_bytes(b"half")
    with locked(out):
        pass
    assert not stage.exists()
    stage.mkdir()
    (stage / "thesis.tex").write_text("mine\n")
    with pytest.raises(ConfigError, match="leftovers"):
        with locked(out):
            pass
    assert (stage / "thesis.tex").read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [stage.name]


def test_hand_values_are_checked_before_deriving():
    """A non-finite initial angle, a zero link and a zero radius in a hand file are refused
    by the value checks (the runtime's rules), each naming the key."""
    from derive import hand, parameters
    from tripfinger.base.errors import ConfigError
    from tripfinger.config.hand_values import check_hand
    text = (ROOT / "hands" / "two_finger.toml").read_text()
    for old, new, key in (("q0 = [0.0, 1.09, 0.95, -0.35]", "q0 = [0.0, nan, 0.95, -0.35]",
                           "q0[1]"),
                          ("l = [0.05, 0.03, 0.02]", "l = [0.05, 0.03, 0.0]", "middle.l[2]"),
                          ("r = 0.010", "r = -0.010", "middle.r")):
        h = hand.parse_hand(text.replace(old, new, 1), "hand", ROOT / "hands")
        with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
            check_hand(h, parameters, hand.HandError)


def test_deep_nesting_is_refused_before_any_parser_runs(tmp_path):
    """200 000 nested brackets: refused by the bracket count before json or tomllib recurse
    (json's C scanner recurses per level: with a raised recursion limit, as during a
    derivation, it would overflow the C stack and crash the process)."""
    from tripfinger.base import textfile
    from tripfinger.base.errors import ConfigError
    deep = "[" * 200_000 + "]" * 200_000
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(1_000_000)
    try:
        for kind, text in ((textfile.MANIFEST, deep), (textfile.CONFIG, f"a = {deep}\n")):
            f = tmp_path / f"deep.{kind.syntax}"
            f.write_text(text)
            with pytest.raises(ConfigError, match="nested deeper than 32"):
                textfile.read(f, kind)
    finally:
        sys.setrecursionlimit(limit)
    assert textfile.bracket_depth('a = ["[[[[", 1]  # ]]]]') == 1


def test_hand_files_are_read_bounded(tmp_path):
    """A hand file and the file its `extends` names are read with the same bounds as a
    configuration: a device or pipe is never opened, more than 1 MiB or non-UTF-8 is
    refused, each with one line naming the file."""
    from derive import hand
    (tmp_path / "dev.toml").write_text('extends = "/dev/zero"\n')
    (tmp_path / "big.toml").write_text("# " + "x" * (1 << 20) + "\n")
    (tmp_path / "huge.toml").write_text('extends = "big.toml"\n')
    (tmp_path / "bytes.toml").write_bytes(b'name = "\xff"\n')
    os.mkfifo(tmp_path / "pipe.toml")
    cases = {"dev.toml": "not a regular file", "huge.toml": "larger than 1 MiB",
             "bytes.toml": "not UTF-8", "pipe.toml": "not a regular file"}
    for name, words in cases.items():
        with pytest.raises(hand.HandError) as err:
            hand.load_hand(tmp_path / name)
        assert words in str(err.value) and "\n" not in str(err.value), (name, err.value)
