"""Which model folders this user trusts, and `tripfinger trust DIR`.

A model folder is code: `--model DIR` compiles its C into a library and runs it as you, and
CasADi loads its rhs.casadi. Its manifest's hashes catch a damaged or edited file, but not a
folder whose C and manifest were written together by someone else. So a folder is loaded
only if this user vouched for it:

- the models shipped inside the package are trusted by construction;
- `tripfinger derive --out DIR` records the folder it wrote (its absolute path and the
  SHA-256 of every file) in the user's cache, `<cache>/trusted/`;
- any other folder (copied, downloaded, derived on another machine or under another
  cache) is refused with one line until `tripfinger trust DIR`, which shows what will be
  compiled and loaded and records it the same way (tripfinger.commands.trust_command).

A trusted folder whose files no longer match the record is refused with one line naming the
file (derive or trust it again). The record lives beside the compiled libraries, under the
same ownership and permission checks (tripfinger.compiled.model.cache_dir): whoever can write there
can make this user run their code anyway.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..base.atomic import atomic_write, write_bytes_fully
from .cachedir import cache_dir
from ..base.errors import CacheError, ConfigError
from .modelfiles import FILES, MANIFEST, sha256
from ..base.textfile import RESULT_JSON, read

RECORDS = "trusted"
FORMAT = "tripfinger-trust/1"


def record_path(folder: Path) -> Path:
    key = hashlib.sha256(str(Path(folder).resolve()).encode()).hexdigest()[:32]
    return cache_dir() / RECORDS / f"{key}.json"


def fingerprint(folder: Path) -> dict[str, str]:
    """The SHA-256 of every file derive writes that is present in `folder`."""
    return {name: sha256(folder / name) for name in FILES if (folder / name).is_file()}


def record(folder: Path, how: str) -> Path:
    """Trust `folder` as it is now (`how`: "derived" or "trusted"); returns the record."""
    folder = Path(folder).resolve()
    path = record_path(folder)
    data = {"format": FORMAT, "folder": str(folder), "how": how, "files": fingerprint(folder)}
    try:
        path.parent.mkdir(mode=0o700, exist_ok=True)
        text = json.dumps(data, indent=1) + "\n"
        return atomic_write(path, lambda tmp: write_bytes_fully(tmp, text.encode()))
    except OSError as exc:
        raise CacheError(f"compile cache {str(cache_dir())!r}: cannot record the trusted model "
                         f"folder ({exc.strerror or exc}); free space there or set "
                         "TRIPFINGER_CACHE to another folder of your own") from None


def check(folder: Path, shipped: bool) -> None:
    """Refuse a model folder this user has not derived or trusted, or whose files changed
    since (one line naming the file); a `shipped` model is trusted by construction."""
    folder = Path(folder).resolve()
    if shipped:
        return
    path = record_path(folder)
    how = (f"a model folder is code (its C is compiled and run as you): if you derived it "
           f"elsewhere or got it from someone, read it and run `tripfinger trust {folder}`, or "
           "derive it here with `tripfinger derive`")
    if not path.is_file():
        raise ConfigError(f"model folder {str(folder)!r} was not derived on this machine (no "
                          f"trust record in {str(cache_dir())!r}); {how}")
    try:
        data = read(path, RESULT_JSON)
    except ConfigError:
        data = None
    if not (isinstance(data, dict) and data.get("format") == FORMAT
            and data.get("folder") == str(folder) and isinstance(data.get("files"), dict)):
        raise ConfigError(f"model folder {str(folder)!r}: its trust record {str(path)!r} is "
                          f"unreadable; {how}")
    want, got = data["files"], fingerprint(folder)
    for name in FILES:
        if want.get(name) != got.get(name):
            state = ("missing" if name not in got else "added" if name not in want else
                     "changed")
            raise ConfigError(f"model folder {str(folder)!r}: {name} {state} since it was "
                              f"{data.get('how', 'trusted')}; re-derive it, or read it and run "
                              f"`tripfinger trust {folder}`")


def describe(folder: Path, manifest: dict) -> list[str]:
    """What trusting `folder` lets tripfinger compile and load, one line per file."""
    lines = [f"model folder {folder}: model {manifest['model']!r}, "
             f"{len(manifest['fingers'])} fingers, controller {manifest['controller']!r}"]
    roles = {"model.c": "C source, compiled and run as you",
             "model.h": "C header, compiled",
             "rhs.casadi": "CasADi function, loaded and evaluated",
             "table1.toml": "default parameters", MANIFEST: "manifest (layout, hashes)",
             "outputs.c": "C source, compiled and run as you", "outputs.h": "C header, compiled",
             "terms.c": "C source, compiled and run as you when its terms are asked for",
             "terms.h": "C header, compiled with terms.c"}
    for name in FILES:
        p = folder / name
        if p.is_file():
            lines.append(f"  {name:<13} {p.stat().st_size:>9} bytes  sha256 "
                         f"{sha256(p)[:16]}…  {roles[name]}")
    return lines
