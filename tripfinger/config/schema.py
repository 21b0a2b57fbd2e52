"""The configuration schema of a model, read from its manifest (nothing compiled).

The manifest's fingers and parameter blocks, plus the keys of the configuration that are not
parameter blocks (initial state, integrator, grasp). `fingers = 2|3` is an alias of
`model.name = "two_finger"|"three_finger"`.
"""
from __future__ import annotations

import difflib
import functools
from dataclasses import dataclass, fields
from pathlib import Path

from ..base import textfile
from .contact_options import CONTACT_KEYS, FINGER_MU_KEYS
from ..base.errors import ConfigError
from ..compiled.model import MODELS, has_adaptive_law, model_dir, read_manifest
from ..compiled.modelfiles import stamp
from .paramtypes import _CHECK_KEYS, IntegratorOptions
from .polyhedron import KEYS as POLYHEDRON_KEYS
from .surface import KEYS as SURFACE_KEYS

# `fingers = n` in a configuration: an alias of the shipped model with n fingers.
FINGERS_ALIAS = {3: "three_finger", 2: "two_finger"}
DEFAULT_MODEL = "three_finger"


_INTEGRATOR_KEYS = [f.name for f in fields(IntegratorOptions)]
# Keys of the configuration that are not parameter blocks of the generated model.
INITIAL_KEYS = {"finger": ["q0", "qd0"], "object": ["x0", "R0", "xd0", "w0"]}
TOP_LEVEL = ["fingers", "t_end"]
GRASP_POSE_KEYS = ["x", "R", "rotvec", "delta_r"]


@dataclass(frozen=True)
class Schema:
    """One model's configuration keys, from its manifest: fingers, parameter blocks, state."""

    ref: str
    folder: Path
    manifest: dict
    fingers: tuple[str, ...]
    dof: dict[str, int]
    adaptive: bool
    sections: dict[str, list[str]]

    @property
    def keys(self) -> list[str]:
        return TOP_LEVEL + [f"{s}.{k}" for s, ks in self.sections.items() for k in ks]

    def defaults(self) -> dict:
        """The model's default configuration (table1.toml of its folder)."""
        return textfile.read(self.folder / "table1.toml", textfile.CONFIG)


def schema(ref: str = DEFAULT_MODEL) -> Schema:
    """The configuration schema of model `ref` (read from its manifest, nothing compiled),
    once per model folder per process (a relative folder name is resolved first: the same
    name in another working directory is another folder)."""
    if str(ref) in MODELS:
        return _schema(str(ref))
    try:
        folder = model_dir(ref)
    except ConfigError as exc:  # unknown model, no model folder (exit 2)
        raise ConfigError(f"model.name = {ref!r}: {exc}") from None
    return _schema(str(folder), str(ref), stamp(folder))


@functools.lru_cache(maxsize=None)
def _schema(ref: str, given: str | None = None, files: tuple = ()) -> Schema:
    try:
        folder = model_dir(ref)
        m = read_manifest(folder)
    except ConfigError as exc:  # unknown model, bad model folder (exit 2)
        raise ConfigError(f"model.name = {given or ref!r}: {exc}") from None
    fingers = tuple(f["name"] for f in m["fingers"])
    state = {e["name"] for e in m["state"]["layout"]}
    adaptive = has_adaptive_law(m)
    sections: dict[str, list[str]] = {f: [] for f in fingers}
    sections.update(object=[], control=[], model=["name"])
    for b in m["parameters"]["layout"]:
        sec, key = b["name"].split(".", 1)
        sections[sec].append(key)
    for f in fingers:
        sections[f] += INITIAL_KEYS["finger"] + (["N_hat0"] if f"{f}.N_hat" in state else [])
    sections["object"] += INITIAL_KEYS["object"]
    if m.get("object") == "polyhedron":
        sections["object"] += POLYHEDRON_KEYS
    if m.get("object") == "surface":
        sections["object"] += SURFACE_KEYS
    sections["integrator"] = list(_INTEGRATOR_KEYS)
    sections["checks"] = list(_CHECK_KEYS)
    sections["contact"] = list(CONTACT_KEYS)   # docs/model.md §15
    for f in fingers:
        sections[f] += FINGER_MU_KEYS
    # --- initial grasp: [grasp] keys, resolved by ik.resolve_grasp ---------------
    sections["grasp"] = GRASP_POSE_KEYS[:3] + list(fingers) + GRASP_POSE_KEYS[3:]
    # a shipped model by its name; a model folder by its absolute path (what a result
    # records, so that it is found again from any working directory)
    ref = str(ref) if str(ref) in MODELS else str(folder)
    return Schema(ref=ref, folder=folder, manifest=m, fingers=fingers,
                  dof={f["name"]: f["dof"] for f in m["fingers"]}, adaptive=adaptive,
                  sections=sections)


def shipped_keys() -> list[str]:
    """Every key of any shipped model (a key of another shipped hand is ignored with a note)."""
    out: list[str] = []
    for name in MODELS:
        out += [k for k in schema(name).keys if k not in out]
    return out


def all_keys(ref: str | None = None) -> list[str]:
    """The configuration keys of model `ref` (default: of every shipped model)."""
    return shipped_keys() if ref is None else schema(ref).keys


def _unknown(key: str, keys: list[str] | None = None) -> ConfigError:
    close = difflib.get_close_matches(key, keys or all_keys(), n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"unknown key {key!r}{hint}")


def table1_data() -> dict:
    """Table I (three fingers) as configuration data, from the generated model."""
    return schema(DEFAULT_MODEL).defaults()



def shipped_keys_sections() -> list[str]:
    return sorted({k.split(".", 1)[0] for k in shipped_keys() if "." in k})


def reset_caches() -> None:
    """Forget the schemas read from manifests (after a model folder was rewritten)."""
    _schema.cache_clear()
