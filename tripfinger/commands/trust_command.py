"""`tripfinger trust DIR`: list what a model folder makes tripfinger compile and load, check
it against its manifest, and record it as trusted (tripfinger.compiled.trust)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..base.errors import ConfigError
from ..compiled.model import is_shipped, read_manifest
from ..compiled.modelfiles import FILES, MANIFEST, verify_files
from ..compiled.trust import describe, record
from .arguments import common_options


def cmd_trust(args: argparse.Namespace) -> int:
    folder = Path(args.dir).expanduser()
    if not (folder / MANIFEST).is_file():
        raise ConfigError(f"{str(args.dir)!r}: not a model folder (no {MANIFEST}); derive one "
                          "with `tripfinger derive --hand FILE --out DIR`")
    folder = folder.resolve()
    if is_shipped(folder):
        if not args.quiet:
            print(f"{folder}: shipped with tripfinger, trusted already")
        return 0
    manifest = read_manifest(folder, trusted=True)
    verify_files(folder, manifest, FILES, shipped=False)   # self-consistent before trusting
    extra = sorted(p.name for p in folder.iterdir() if p.name not in FILES)
    if not args.quiet:
        print("\n".join(describe(folder, manifest)))
        if extra:
            print(f"  (not read by tripfinger: {', '.join(extra)})")
    record(folder, "trusted")
    if not args.quiet:
        print(f"trusted: `tripfinger simulate --model {folder}` compiles and runs it")
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "trust", parents=[common_options()], help="trust a model folder you did not derive on this machine",
        description="A model folder is code: --model DIR compiles its C and runs it as you. "
        "Folders derived here with `tripfinger derive` are trusted (recorded in the compile "
        "cache); any other folder is refused until you read it and run `tripfinger trust "
        "DIR`, which lists what will be compiled and loaded and records the folder as it is "
        "now. A file changed afterwards is refused again.")
    p.add_argument("dir", metavar="DIR", help="the model folder")
    p.set_defaults(func=cmd_trust)

