"""Numbers and blocks in markdown, written between markers, and how they are formatted.

A number: `<!--n:KEY-->TEXT<!--/n-->` or `<!--n:KEY:FORMAT-->TEXT<!--/n-->`. KEY is
`<source>.<name>`; FORMAT is a Python format spec (default `.3g`), printed the way the docs
write numbers: a minus sign (−) rather than a hyphen, exponents without padding (1.9e-3,
not 1.9e-03), and NaN/inf refused. A block: a line `<!--block:KEY-->`, a fenced code block,
a line `<!--/block-->`; its text is the string stored under KEY. A table: a line
`<!--table:KEY-->`, a markdown table, a blank line, a line `<!--/table-->`; KEY names a table layout the
source stored (its record's `tables`), filled from its numbers (docsgen/tables.py).
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

NUMBER = re.compile(r"<!--n:(?P<key>[\w.\-]+)(?::(?P<fmt>[^>]*?))?-->(?P<text>.*?)<!--/n-->")
BLOCK = re.compile(r"^<!--block:(?P<key>[\w.\-]+)-->\n(?P<text>.*?)^<!--/block-->$",
                   re.M | re.S)
TABLE = re.compile(r"^<!--table:(?P<key>[\w.\-]+)-->\n(?P<text>.*?)^<!--/table-->$", re.M | re.S)
TOLERANCES = re.compile(r"^<!--tolerances-->\n(?P<text>.*?)^<!--/tolerances-->$", re.M | re.S)
FENCE = re.compile(r"^```.*?^```[ \t]*$", re.M | re.S)
INLINE_CODE = re.compile(r"`[^`\n]*`")
DEFAULT_FORMAT = ".3g"
MINUS = "\u2212"


class DocsError(ValueError):
    """A marker that names no number, a malformed format, or a value that cannot be shown."""


@dataclass(frozen=True)
class Mark:
    key: str
    fmt: str
    text: str      # what the document shows now
    line: int      # 1-based line of the marker


def format_number(value: float | int | str, fmt: str = DEFAULT_FORMAT) -> str:
    """`value` as the docs print it (see the module docstring). Strings are shown as they are."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DocsError(f"not a number: {value!r}")
    if not math.isfinite(value):
        raise DocsError(f"not a finite number: {value!r}")
    try:
        s = format(value, fmt)
    except ValueError as e:
        raise DocsError(f"bad format {fmt!r}: {e}") from None
    s = re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), s)
    if s.startswith("-"):
        s = MINUS + s[1:]
    return s


def in_code(text: str):
    """A test: does a match start inside inline code or a code fence (an example of the
    syntax, not a marker)? A fenced block inside a block marker is the block's text."""
    spans = [m.span() for m in INLINE_CODE.finditer(text)]
    spans += [m.span() for m in FENCE.finditer(text)
              if not re.search(r"<!--block:[\w.\-]+-->\n\Z", text[:m.start()])]
    return lambda m: any(a <= m.start() < b for a, b in spans)


def number_marks(text: str) -> list[Mark]:
    """Every number marker of a document, in order (not those shown as code)."""
    code = in_code(text)
    return [Mark(m.group("key"), m.group("fmt") or DEFAULT_FORMAT, m.group("text"),
                 text.count("\n", 0, m.start()) + 1)
            for m in NUMBER.finditer(text) if not code(m)]


def block_marks(text: str) -> list[Mark]:
    return [Mark(m.group("key"), "", m.group("text"), text.count("\n", 0, m.start()) + 1)
            for m in BLOCK.finditer(text)]


def table_marks(text: str) -> list[Mark]:
    return [Mark(m.group("key"), "", m.group("text"), text.count("\n", 0, m.start()) + 1)
            for m in TABLE.finditer(text)]


def fenced(text: str) -> str:
    """A stored block as the document shows it: a fenced code block."""
    return "```text\n" + text.rstrip("\n") + "\n```\n"


def lookup(numbers: dict[str, dict], key: str):
    """numbers[source][name] for KEY = `source.name`."""
    source, _, name = key.partition(".")
    if source not in numbers:
        raise DocsError(f"no source {source!r} (docs/numbers/{source}.json)")
    if name not in numbers[source]:
        raise DocsError(f"{source}.json has no number {name!r}")
    return numbers[source][name]


def render(text: str, numbers: dict[str, dict], tolerances: str | None = None,
           tables: dict[str, dict] | None = None) -> str:
    """`text` with every marked number, block and table rewritten from `numbers` (and the
    table layouts `tables`: {source: {name: layout JSON}}), and the region
    `<!--tolerances-->`…`<!--/tolerances-->` with the markdown `tolerances` (the stored
    tolerances of every source, docsgen/tolerance.py)."""
    code = in_code(text)

    def number(m: re.Match) -> str:
        if code(m):
            return m.group(0)
        fmt = m.group("fmt") or DEFAULT_FORMAT
        shown = format_number(lookup(numbers, m.group("key")), fmt)
        head = m.group(0)[:m.start("text") - m.start()]
        return f"{head}{shown}<!--/n-->"

    def block(m: re.Match) -> str:
        value = lookup(numbers, m.group("key"))
        if not isinstance(value, str):
            raise DocsError(f"block {m.group('key')} is not text")
        return f"<!--block:{m.group('key')}-->\n{fenced(value)}<!--/block-->"

    def table(m: re.Match) -> str:
        # a blank line before the closing marker: on GitHub a line right after a table
        # row is another row of it
        return (f"<!--table:{m.group('key')}-->\n{table_text(m.group('key'), numbers, tables)}"
                "\n<!--/table-->")

    text = TABLE.sub(table, BLOCK.sub(block, NUMBER.sub(number, text)))
    if tolerances is not None:
        text = TOLERANCES.sub(lambda m: f"<!--tolerances-->\n{tolerances}\n<!--/tolerances-->",
                              text)
    return text


def table_text(key: str, numbers: dict[str, dict], tables: dict[str, dict] | None,
               blank: bool = False) -> str:
    """The markdown of the table KEY = `source.name` from its stored layout and numbers."""
    from .tables import Table, markdown
    source, _, name = key.partition(".")
    layout = (tables or {}).get(source, {}).get(name)
    if layout is None:
        raise DocsError(f"{source}.json has no table {name!r}")
    return markdown(Table.from_json(layout), numbers.get(source, {}), source, blank)


def load_numbers(folder: Path) -> dict[str, dict]:
    """{source: record} from every docs/numbers/<source>.json (its `numbers`, `tolerance`,
    `tables` (optional), `figures`, `command`, `generated`)."""
    out = {}
    for path in sorted(folder.glob("*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        if (data.get("source") != path.stem or not isinstance(data.get("numbers"), dict)
                or not isinstance(data.get("figures"), list)
                or not isinstance(data.get("tables", {}), dict)):
            raise DocsError(f"{path}: not a docs numbers file (source, numbers, figures)")
        out[path.stem] = data
    return out
