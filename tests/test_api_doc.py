"""docs/api.md against the code: each entry's signature is the object's, its quoted text is the
first paragraph of the object's docstring, and every example runs as written."""
from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.md"
ENTRY = re.compile(r"^### `(tripfinger(?:\.\w+)+)(\((.*)\))?`$", re.M)
PYTHON = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def resolve(dotted: str):
    """The object at a dotted path, as a user reaches it: attributes from the package down,
    importing a submodule where there is no such attribute (tripfinger.run.simulate is the
    function the package exports, not its module)."""
    parts = dotted.split(".")
    obj = importlib.import_module(parts[0])
    for k, name in enumerate(parts[1:], start=1):
        obj = getattr(obj, name) if hasattr(obj, name) else \
            importlib.import_module(".".join(parts[:k + 1]))
    return obj


def rendered(obj) -> str:
    """The signature as the page writes it: names and defaults (repr), "*" before the
    keyword-only ones, `**name` for a catch-all; no annotations, no self."""
    out, star = [], False
    for p in inspect.signature(obj).parameters.values():
        if p.name == "self":
            continue
        if p.kind is p.KEYWORD_ONLY and not star:
            out.append("*")
            star = True
        if p.kind is p.VAR_KEYWORD:
            out.append(f"**{p.name}")
        elif p.kind is p.VAR_POSITIONAL:
            out.append(f"*{p.name}")
            star = True
        else:
            out.append(p.name + ("" if p.default is p.empty else f"={p.default!r}"))
    return ", ".join(out)


def first_paragraph(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n")[0].split())


def entries() -> list[tuple[str, str | None, str]]:
    """(dotted name, signature or None, the quoted line below the heading) per entry."""
    text = API.read_text(encoding="utf-8")
    out = []
    for m in ENTRY.finditer(text):
        rest = text[m.end():].lstrip("\n")
        quote = rest.split("\n", 1)[0]
        assert quote.startswith("> "), f"{m.group(1)}: no quoted docstring below the heading"
        out.append((m.group(1), m.group(3), quote[2:].strip()))
    return out


def test_the_page_documents_the_public_api():
    names = {e[0] for e in entries()}
    import tripfinger
    for name in ("simulate", "Result", "table1", "from_dict", "load_toml"):
        assert f"tripfinger.{name}" in names and name in tripfinger.__all__


@pytest.mark.parametrize("name,signature,quote", entries(), ids=lambda v: str(v)[:40])
def test_each_entry_matches_its_object(name, signature, quote):
    obj = resolve(name)
    if signature is not None:
        assert signature == rendered(obj), f"{name}: the page says ({signature}), the code " \
                                           f"({rendered(obj)})"
    assert quote == first_paragraph(obj), f"{name}: the docstring's first paragraph is " \
                                          f"{first_paragraph(obj)!r}"


@pytest.mark.parametrize("k", range(len(PYTHON.findall(API.read_text(encoding="utf-8")))))
def test_each_example_runs(k, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)     # the examples name files of the repository (examples/...)
    code = PYTHON.findall(API.read_text(encoding="utf-8"))[k]
    exec(compile(code, f"docs/api.md example {k + 1}", "exec"), {"__name__": "__api_doc__"})
    assert capsys.readouterr().out.strip(), "an example prints what it shows"
