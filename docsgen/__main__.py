"""`make docs`: run every source (or `--only` some), write docs/numbers/*.json and the
figures, then rewrite the marked numbers and blocks of README.md and docs/*.md.

    python -m docsgen                 # everything (about 5 min on 2 cores)
    python -m docsgen --only spin     # one source, then re-render all documents
    python -m docsgen --render        # no runs: re-render from the JSON files
    python -m docsgen --check         # no runs: exit 1 if a document is not current
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import tempfile
import time
from pathlib import Path

from . import sources, tolerance
from .markers import DocsError, load_numbers, render
from .output import Output, write_record

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = ROOT / "docs" / "numbers"
IMG = ROOT / "docs" / "img"


def source_names() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(sources.__path__))


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def run_source(name: str, work: Path) -> None:
    module = importlib.import_module(f"{sources.__name__}.{name}")
    out = Output(name, IMG, work / name)
    out.work.mkdir(parents=True)
    t0 = time.perf_counter()
    print(f"docs: {name}: {module.COMMAND}", flush=True)
    module.produce(out)
    missing = [f for f in out.figures if not (IMG / f).is_file()]
    if missing:
        raise DocsError(f"{name}: figures not written: {', '.join(missing)}")
    tables = {k: t.to_json() for k, t in getattr(module, "TABLES", {}).items()}
    write_record(NUMBERS / f"{name}.json", out.record(module.COMMAND, module.TOLERANCE.to_json(),
                                                      tables))
    print(f"docs: {name}: {len(out.numbers)} numbers, {len(out.figures)} figures "
          f"in {time.perf_counter() - t0:.0f} s", flush=True)


def render_all(check: bool) -> list[Path]:
    """Rewrite (or, with check, only compare) every document; the ones that differ."""
    records = load_numbers(NUMBERS)
    numbers = {s: r["numbers"] for s, r in records.items()}
    table = tolerance.markdown(records)
    layouts = {s: r.get("tables", {}) for s, r in records.items()}
    stale = []
    for doc in documents():
        text = doc.read_text(encoding="utf-8")
        try:
            new = render(text, numbers, table, layouts)
        except DocsError as e:
            raise DocsError(f"{doc.relative_to(ROOT)}: {e}") from None
        if new != text:
            stale.append(doc)
            if not check:
                doc.write_text(new, encoding="utf-8")
    return stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m docsgen", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="+", metavar="SOURCE", choices=source_names())
    ap.add_argument("--render", action="store_true", help="no runs: re-render from the JSON")
    ap.add_argument("--check", action="store_true", help="no runs: fail if a document is stale")
    a = ap.parse_args(argv)
    try:
        if not (a.render or a.check):
            NUMBERS.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="tripfinger-docs-") as work:
                for name in a.only or source_names():
                    run_source(name, Path(work))
        stale = render_all(check=a.check)
    except DocsError as e:
        print(f"docs: {e}", file=sys.stderr)
        return 2
    for doc in stale:
        print(f"docs: {'stale' if a.check else 'updated'}: {doc.relative_to(ROOT)}")
    return 1 if a.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
