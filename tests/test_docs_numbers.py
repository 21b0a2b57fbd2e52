"""The numbers and figures of README.md and docs/ against the machine-readable outputs they
came from (docs/numbers/*.json, written by `make docs` from runs; see docsgen/__init__.py).

A marked number must print exactly as its JSON value formats; every key a document names
must exist and every stored number must be shown somewhere; every image in docs/img/ must
be written by a source; a decimal number outside the markers must be a declared input.
Whether the JSON still matches what the code computes is checked per source by the tests
of that source (e.g. tests/test_simulate.py re-measures Table I's numbers).
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from docsgen import compare, lint, tolerance
from docsgen.__main__ import documents
from docsgen.markers import (DocsError, block_marks, fenced, format_number, load_numbers,
                             number_marks, render, table_marks)
from docsgen.tables import Table, grid, shown_keys, stale_cells
from docsgen.tolerance import Rule, Tolerances, below, close, decade, exact, measured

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
        for m in table_marks(text):
            yield rel, "table", m


def layout(records, key: str) -> Table | None:
    source, _, name = key.partition(".")
    found = records.get(source, {}).get("tables", {}).get(name)
    return None if found is None else Table.from_json(found)


def test_every_marked_number_prints_its_stored_value(records):
    """Marked numbers, blocks and every cell of a generated table, against the JSON."""
    numbers = {s: r["numbers"] for s, r in records.items()}
    wrong = []
    for rel, kind, m in all_marks():
        source, _, name = m.key.partition(".")
        if kind == "table":
            t = layout(records, m.key)
            if t is None:
                wrong.append(f"{rel}:{m.line}: no table {name!r} in docs/numbers/{source}.json")
                continue
            wrong += [f"{rel}:{m.line + 1 + k}: table {m.key}, column {head!r}, shows {a!r}, "
                      f"its output is {b!r} (make docs, or python -m docsgen --render)"
                      for k, head, a, b in stale_cells(m.text, t, numbers[source], source)]
            continue
        if name not in numbers.get(source, {}):
            wrong.append(f"{rel}:{m.line}: {m.key} is not in docs/numbers/{source}.json")
            continue
        value = numbers[source][name]
        want = format_number(value, m.fmt) if kind == "n" else fenced(value)
        if m.text != want:
            wrong.append(f"{rel}:{m.line}: {m.key} shows {m.text!r}, its output is {want!r}"
                         " (make docs, or python -m docsgen --render)")
    assert not wrong, "\n".join(wrong)


def test_every_document_is_what_render_makes_of_it(records):
    """`python -m docsgen --check`: every marked number, block, table and generated region
    (the tolerances table) is current, to the byte."""
    numbers = {s: r["numbers"] for s, r in records.items()}
    table = tolerance.markdown(records)
    layouts = {s: r.get("tables", {}) for s, r in records.items()}
    stale = [doc.relative_to(ROOT).as_posix() for doc in documents()
             if render(doc.read_text(encoding="utf-8"), numbers, table, layouts)
             != doc.read_text(encoding="utf-8")]
    assert not stale, f"not current (python -m docsgen --render): {stale}"


def shown_keys_of(records) -> set[str]:
    """Every `source.name` a document shows: in a marker, a block or a cell of a table."""
    shown = set()
    for _, kind, m in all_marks():
        if kind != "table":
            shown.add(m.key)
        elif (t := layout(records, m.key)) is not None:
            source = m.key.partition(".")[0]
            shown |= {f"{source}.{k}" for k, _ in shown_keys(t)}
    return shown


def test_every_stored_number_is_shown(records):
    shown = shown_keys_of(records)
    unused = [f"{s}.{n}" for s, r in records.items() for n in r["numbers"]
              if f"{s}.{n}" not in shown]
    assert not unused, "stored in docs/numbers/ but shown nowhere: " + ", ".join(unused)


def test_every_stored_table_is_shown_and_is_what_its_source_declares(records):
    """A record's tables are its source's TABLES (what its code writes on the next run), and
    each is shown somewhere."""
    import importlib
    shown = {m.key for _, kind, m in all_marks() if kind == "table"}
    for s, r in records.items():
        module = importlib.import_module(f"docsgen.sources.{s}")
        declared = {k: t.to_json() for k, t in getattr(module, "TABLES", {}).items()}
        assert r.get("tables", {}) == declared, f"{s}.json's tables are not {s}.py's TABLES"
        assert {f"{s}.{k}" for k in declared} <= shown, s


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
    layouts = {s: r.get("tables", {}) for s, r in load_numbers(NUMBERS).items()}
    found, unused = lint.scan(ROOT, lint.load_config(NUMBERS / "literals.toml"), layouts)
    assert not found, ("decimal numbers neither marked nor declared inputs (<!--inputs: ...-->"
                       " in the markdown, or docs/numbers/literals.toml):\n" + "\n".join(
                           f"{u.file}:{u.line}: {u.token}   | {u.context}" for u in found))
    assert not unused, "stale input declarations:\n" + "\n".join(unused)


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


def test_lint_finds_unmarked_decimals_and_skips_code_marks_and_declared_inputs(tmp_path):
    """Planted: an undeclared literal (1.147 outside its declaration's section, 2.0e-3), a
    declared token that occurs nowhere (4.5), a renamed heading (nothing keyed by it)."""
    (tmp_path / "docs").mkdir()
    doc = tmp_path / "README.md"
    doc.write_text(
        "# T\nrate 1.147 s⁻¹, marked <!--n:s.a-->0.161<!--/n-->, `code 2.5`, input 1e-8,\n"
        "```\n3.25 in a fence\n```\nversion 3.8.2, §12, (45), DOP853, [l](https://example.org/v1.5)\n"
        "## Speed\n<!--measured: make bench, this machine-->bench 0.350 s<!--/measured-->\n"
        "## After\n<!--inputs: 1.147 4.5 — an input of the run-->\nlast 2.0e-3, 1.147\n"
        "### Sub\nstill 1.147\n## Next\nagain 1.147\n", encoding="utf-8")
    cfg = {"files": {"README.md": {"literals": ["1e-8"]}}}
    found, unused = lint.scan(tmp_path, cfg)
    assert [(u.line, u.token) for u in found] == [(2, "1.147"), (11, "2.0e-3"), (15, "1.147")]
    assert unused == ["README.md:10: declared 4.5 occurs nowhere in its section"]
    doc.write_text(doc.read_text(encoding="utf-8").replace("## After", "## Renamed"),
                   encoding="utf-8")
    assert lint.scan(tmp_path, cfg) == (found, unused)
    assert [(u.line, u.token) for u in lint.unmarked(tmp_path, {})][:2] == [(2, "1.147"),
                                                                             (2, "1e-8")]


@pytest.mark.parametrize("text, message", [
    ("<!--inputs: 1e-8-->\n", "' — ' and why"),
    ("<!--inputs:  — no numbers-->\n", "' — ' and why"),
    ("<!--measured: a bench-->0.35 s\n", "not closed"),
    ("<!--measured: -->0.35 s<!--/measured-->\n", "says why"),
    ("<!--measured: a-->1.5<!--measured: b-->2.5<!--/measured-->\n", "do not nest"),
])
def test_lint_refuses_malformed_declarations(tmp_path, text, message):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("# T\n" + text, encoding="utf-8")
    with pytest.raises(DocsError, match=message):
        lint.scan(tmp_path, {})


def test_lint_refuses_the_old_heading_keyed_sections(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text("# T\n", encoding="utf-8")
    with pytest.raises(DocsError, match="heading text"):
        lint.scan(tmp_path, {"files": {"README.md": {"sections": {"T": {"exempt": True}}}}})


# --- the tolerances stored with the numbers -------------------------------------------------

def test_every_record_stores_the_tolerance_its_source_declares(records):
    """What the record says is what the source's code writes on its next run (TOLERANCE),
    every rule says why, and no override pattern is dead (reaches no stored key)."""
    import importlib
    for s, r in records.items():
        module = importlib.import_module(f"docsgen.sources.{s}")
        assert r["tolerance"] == module.TOLERANCE.to_json(), (
            f"{s}.json's tolerance is not docsgen/sources/{s}.py's TOLERANCE")
        tol = Tolerances.from_json(r["tolerance"])
        assert tol.unused_patterns(r["numbers"]) == [], s
        for key, value in r["numbers"].items():
            assert tol.rule(key, value).why.strip(), (s, key)


def test_a_number_drifting_beyond_its_stored_tolerance_is_caught(records):
    """Planted drifts: every reproduced number of every record moved just beyond its rule
    fails the freshness check, and moved just inside it passes."""
    for s, r in records.items():
        tol = Tolerances.from_json(r["tolerance"])
        for key, old in r["numbers"].items():
            rule = tol.rule(key, old)
            if not rule.reproduced:
                continue
            inside, beyond = drifted(rule, old)
            assert rule.agrees(inside, old), (s, key, inside, old)
            assert not rule.agrees(beyond, old), (s, key, beyond, old, rule.describe())
    (s, key), old = next(((s, k), v) for s, r in records.items() for k, v in r["numbers"].items()
                         if isinstance(v, float) and Tolerances.from_json(r["tolerance"])
                         .rule(k, v).kind == "close")
    _, beyond = drifted(compare.rule(s, key), old)
    assert compare.mismatches(s, {key: old}) == []
    (line,) = compare.mismatches(s, {key: beyond})
    assert line.startswith(f"{key}: measured") and "tolerance: rel" in line
    assert compare.mismatches(s, {"no_such_number": 1.0}) == [f"no_such_number: not in {s}.json"]


def drifted(rule: Rule, old):
    """A fresh value just inside and one just beyond `rule` around the stored `old`."""
    if isinstance(old, str):
        return old, old + " (changed)"
    if rule.kind == "exact":
        return old, old + 1 if isinstance(old, int) else math.nextafter(old, math.inf)
    if rule.kind == "below":
        return rule.bound * 0.5, rule.bound * 1.5
    if rule.kind == "decade":
        if old == 0:
            return 0.0, 2 * rule.abs + 1.0
        return old * 9.0, old * 11.0 + math.copysign(rule.abs, old) * 2
    width = max(rule.rel * abs(old), rule.abs)
    if isinstance(old, int) and width < 1:
        return old, old + 1
    return old + 0.5 * width, old + 1.5 * width if width else math.nextafter(old, math.inf)


@pytest.mark.parametrize("rule, fresh, stored, ok", [
    (close(1e-6, "r"), 1.0 + 0.9e-6, 1.0, True),
    (close(1e-6, "r"), 1.0 + 1.1e-6, 1.0, False),
    (close(0.0, "grid", abs=1e-3), 5.0009, 5.0, True),
    (close(0.0, "grid", abs=1e-3), 5.0011, 5.0, False),
    (exact("n"), 3, 3, True), (exact("n"), 4, 3, False),
    (decade("d"), 9e-12, 1e-12, True), (decade("d"), 1.1e-10, 1e-11, False),
    (decade("d"), -1e-12, 1e-12, False), (decade("d"), 0.0, 0.0, True),
    (decade("d", floor=1e-15), 2e-16, 0.0, True), (decade("d", bound=1e-6), 2e-6, 1e-6, False),
    (below(1e-12, "b"), 5e-13, 1e-16, True), (below(1e-12, "b"), 2e-12, 1e-16, False),
    (close(1e-6, "r"), "passed", "passed", True), (close(1e-6, "r"), "FAILED", "passed", False),
])
def test_tolerance_rules(rule, fresh, stored, ok):
    assert rule.agrees(fresh, stored) is ok
    assert Rule.from_json(rule.to_json()) == rule


def test_tolerance_overrides_first_match_wins_and_integers_default_exact():
    tol = Tolerances(close(1e-6, "default"), {"a_settle *_settle": close(0.0, "grid", abs=1e-3),
                                              "*": exact("the rest")})
    assert tol.rule("x_settle", 1.0).abs == 1e-3 and tol.rule("y", 1.0).kind == "exact"
    bare = Tolerances(close(1e-6, "default"))
    assert bare.rule("steps", 8189).kind == "exact" and bare.rule("speed", 0.1).kind == "close"
    steps = Tolerances(close(1e-6, "default"), {"steps": close(1e-3, "a few steps")})
    assert steps.rule("steps", 8189).rel == 1e-3       # an integer's own override wins
    assert compare.rule("stability", "steps_10s").rel == 1e-3
    assert tol.unused_patterns(["x_settle"]) == ["*"]
    with pytest.raises(ValueError, match="why"):
        close(1e-6, " ")
    with pytest.raises(ValueError, match="not compared"):
        measured("a wall time").agrees(1.0, 2.0)


# --- generated tables -----------------------------------------------------------------------

NUMBERS_T = {"s": {"a_x": 0.16134, "b_x": -2.5, "a_ok": "yes", "b_ok": "no", "n": 7}}
TABLE_T = Table(["case", "x [m]", "ok"],
                [["{n:d} runs, R = 12.9 mm", "–", "{{braces}}"]]
                + grid(["{%_x:.2f}", "{%_ok} (50 %)"], [("A", "a"), ("B", "b")]))
SHOWN_T = ("| case | x [m] | ok |\n|---|---|---|\n| 7 runs, R = 12.9 mm | – | {braces} |\n"
           "| A | 0.16 | yes (50 %) |\n| B | −2.50 | no (50 %) |\n")


def test_a_table_renders_from_its_layout_and_a_planted_stale_cell_is_caught():
    layouts = {"s": {"t": TABLE_T.to_json()}}
    doc = "text\n<!--table:s.t-->\n| old |\n<!--/table-->\nmore\n"
    new = render(doc, NUMBERS_T, tables=layouts)
    assert new == f"text\n<!--table:s.t-->\n{SHOWN_T}\n<!--/table-->\nmore\n"
    assert render(new, NUMBERS_T, tables=layouts) == new
    (m,) = table_marks(new)
    assert stale_cells(m.text, TABLE_T, NUMBERS_T["s"], "s") == []
    planted = m.text.replace("| B | −2.50 |", "| B | −2.49 |")
    assert stale_cells(planted, TABLE_T, NUMBERS_T["s"], "s") == [(4, "x [m]", "−2.49", "−2.50")]
    dropped = m.text.replace("| A | 0.16 | yes (50 %) |\n", "")
    assert [(k, a, b) for k, _, a, b in stale_cells(dropped, TABLE_T, NUMBERS_T["s"], "s")][:1] \
        == [(3, "B", "A")]
    assert shown_keys(TABLE_T) == [("n", "d"), ("a_x", ".2f"), ("a_ok", ".3g"), ("b_x", ".2f"),
                                   ("b_ok", ".3g")]
    with pytest.raises(DocsError, match="no number 'c_x'"):
        render(doc, NUMBERS_T, tables={"s": {"t": Table(["x"], [["{c_x}"]]).to_json()}})
    with pytest.raises(DocsError, match="no table 'u'"):
        render(doc.replace("s.t", "s.u"), NUMBERS_T, tables=layouts)
    with pytest.raises(DocsError, match="differ in length"):
        Table(["a", "b"], [["1"]])
    with pytest.raises(DocsError, match="unexpanded"):
        Table(["a"], [["{%_x}"]])


def test_lint_reads_a_generated_tables_own_text_not_its_numbers(tmp_path):
    """The table's numbers come from the JSON; a decimal in its own text (a label) is prose:
    undeclared it is caught, declared it passes."""
    (tmp_path / "docs").mkdir()
    doc = tmp_path / "README.md"
    layouts = {"s": {"t": TABLE_T.to_json()}}
    doc.write_text(f"# T\n<!--table:s.t-->\n{SHOWN_T}\n<!--/table-->\n", encoding="utf-8")
    found, _ = lint.scan(tmp_path, {}, layouts)
    assert [(u.line, u.token) for u in found] == [(5, "12.9")]
    doc.write_text(f"# T\n<!--inputs: 12.9 — the radius of the example [mm]-->\n"
                   f"<!--table:s.t-->\n{SHOWN_T}\n<!--/table-->\n", encoding="utf-8")
    assert lint.scan(tmp_path, {}, layouts) == ([], [])
