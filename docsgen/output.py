"""What one source produces: named numbers, text blocks and figures, and their JSON file."""
from __future__ import annotations

import datetime
import json
import math
import os
import platform
from dataclasses import dataclass, field
from pathlib import Path

import tripfinger

from .markers import DocsError
from .tables import Table, shown_keys

FORMAT = "tripfinger-docs-numbers/1"


@dataclass
class Output:
    """Collects what a source measured. `img` is docs/img/; `work` a scratch folder for runs."""
    source: str
    img: Path
    work: Path
    numbers: dict[str, float | int | str] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)

    def set(self, name: str, value) -> None:
        """One number (a Python or NumPy scalar, stored as int or float) or text."""
        if name in self.numbers:
            raise DocsError(f"{self.source}: {name} set twice")
        if isinstance(value, str):
            self.numbers[name] = value
            return
        if hasattr(value, "item"):
            value = value.item()
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DocsError(f"{self.source}.{name}: not a number: {value!r}")
        if not math.isfinite(value):
            raise DocsError(f"{self.source}.{name}: not finite: {value!r}")
        self.numbers[name] = value

    def update(self, values: dict) -> None:
        for k, v in values.items():
            self.set(k, v)

    def figure(self, name: str) -> Path:
        """The path in docs/img/ a figure of this source is written to."""
        if name in self.figures:
            raise DocsError(f"{self.source}: figure {name} written twice")
        self.figures.append(name)
        return self.img / name

    def record(self, command: str, tolerance: dict, tables: dict | None = None) -> dict:
        """The JSON record; `tolerance` is the source's Tolerances.to_json(), `tables` its
        table layouts ({name: Table.to_json()}, docsgen/tables.py)."""
        for name, layout in (tables or {}).items():
            missing = [k for k, _ in shown_keys(Table.from_json(layout)) if k not in self.numbers]
            if missing:
                raise DocsError(f"{self.source}: table {name} shows numbers not measured: "
                                + ", ".join(missing))
        rec = {
            "format": FORMAT,
            "source": self.source,
            "command": command,
            "generated": {
                "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                "tripfinger": tripfinger.__version__,
                "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.processor() or platform.system()}",
            },
            "figures": sorted(self.figures),
            "tolerance": tolerance,
            "numbers": dict(sorted(self.numbers.items())),
        }
        if tables:
            rec["tables"] = tables
        return rec


def write_record(path: Path, record: dict) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def load_script(path: Path):
    """An example script (examples/...) as a module, so a source calls its functions."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_cli(*args: str, cwd: Path) -> str:
    """`tripfinger ARGS` in a child process (as a user runs it); its stdout. Fails loudly on
    a non-zero exit unless the caller expects one (then use subprocess directly)."""
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-c", "import sys; from tripfinger.commands.cli import main; "
                        "sys.exit(main())", *args], cwd=cwd, capture_output=True, text=True)
    if p.returncode != 0:
        raise DocsError(f"tripfinger {' '.join(args)} exited {p.returncode}: "
                        f"{p.stderr.strip().splitlines()[-1:] or ''}")
    return p.stdout
