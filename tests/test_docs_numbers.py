"""The numbers and figures of README.md and docs/ against the machine-readable outputs they
came from (docs/numbers/*.json, written by `make docs` from runs; see docsgen/__init__.py).

A marked number must print exactly as its JSON value formats; every key a document names
must exist and every stored number must be shown somewhere; every image in docs/img/ must
be written by a source; a decimal number outside the markers must be a declared input.
Whether the JSON still matches what the code computes is checked per source by the tests
of that source (e.g. tests/test_simulate.py re-measures Table I's numbers).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from docsgen import lint
from docsgen.__main__ import documents
from docsgen.markers import (DocsError, block_marks, fenced, format_number, load_numbers,
                             number_marks, render)

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = ROOT / "docs" / "numbers"


@pytest.fixture(scope="module")
def records():
    return load_numbers(NUMBERS)


def all_marks():
    for doc in documents():
        text = doc.read_text(encoding="utf-8")
        rel = doc.relative_to(ROOT).as_posix()
        for m in number_marks(text):
            yield rel, "n", m
        for m in block_marks(text):
            yield rel, "block", m


def test_every_marked_number_prints_its_stored_value(records):
    numbers = {s: r["numbers"] for s, r in records.items()}
    wrong = []
    for rel, kind, m in all_marks():
        source, _, name = m.key.partition(".")
        if name not in numbers.get(source, {}):
            wrong.append(f"{rel}:{m.line}: {m.key} is not in docs/numbers/{source}.json")
            continue
        value = numbers[source][name]
        want = format_number(value, m.fmt) if kind == "n" else fenced(value)
        if m.text != want:
            wrong.append(f"{rel}:{m.line}: {m.key} shows {m.text!r}, its output is {want!r}"
                         " (make docs, or python -m docsgen --render)")
    assert not wrong, "\n".join(wrong)


def test_every_stored_number_is_shown(records):
    shown = {m.key for _, _, m in all_marks()}
    unused = [f"{s}.{n}" for s, r in records.items() for n in r["numbers"]
              if f"{s}.{n}" not in shown]
    assert not unused, "stored in docs/numbers/ but shown nowhere: " + ", ".join(unused)


def test_every_figure_in_docs_img_is_written_by_a_source(records):
    claimed = {f for r in records.values() for f in r["figures"]}
    present = {p.name for p in (ROOT / "docs" / "img").iterdir()}
    assert present - claimed == set(), f"images no source writes: {sorted(present - claimed)}"
    assert claimed - present == set(), f"figures missing: {sorted(claimed - present)}"


def test_every_record_says_how_it_was_made(records):
    for s, r in records.items():
        assert r["command"].strip(), s
        assert {"date", "tripfinger", "machine"} <= set(r["generated"]), s


def test_no_unmarked_decimal_outside_the_declared_inputs():
    found = lint.unmarked(ROOT, lint.load_config(NUMBERS / "literals.toml"))
    assert not found, ("decimal numbers neither marked nor declared inputs in "
                       "docs/numbers/literals.toml:\n" + "\n".join(
                           f"{u.file}:{u.line}: {u.token}   | {u.context}" for u in found))


# --- the machinery itself -------------------------------------------------------------

@pytest.mark.parametrize("value, fmt, shown", [
    (0.16134, ".3g", "0.161"),
    (0.0018934, ".2g", "0.0019"),
    (0.0018934, ".2e", "1.89e-3"),
    (2.84e-5, ".3g", "2.84e-5"),
    (-0.04581, ".3g", "−0.0458"),
    (0.04581, "+.3g", "+0.0458"),
    (10101.2, ",.0f", "10,101"),
    (16, "d", "16"),
    (1.5e12, ".2g", "1.5e12"),
    ("success", "", "success"),
])
def test_format_number(value, fmt, shown):
    assert format_number(value, fmt or ".3g") == shown


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, None, [1.0]])
def test_format_number_refuses_what_it_cannot_show(value):
    with pytest.raises(DocsError):
        format_number(value)


def test_render_rewrites_marks_and_detects_a_planted_stale_number():
    numbers = {"s": {"a": 0.16134, "b": -2.5e-7, "out": "line 1\nline 2\n"}}
    doc = ("| x | <!--n:s.a-->0.2<!--/n--> |\nb = <!--n:s.b:.2g-->1<!--/n--> m\n"
           "<!--block:s.out-->\n```text\nold\n```\n<!--/block-->\n")
    new = render(doc, numbers)
    assert new == ("| x | <!--n:s.a-->0.161<!--/n--> |\nb = <!--n:s.b:.2g-->−2.5e-7<!--/n--> m\n"
                   "<!--block:s.out-->\n```text\nline 1\nline 2\n```\n<!--/block-->\n")
    assert render(new, numbers) == new
    (b,) = block_marks(new)
    assert b.text == fenced(numbers["s"]["out"])  # what the test above compares a block with
    marks = number_marks(new)
    assert [(m.key, m.fmt, m.text, m.line) for m in marks] == [
        ("s.a", ".3g", "0.161", 1), ("s.b", ".2g", "−2.5e-7", 2)]
    example = "write `<!--n:KEY:FMT-->` before, `<!--/n-->` after\n```\n<!--n:s.a-->9<!--/n-->\n```\n"
    assert render(example, numbers) == example and number_marks(example) == []
    with pytest.raises(DocsError, match="no number 'c'"):
        render("<!--n:s.c-->1<!--/n-->", numbers)
    with pytest.raises(DocsError, match="no source"):
        render("<!--n:t.a-->1<!--/n-->", numbers)


def test_lint_finds_unmarked_decimals_and_skips_code_marks_and_exempt_sections(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(
        "# T\nrate 1.147 s⁻¹, marked <!--n:s.a-->0.161<!--/n-->, `code 2.5`, input 1e-8,\n"
        "```\n3.25 in a fence\n```\nversion 3.8.2, §12, (45), DOP853, [l](https://example.org/v1.5)\n"
        "## Speed\nbench 0.350 s\n## After\nlast 2.0e-3\n", encoding="utf-8")
    cfg = {"files": {"README.md": {"literals": ["1e-8"], "sections": {
        "Speed": {"exempt": True}, "After": {"literals": ["1.147"]}}}}}
    found = lint.unmarked(tmp_path, cfg)
    assert [(u.line, u.token) for u in found] == [(2, "1.147"), (10, "2.0e-3")]
