"""Decimal numbers in the docs that no marker carries: each must be a result taken from a
source (marked) or an input, definition or parameter declared where it is written.

Only decimals (`0.161`, `1.9e-3`, `1e-8`) are checked: integers are too often equation,
section, joint or finger numbers to tell apart. Skipped: fenced and inline code, markers,
blocks, the tolerances table and the numbers of generated tables (a generated table's own
text, its labels and headers, is checked like prose), HTML comments, link targets, and what
is declared:

- in the markdown, `<!--inputs: 1e-8 1e-10 — the default rtol, atol-->`: the listed tokens
  are inputs from the declaration to the next heading of the same or a higher level than
  the one it stands under (the end of the file if none); the reason after " — " is required,
  and a listed token that does not occur there is an error (a stale declaration);
- in the markdown, `<!--measured: why-->` … `<!--/measured-->`: a passage whose numbers are
  measurements of the tool itself (bench figures, wall times), which name their command and
  machine, not results a source reproduces;
- in docs/numbers/literals.toml, per file: `literals` (allowed anywhere in the file) or
  `exempt = true` (the whole file: docs/README-bench.md, docs/equations.md).
Renaming a heading changes none of this.
"""
from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .markers import BLOCK, FENCE, INLINE_CODE, NUMBER, TABLE, TOLERANCES, DocsError, table_text

DECIMAL = re.compile(r"(?<![\w.])(?:\d+\.\d+(?:e[−-]?\d+)?|\d+e[−-]?\d+)(?![\w]|\.\d)")
COMMENT = re.compile(r"<!--.*?-->", re.S)
LINK_TARGET = re.compile(r"\]\([^)]*\)")
HEADING = re.compile(r"^(#+)\s+(.*?)\s*$", re.M)
INPUTS = re.compile(r"<!--inputs:(?P<body>.*?)-->", re.S)
MEASURED = re.compile(r"<!--measured:(?P<why>.*?)-->.*?<!--/measured-->", re.S)
OPEN_MEASURED = re.compile(r"<!--(/?)measured\b")
REASON = " — "


@dataclass(frozen=True)
class Unmarked:
    file: str
    line: int
    token: str
    context: str


@dataclass
class Inputs:
    """One `<!--inputs: ... — why-->` declaration and the character range it covers."""
    line: int
    tokens: frozenset[str]
    start: int
    end: int
    used: set[str]


def blank(text: str, pattern: re.Pattern) -> str:
    """`text` with every match of `pattern` replaced by spaces (newlines kept, so line
    numbers do not move)."""
    return pattern.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def section_end(headings: list[re.Match], at: int, length: int) -> int:
    """Where the section holding position `at` ends: the next heading of the same or a
    higher level than the last heading before `at` (the end of the text if none)."""
    before = [h for h in headings if h.start() < at]
    level = len(before[-1].group(1)) if before else 0
    return next((h.start() for h in headings if h.start() > at and len(h.group(1)) <= level),
                length)


def line_of(text: str, at: int) -> int:
    return text.count("\n", 0, at) + 1


def declarations(rel: str, text: str) -> list[Inputs]:
    """The inputs declarations of one document (not those shown as code)."""
    code = blank(text, FENCE)
    code = blank(code, INLINE_CODE)
    headings = list(HEADING.finditer(code))
    out = []
    for m in INPUTS.finditer(code):
        line = line_of(text, m.start())
        tokens, sep, why = m.group("body").partition(REASON)
        if not sep or not why.strip() or not tokens.split():
            raise DocsError(f"{rel}:{line}: an inputs declaration lists its numbers, then "
                            f"' — ' and why: <!--inputs: 1e-8 — the default rtol-->")
        out.append(Inputs(line, frozenset(tokens.split()), m.start(),
                          section_end(headings, m.start(), len(text)), set()))
    return out


def check_measured(rel: str, text: str) -> None:
    """Every `<!--measured: why-->` has its reason and its `<!--/measured-->`, unnested."""
    depth = 0
    code = blank(blank(text, FENCE), INLINE_CODE)
    for m in OPEN_MEASURED.finditer(code):
        depth += -1 if m.group(1) else 1
        if depth not in (0, 1):
            raise DocsError(f"{rel}:{line_of(text, m.start())}: measured regions do not nest "
                            "and each closes once")
    if depth:
        raise DocsError(f"{rel}: a <!--measured: ...--> region is not closed")
    for m in MEASURED.finditer(code):
        if not m.group("why").strip():
            raise DocsError(f"{rel}:{line_of(text, m.start())}: a measured region says why")


def table_literals(text: str, layouts: dict[str, dict]) -> str:
    """`text` with each generated table's body replaced by the table's own text (its fields
    left empty), line for line and padded to the same lengths so positions do not move."""
    def one(m: re.Match) -> str:
        old = m.group("text").split("\n")
        new = table_text(m.group("key"), {}, layouts, blank=True).split("\n")
        new = (new + [""] * len(old))[:len(old)]
        body = "\n".join(n[:len(o)].ljust(len(o)) for n, o in zip(new, old))
        return m.group(0)[:m.start("text") - m.start()] + body + m.group(0)[m.end("text") - m.start():]
    return TABLE.sub(one, text)


def scan(root: Path, config: dict, tables: dict[str, dict] | None = None
         ) -> tuple[list[Unmarked], list[str]]:
    """(the decimals neither marked nor declared, the declared tokens that occur nowhere in
    their declaration's range). `config["files"]`: per file `literals` and `exempt`;
    `tables`: the stored table layouts, {source: {name: layout}}."""
    out, unused = [], []
    files = config.get("files", {})
    docs = [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
    for doc in docs:
        rel = doc.relative_to(root).as_posix()
        spec = files.get(rel, {})
        if "sections" in spec:
            raise DocsError(f"literals for {rel}: sections keyed by heading text are gone; "
                            "declare <!--inputs: ... — why--> in the markdown instead")
        if spec.get("exempt", False):
            continue
        text = doc.read_text(encoding="utf-8")
        check_measured(rel, text)
        decl = declarations(rel, text)
        scan_text = table_literals(text, tables or {})
        for pattern in (FENCE, BLOCK, TOLERANCES, MEASURED, NUMBER, COMMENT,
                        INLINE_CODE, LINK_TARGET):
            scan_text = blank(scan_text, pattern)
        lines = text.splitlines()
        literals = set(spec.get("literals", []))
        for m in DECIMAL.finditer(scan_text):
            token, at = m.group(0), m.start()
            covering = [d for d in decl if d.start <= at < d.end and token in d.tokens]
            for d in covering:
                d.used.add(token)
            if covering or token in literals:
                continue
            line = line_of(scan_text, at)
            out.append(Unmarked(rel, line, token, lines[line - 1].strip()[:120]))
        unused += [f"{rel}:{d.line}: declared {t} occurs nowhere in its section"
                   for d in decl for t in sorted(d.tokens - d.used)]
    return out, unused


def unmarked(root: Path, config: dict, tables: dict[str, dict] | None = None) -> list[Unmarked]:
    return scan(root, config, tables)[0]


def load_config(path: Path) -> dict:
    with path.open("rb") as f:
        return tomllib.load(f)
