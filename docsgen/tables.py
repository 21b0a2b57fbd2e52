"""Whole tables of numbers, generated: a source declares a table's layout (`TABLES`), its
record stores it beside the numbers, and the markdown marks the table once,

    <!--table:objects.wedge_angles-->
    | angle | class | ... |
    |---|---|...|
    | −20° | converged | ... |
    <!--/table-->

which `make docs` (or `python -m docsgen --render`) rewrites from the stored numbers. A cell
is text with fields `{name}` or `{name:FORMAT}` (a number of the table's own source, printed
as a marked number is: docsgen/markers.py; `{{` and `}}` for literal braces). `grid` builds
the rows of a table whose rows differ only in the prefix of their keys (`{%_settle:.2f}`
with `%` = `wedge_m20`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .markers import DEFAULT_FORMAT, DocsError, format_number

KEY_PREFIX = re.compile(r"(?<!\{)\{%")
FIELD = re.compile(r"\{\{|\}\}|\{(?P<key>[\w%.\-]+)(?::(?P<fmt>[^{}]*))?\}")


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    align: tuple[str, ...] | None = None   # the separator cells; "---" each by default

    def __post_init__(self):
        object.__setattr__(self, "header", tuple(self.header))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        if self.align is not None:
            object.__setattr__(self, "align", tuple(self.align))
        widths = {len(self.header), *(len(r) for r in self.rows)}
        if self.align is not None:
            widths.add(len(self.align))
        if len(widths) != 1:
            raise DocsError(f"a table's rows differ in length from its header: {self.header}")
        for row in self.rows:
            for cell in row:
                if "%" in "".join(m.group("key") or "" for m in FIELD.finditer(cell)):
                    raise DocsError(f"an unexpanded % in a table cell: {cell!r} (use grid)")

    def to_json(self) -> dict:
        d = {"header": list(self.header), "rows": [list(r) for r in self.rows]}
        if self.align is not None:
            d["align"] = list(self.align)
        return d

    @classmethod
    def from_json(cls, d: dict) -> Table:
        return cls(d["header"], d["rows"], d.get("align"))


def grid(columns: list[str], rows: list[tuple[str, str]]) -> list[list[str]]:
    """Rows `[label, *columns]` with each column's `%` replaced by the row's key prefix."""
    return [[label, *(KEY_PREFIX.sub("{" + prefix, c) for c in columns)] for label, prefix in rows]


def fields(cell: str) -> list[tuple[str, str]]:
    """(name, format) of every field of a cell, in order."""
    return [(m.group("key"), m.group("fmt") or DEFAULT_FORMAT)
            for m in FIELD.finditer(cell) if m.group("key")]


def fill(cell: str, numbers: dict, source: str, blank: bool = False) -> str:
    """The cell as the document shows it; with `blank`, its fields empty (what is left is
    the cell's own text, which the literal check reads)."""
    def one(m: re.Match) -> str:
        if not m.group("key"):
            return m.group(0)[0]
        if blank:
            return ""
        name = m.group("key")
        if name not in numbers:
            raise DocsError(f"{source}.json has no number {name!r} (a table cell)")
        return format_number(numbers[name], m.group("fmt") or DEFAULT_FORMAT)
    return FIELD.sub(one, cell)


def markdown(table: Table, numbers: dict, source: str, blank: bool = False) -> str:
    """The table as markdown lines (each ending in a newline)."""
    def line(cells) -> str:
        return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|\n"
    align = table.align or ("---",) * len(table.header)
    return (line(table.header) + "|" + "|".join(align) + "|\n"
            + "".join(line(fill(c, numbers, source, blank) for c in row) for row in table.rows))


def shown_keys(table: Table) -> list[tuple[str, str]]:
    """(name, format) of every number the table shows."""
    return [f for row in table.rows for cell in row for f in fields(cell)]


CELL_SPLIT = re.compile(r"(?<!\\)\|")


def cells_of(line: str) -> list[str]:
    """The cells of one markdown table line, stripped (`\\|` is a pipe inside a cell)."""
    inner = line.strip()
    if inner.startswith("|"):
        inner = inner[1:]
    if inner.endswith("|") and not inner.endswith("\\|"):
        inner = inner[:-1]
    return [c.strip() for c in CELL_SPLIT.split(inner)]


def stale_cells(shown: str, table: Table, numbers: dict, source: str
                ) -> list[tuple[int, str, str, str]]:
    """(line offset in the table, column header, what the document shows, what the stored
    numbers print) for every cell of `shown` (a table as the document has it) that is not
    its layout filled from `numbers`, and for a header or a row missing or extra."""
    lines = shown.rstrip("\n").split("\n") if shown.strip() else []
    want = [table.header, None, *([fill(c, numbers, source) for c in r] for r in table.rows)]
    out = []
    for k in range(max(len(lines), len(want))):
        if k == 1:
            continue                                  # the separator line
        have = cells_of(lines[k]) if k < len(lines) else []
        cells = list(want[k]) if k < len(want) else []
        for j in range(max(len(have), len(cells))):
            a = have[j] if j < len(have) else "(missing)"
            b = cells[j] if j < len(cells) else "(none)"
            if a != b:
                head = table.header[j] if j < len(table.header) else f"column {j + 1}"
                out.append((k, head, a, b))
    return out
