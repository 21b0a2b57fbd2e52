"""Decimal numbers in the docs that no marker carries: each must be a result taken from a
source (marked) or an input, definition or parameter declared in docs/numbers/literals.toml.

Only decimals (`0.161`, `1.9e-3`, `1e-8`) are checked: integers are too often equation,
section, joint or finger numbers to tell apart. Skipped: fenced and inline code, markers,
HTML comments, link targets, and the files and sections literals.toml exempts (the bench
figures, which come from `make bench` and say which machine; docs/equations.md, which
`make equations` writes).
"""
from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .markers import BLOCK, FENCE, INLINE_CODE, NUMBER, TOLERANCES

DECIMAL = re.compile(r"(?<![\w.])(?:\d+\.\d+(?:e[−-]?\d+)?|\d+e[−-]?\d+)(?![\w]|\.\d)")
COMMENT = re.compile(r"<!--.*?-->", re.S)
LINK_TARGET = re.compile(r"\]\([^)]*\)")
HEADING = re.compile(r"^(#+)\s+(.*?)\s*$", re.M)


@dataclass(frozen=True)
class Unmarked:
    file: str
    line: int
    token: str
    context: str


def blank(text: str, pattern: re.Pattern) -> str:
    """`text` with every match of `pattern` replaced by spaces (newlines kept, so line
    numbers do not move)."""
    return pattern.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def section_spans(text: str) -> dict[str, tuple[int, int]]:
    """{heading text: character range of its section, to the next heading of the same or a
    higher level}."""
    found = list(HEADING.finditer(text))
    spans = {}
    for k, h in enumerate(found):
        level = len(h.group(1))
        end = next((g.start() for g in found[k + 1:] if len(g.group(1)) <= level), len(text))
        spans[h.group(2)] = (h.start(), end)
    return spans


def unmarked(root: Path, config: dict) -> list[Unmarked]:
    """Per file in `config["files"]`: `literals` (allowed anywhere in the file), `exempt`
    (skip the file), and `sections.<heading>` with its own `literals` and `exempt`."""
    out = []
    files = config.get("files", {})
    docs = [root / "README.md", *sorted((root / "docs").rglob("*.md"))]
    for doc in docs:
        rel = doc.relative_to(root).as_posix()
        spec = files.get(rel, {})
        if spec.get("exempt", False):
            continue
        text = doc.read_text(encoding="utf-8")
        scan = text
        for pattern in (FENCE, BLOCK, TOLERANCES, NUMBER, COMMENT, INLINE_CODE, LINK_TARGET):
            scan = blank(scan, pattern)
        spans = section_spans(blank(text, FENCE))
        sections = spec.get("sections", {})
        unknown = set(sections) - set(spans)
        if unknown:
            raise KeyError(f"literals for {rel}: no section headed {sorted(unknown)}")
        lines = text.splitlines()
        for m in DECIMAL.finditer(scan):
            token, at = m.group(0), m.start()
            allowed = set(spec.get("literals", []))
            skip = False
            for heading, sec in sections.items():
                a, b = spans[heading]
                if a <= at < b:
                    skip |= sec.get("exempt", False)
                    allowed |= set(sec.get("literals", []))
            if skip or token in allowed:
                continue
            line = scan.count("\n", 0, at) + 1
            out.append(Unmarked(rel, line, token, lines[line - 1].strip()[:120]))
    return out


def load_config(path: Path) -> dict:
    with path.open("rb") as f:
        return tomllib.load(f)
