"""`make mutants`: apply each curated mutant (mutants/mutants.toml) to a scratch copy of the
repository, one at a time, and check that the test suite kills it.

For each mutant: copy the repository (without .venv, results, .git, caches) to a scratch
folder, replace the mutant's `old` snippet (exactly one occurrence, else the run stops with a
STALE line), re-derive generated/ there when the mutant edits derive/ (and check that the
generated C changed), check that the scratch copy's code is what Python imports, then run the
mutant's relevant test files. The failing tests are its killers; a killer not marked
`@pytest.mark.pin` means it is killed with the pins deselected (`-m "not pin"`: the test
outcomes do not depend on which other tests run, so one run tells both). A mutant that no
relevant test kills, or only a pin, is re-run on the whole suite (with `-m "not pin"` in the
second case). The regenerate-and-diff test never counts: after re-deriving it passes, and
for a derive/ edit without re-deriving it would catch the edit, not the physics.

Prints a table and `killed K of N`; exits 0 only if every mutant is killed without pins.
Usage: python mutants/run.py [--jobs J] [--only ID ...] [--keep]
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIST = ROOT / "mutants" / "mutants.toml"
IGNORE = shutil.ignore_patterns(".venv", "results", ".git", "__pycache__", ".pytest_cache",
                                "*.egg-info", "build", "dist")
REGEN_TEST = "tests/test_generated_current.py::test_generated_is_current"
FIELDS = {"id": str, "breaks": str, "file": str, "old": str, "new": str, "derive": bool,
          "tests": list}
# Optional: `unshipped = true` marks a derive/ mutant in code no shipped hand runs (an importer,
# a face only example hands use): generated/ is not re-derived (its C could not change) and
# `derive` is false; its tests derive their own hands from the scratch copy's derive/.
OPTIONAL = {"unshipped": bool}


@dataclass
class Mutant:
    id: str
    breaks: str
    file: str
    old: str
    new: str
    derive: bool
    tests: list[str]
    unshipped: bool = False


@dataclass
class Outcome:
    mutant: Mutant
    killers: list[str] = field(default_factory=list)
    non_pin_killers: list[str] = field(default_factory=list)
    full_suite: bool = False
    error: str = ""
    seconds: float = 0.0
    phases: dict[str, float] = field(default_factory=dict)   # derive, relevant, full [s]

    @property
    def killed(self) -> bool:
        return bool(self.killers)

    @property
    def killed_without_pins(self) -> bool:
        return bool(self.non_pin_killers)


def load(path: Path = LIST) -> list[Mutant]:
    """The mutant list, each entry checked for its fields and types (one clear line if not)."""
    data = tomllib.loads(path.read_text())
    out = []
    for i, entry in enumerate(data.get("mutant", [])):
        missing = [k for k in FIELDS if k not in entry]
        wrong = [k for k, t in {**FIELDS, **OPTIONAL}.items()
                 if k in entry and not isinstance(entry[k], t)]
        extra = sorted(set(entry) - set(FIELDS) - set(OPTIONAL))
        if missing or wrong or extra:
            raise SystemExit(f"{path.name}: mutant #{i + 1} ({entry.get('id', '?')}): missing "
                             f"{missing}, wrong type {wrong}, unknown {extra}")
        out.append(Mutant(**{k: entry[k] for k in (*FIELDS, *OPTIONAL) if k in entry}))
    ids = [m.id for m in out]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise SystemExit(f"{path.name}: duplicate mutant ids {dup}")
    return out


def stale(m: Mutant, root: Path = ROOT) -> str | None:
    """Why the mutant cannot be applied to `root` (None if its `old` occurs exactly once)."""
    path = root / m.file
    if not path.is_file():
        return f"STALE mutant {m.id}: {m.file} does not exist; update mutants/mutants.toml"
    n = path.read_text().count(m.old)
    if n != 1:
        return (f"STALE mutant {m.id}: its `old` snippet occurs {n} times in {m.file} "
                f"(must be exactly once); update mutants/mutants.toml")
    if m.old == m.new:
        return f"STALE mutant {m.id}: `old` and `new` are the same"
    missing = [t for t in m.tests if not (root / t).is_file()]
    if missing:
        return f"STALE mutant {m.id}: relevant test files {missing} do not exist"
    return None


def _env(scratch: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(scratch), MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    env.setdefault("TRIPFINGER_CACHE", str(Path(tempfile.gettempdir()) / "tripfinger-mutants"))
    return env


def _run(cmd: list[str], scratch: Path, timeout: float = 1800) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=scratch, env=_env(scratch), capture_output=True, text=True,
                          timeout=timeout)


def _manifest_hashes(gen: Path) -> dict[str, str]:
    """The C hash of every model folder under generated/, the Coulomb ones (<hand>/coulomb/)
    included: a derive/ mutant may change only those."""
    return {str(m.parent.relative_to(gen)): json.loads(m.read_text())["c_sources_sha256"]
            for m in sorted(gen.rglob("manifest.json"))}


def _imports_from(scratch: Path) -> str | None:
    """None if Python, run as the tests run, imports tripfinger, derive and generated/ from
    the scratch copy (not the editable install), else what it imports instead."""
    code = ("import tripfinger, derive; from tripfinger.compiled import model; "
            "print(tripfinger.__file__); print(derive.__file__); print(model.generated_dir())")
    proc = _run([sys.executable, "-c", code], scratch)
    if proc.returncode != 0:
        return f"import failed: {proc.stderr.strip().splitlines()[-1:]}"
    for line in proc.stdout.split():
        if not Path(line).resolve().is_relative_to(scratch.resolve()):
            return f"imports {line} instead of the scratch copy"
    return None


def _pytest(scratch: Path, args: list[str], tag: str) -> tuple[list[str], str]:
    """Failing or erroring test ids of one pytest run, and the tail of its output."""
    xml = scratch / f".junit-{tag}.xml"
    proc = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                 f"--junitxml={xml}", "--deselect", REGEN_TEST, *args], scratch)
    if not xml.is_file():
        return [f"<pytest did not run: rc {proc.returncode}>"], proc.stdout[-2000:]
    failed = []
    for case in ET.parse(xml).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            failed.append(f"{case.get('classname', '').replace('.', '/')}.py::{case.get('name')}"
                          .replace("tests/", "", 1))
    if proc.returncode not in (0, 1, 5) and not failed:
        failed.append(f"<pytest exit {proc.returncode}>")
    return failed, proc.stdout[-2000:]


def pin_tests(scratch: Path) -> set[str]:
    """Ids of the tests marked pin (collected once from the unmutated copy)."""
    proc = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                 "--collect-only", "-m", "pin"], scratch)
    return {line.strip().replace("tests/", "", 1) for line in proc.stdout.splitlines()
            if "::" in line}


def run_one(m: Mutant, pins: set[str], base: Path, workdir: Path, keep: bool) -> Outcome:
    """Apply one mutant to a copy of `base` (the snapshot of the repository taken at start)."""
    t0 = time.perf_counter()
    out = Outcome(m)
    scratch = Path(tempfile.mkdtemp(prefix=f"{m.id}-", dir=workdir))
    try:
        shutil.copytree(base, scratch, ignore=IGNORE, dirs_exist_ok=True)
        why = stale(m, scratch)
        if why:
            out.error = why
            return out
        path = scratch / m.file
        path.write_text(path.read_text().replace(m.old, m.new))
        if m.derive:
            t = time.perf_counter()
            before = _manifest_hashes(scratch / "generated")
            proc = _run([sys.executable, "-m", "derive", "--out", str(scratch / "generated")],
                        scratch)
            if proc.returncode != 0:
                out.error = "derive failed: " + (proc.stderr.strip().splitlines() or ["?"])[-1]
                return out
            if _manifest_hashes(scratch / "generated") == before:
                out.error = "no effect: the re-derived C is unchanged (an equivalent mutant)"
                return out
            out.phases["derive"] = time.perf_counter() - t
        wrong = _imports_from(scratch)
        if wrong:
            out.error = wrong
            return out
        t = time.perf_counter()
        failed, _ = _pytest(scratch, m.tests, "relevant")
        out.phases["relevant"] = time.perf_counter() - t
        if not failed:
            out.full_suite = True
            t = time.perf_counter()
            failed, _ = _pytest(scratch, [], "full")
            out.phases["full"] = time.perf_counter() - t
        out.killers = failed
        out.non_pin_killers = [t for t in failed if t not in pins]
        if failed and not out.non_pin_killers:
            out.full_suite = True
            out.non_pin_killers, _ = _pytest(scratch, ["-m", "not pin"], "nopin")
        return out
    finally:
        out.seconds = time.perf_counter() - t0
        if not keep:
            shutil.rmtree(scratch, ignore_errors=True)


def _short(tests: list[str], n: int = 3) -> str:
    names = [t.split("::")[-1] for t in tests]
    return ", ".join(names[:n]) + (f" (+{len(names) - n})" if len(names) > n else "")


def report(outcomes: list[Outcome], wall: float) -> str:
    w = max(len(o.mutant.id) for o in outcomes)
    lines = [f"{'mutant':<{w}}  {'killed':<6}  {'no pins':<7}  {'s':>5}  killed by"]
    for o in outcomes:
        by = o.error if o.error and not o.killers else _short(o.killers)
        if o.full_suite:
            by += "  [full suite]"
        lines.append(f"{o.mutant.id:<{w}}  {'yes' if o.killed else 'NO':<6}  "
                     f"{'yes' if o.killed_without_pins else 'NO':<7}  {o.seconds:5.0f}  {by}")
    k = sum(o.killed for o in outcomes)
    k0 = sum(o.killed_without_pins for o in outcomes)
    lines.append(f"wall time {wall:.0f} s; killed without pins: {k0} of {len(outcomes)}")
    lines.append(f"killed {k} of {len(outcomes)}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="make mutants", description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="mutants run at once (default 2)")
    ap.add_argument("--only", nargs="+", metavar="ID", help="run only these mutants")
    ap.add_argument("--keep", action="store_true", help="keep the scratch copies")
    args = ap.parse_args(argv)
    mutants = load()
    if args.only:
        unknown = sorted(set(args.only) - {m.id for m in mutants})
        if unknown:
            print(f"unknown mutant ids: {', '.join(unknown)}", file=sys.stderr)
            return 2
        mutants = [m for m in mutants if m.id in args.only]
    problems = [p for p in (stale(m) for m in mutants) if p]
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    workdir = Path(tempfile.mkdtemp(prefix="tripfinger-mutants-"))
    try:
        base = workdir / "unmutated"
        shutil.copytree(ROOT, base, ignore=IGNORE)
        pins = pin_tests(base)
        print(f"{len(mutants)} mutants, {len(pins)} pin tests, {args.jobs} at a time; "
              f"scratch copies in {workdir}", flush=True)
        with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            futures = {pool.submit(run_one, m, pins, base, workdir, args.keep): m for m in mutants}
            done = {}
            for fut in cf.as_completed(futures):
                o = fut.result()
                done[o.mutant.id] = o
                ph = ", ".join(f"{k} {v:.0f} s" for k, v in o.phases.items())
                print(f"  {o.mutant.id}: {'killed' if o.killed else 'SURVIVED'} "
                      f"({o.seconds:.0f} s: {ph}){' ' + o.error if o.error else ''}", flush=True)
        outcomes = [done[m.id] for m in mutants]
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)
    print(report(outcomes, time.perf_counter() - t0))
    return 0 if all(o.killed_without_pins and not o.error for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
