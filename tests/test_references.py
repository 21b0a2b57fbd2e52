"""No tracked file cites a document, section or file that does not exist.

Checked in every tracked text file: markdown links and images, mentions of `*.md` files,
repository paths (`tests/test_x.py`, `derive/hand.py`, `docs/img/x.png`, …) and test names
(`tests/test_x.py::test_name`), sections of docs/model.md (`docs/model.md §N`, and bare `§N`
inside docs/model.md itself), and any citation of the design note that users do not have.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL_MD = "docs/model.md"
# The design note of the project's authors is not part of the repository. The pattern is
# assembled so that this file does not cite it either.
NOTE = "DESIGN"
NOTE_CITATION = re.compile(rf"\b{NOTE}(?:\.md\b|\s*§)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
TOP = r"(?:tests|derive|tripfinger|bench|docs|docsgen|examples|generated|mutants|hands)"
PATH = re.compile(rf"(?<![\w./-]){TOP}/[\w./-]*\.\w+(?:::\w+)?(?![\w*{{<])")
MD_NAME = re.compile(r"(?<![\w./-])[\w-]+\.md\b(?![\w*])")
MODEL_SECTIONS = re.compile(r"model\.md((?:\s*(?:§\d+|[,–-]|and))+)")
BARE_SECTION = re.compile(r"§(\d+)")


# Where the wheel maps source folders into the package (pyproject.toml's package-dir).
INSTALLED = {"tripfinger/_derive/": "derive/", "tripfinger/_generated/": "generated/",
             "tripfinger/hands/": "hands/"}


def installed_source(path: str) -> str:
    """A path inside the installed package, as the source checkout names it."""
    for inside, source in INSTALLED.items():
        if path.startswith(inside):
            return source + path[len(inside):]
    return path


def tracked_files() -> list[str]:
    """The repository's tracked files (git), or every file under ROOT outside build folders."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout
        return [f for f in out.splitlines() if (ROOT / f).is_file()]
    except (OSError, subprocess.CalledProcessError):
        skip = {".venv", ".git", "build", "results", "__pycache__"}
        return [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                if p.is_file() and not skip & set(p.relative_to(ROOT).parts)]


def model_sections(text: str) -> set[int]:
    """The section numbers of headings "## N. Title"."""
    return {int(n) for n in re.findall(r"^## (\d+)\. ", text, re.M)}


def written_names() -> set[str]:
    """File names the program itself writes (string literals in tripfinger/, e.g. spin.md):
    a mention of one is a mention of an output, not of a repository file."""
    names: set[str] = set()
    for p in (ROOT / "tripfinger").rglob("*.py"):
        names |= set(re.findall(r"[\"']([\w.-]+\.\w+)[\"']", p.read_text(encoding="utf-8")))
    return names


def problems(name: str, text: str, files: set[str], basenames: set[str], sections: set[int],
             outputs: set[str]) -> list[str]:
    """Every reference in `text` (the file `name`) that points at nothing."""
    out: list[str] = []
    missing: set[str] = set()         # each missing target reported once per file
    here = (ROOT / name).parent

    def report_missing(target: str, how: str) -> None:
        if target not in missing:
            missing.add(target)
            out.append(f"{how} {target}, which does not exist")

    def exists(target: str) -> bool:
        source = installed_source(target)
        return (ROOT / source).exists() or (here / source).exists()

    for m in NOTE_CITATION.finditer(text):
        out.append(f"cites {m.group(0)!r}, which is not in the repository (cite {MODEL_MD} §N)")
    if name.endswith(".md"):
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path = target.split("#")[0]
            # a renderer resolves a relative link from the file's folder, "/x" from the root
            resolved = ROOT / path.lstrip("/") if path.startswith("/") else here / path
            if not resolved.exists():
                report_missing(path, "links to")
    for m in PATH.finditer(text):
        path, _, test = m.group(0).partition("::")
        if not exists(path):
            report_missing(path, "mentions")
        elif test and not re.search(rf"^\s*def {test}\(", (ROOT / path).read_text(encoding="utf-8"),
                                    re.M):
            out.append(f"mentions {path}::{test}, which is not a test in that file")
    for m in MD_NAME.finditer(text):
        md = m.group(0)
        if md == f"{NOTE}.md":
            continue                      # reported above
        if md not in basenames and md not in outputs and not exists(md) \
                and not any(t.endswith("/" + md) for t in missing):
            report_missing(md, "mentions")
    for m in MODEL_SECTIONS.finditer(text):
        for n in BARE_SECTION.findall(m.group(1)):
            if int(n) not in sections:
                out.append(f"cites {MODEL_MD} §{n}, which is not a section of it")
    if name == MODEL_MD:
        for n in BARE_SECTION.findall(text):
            if int(n) not in sections:
                out.append(f"refers to §{n}, which is not one of its sections")
    return out


def test_no_reference_to_anything_missing():
    files = set(tracked_files())
    assert MODEL_MD in files
    basenames = {Path(f).name for f in files}
    sections = model_sections((ROOT / MODEL_MD).read_text(encoding="utf-8"))
    outputs = written_names()
    found = []
    this = str(Path(__file__).resolve().relative_to(ROOT))
    for name in sorted(files - {this}):     # this file plants broken references on purpose
        try:
            text = (ROOT / name).read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue                      # images and other binary files
        found += [f"{name}: {p}" for p in problems(name, text, files, basenames, sections,
                                                   outputs)]
    assert not found, "\n".join(found)


def test_model_md_keeps_the_cited_section_numbers():
    """Sections 1–9 are cited by number across the repository; they must stay where they are."""
    text = (ROOT / MODEL_MD).read_text(encoding="utf-8")
    titles = dict(re.findall(r"^## (\d+)\. (.*)$", text, re.M))
    assert sorted(map(int, titles)) == list(range(1, len(titles) + 1))
    for n, word in [(1, "Frames"), (2, "geometry"), (3, "contact"), (4, "Rolling"),
                    (5, "Equations of motion"), (6, "Controller"), (7, "certificate"),
                    (8, "Fig. 6"), (9, "Initial states")]:
        assert word in titles[str(n)], (n, titles[str(n)])


def test_the_checker_finds_each_kind_of_broken_reference():
    """Plant one broken reference of each kind: each is reported, the good ones are not."""
    files = {"README.md", "docs/model.md", "tests/test_references.py"}
    basenames = {Path(f).name for f in files}
    text = "\n".join([
        f"see {NOTE}.md §4 and {NOTE} §9",               # the note, twice
        "[cli](docs/no-such-page.md) [ok](docs/model.md) [web](https://example.org)",
        "![from the root, wrong in docs/](img/spin.png)",
        "tests/test_nothing_here.py and tests/test_references.py::test_no_such_test",
        "tests/test_references.py::test_no_reference_to_anything_missing is fine",
        "read OTHER-NOTES.md; spin.md is an output",
        "docs/model.md §3, §99 and docs/model.md §1–§2",
    ])
    found = problems("README.md", text, files, basenames, {1, 2, 3}, {"spin.md"})
    expected = [f"{NOTE}.md", f"{NOTE} §", "docs/no-such-page.md", "img/spin.png",
                "tests/test_nothing_here.py",
                "test_no_such_test", "OTHER-NOTES.md", "§99"]
    for e in expected:
        assert any(e in p for p in found), (e, found)
    assert len(found) == len(expected), found
    assert problems("docs/model.md", "as §3 says, unlike §7", files, basenames, {3}, set()) \
        == ["refers to §7, which is not one of its sections"]
