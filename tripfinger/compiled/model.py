"""Load a generated model: its manifest and state layout, its compiled library (built by
tripfinger/compiled/build.py into the per-user cache the first time a run or a function needs
it, so that reading a result folder compiles nothing) and its CasADi functions."""
from __future__ import annotations

import ctypes
import functools
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..base import textfile
from . import trust
from .cachedir import cache_dir  # noqa: F401 (re-exported)
from ..base.errors import CompileError, ConfigError
from . import integrator_abi as abi
from .modelfiles import (TERMS_SOURCES, check_name, library_files, library_sources, stamp,
                         verify_files)
from .build import _compiler_identity, _cpu_flags, cflags, compile_cached

PACKAGE_DIR = Path(__file__).resolve().parent.parent      # tripfinger/
INTEGRATOR_C = Path(__file__).resolve().parent / "csrc" / "integrator.c"
MODELS = ("three_finger", "two_finger", "three_finger_polyhedron", "three_finger_surface")
# The model-folder format this runtime reads (derive/model_folder.py MANIFEST_FORMAT).
MANIFEST_FORMAT = 3
TERMS_SOURCE = TERMS_SOURCES[0]   # terms.c: compiled on demand, never with model.c
# The controllers a manifest may name (derive/hand.py CONTROLLERS), by whether they carry the
# adaptive law (33) and its N̂_j states: the paper's ("tahara") does, the pair's does not.
ADAPTIVE = {"tahara": True, "pair": False}


def has_adaptive_law(manifest: dict) -> bool:
    """Whether a model's controller has the adaptive law (33) (its N̂_j states, Γ_N gains)."""
    return ADAPTIVE[manifest["controller"]]


def generated_dir() -> Path:
    """generated/ of a source checkout, or its copy inside an installed wheel."""
    for cand in (PACKAGE_DIR.parent / "generated", PACKAGE_DIR / "_generated"):
        if (cand / "three_finger" / "manifest.json").is_file():
            return cand
    raise CompileError("generated/ not found beside the package: reinstall tripfinger or run "
                       "`make derive`")


@dataclass(frozen=True)
class Slot:
    name: str
    offset: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.size)


def is_shipped(folder: Path) -> bool:
    """A model folder shipped inside the package (generated/ or its copy in the wheel)."""
    folder = Path(folder).resolve()
    try:
        shipped = generated_dir().resolve()
    except CompileError:
        return False
    # a shipped model's folder, or a part of one (its Coulomb-contact functions, coulomb/)
    return any(folder == shipped / m or shipped / m in folder.parents for m in MODELS)


def model_dir(ref: str | os.PathLike) -> Path:
    """The folder of model `ref`: a shipped model's name, or a folder `tripfinger derive` wrote."""
    ref = str(ref)
    if ref in MODELS:
        return generated_dir() / ref
    path = Path(ref).expanduser()
    if (path / "manifest.json").exists():   # read_manifest says what is wrong with it
        return path.resolve()
    if path.is_dir() or os.sep in ref:
        raise ConfigError(f"model folder {ref!r} has no manifest.json; derive one with "
                           "`tripfinger derive --hand FILE --out DIR`")
    raise ConfigError(f"unknown model {ref!r}; known: {', '.join(MODELS)}, or a folder "
                       "written by `tripfinger derive`")


# What a manifest must hold for the runtime to read it (derive/model_folder.py writes them all).
MANIFEST_KEYS = {"model": str, "controller": str, "fingers": list, "state": dict,
                 "parameters": dict, "outputs": dict, "validity": list,
                 "c_sources_sha256": str, "serialized": dict, "functions": dict}


def read_manifest(folder: Path, trusted: bool = False) -> dict:
    """A model folder's manifest, refused with one line if unreadable, of another format,
    missing a key, naming the model by anything but an identifier, or (unless `trusted`: the
    caller vouches) in a folder this user has not derived or trusted (tripfinger.compiled.trust)."""
    m = textfile.read(Path(folder) / "manifest.json", textfile.MANIFEST)
    if not isinstance(m, dict):
        raise ConfigError(f"model folder {str(folder)!r}: manifest.json is not a JSON object")
    fmt = m.get("format", 1)
    if fmt != MANIFEST_FORMAT:
        raise ConfigError(f"model folder {str(folder)!r} has manifest format {fmt}; this "
                           f"tripfinger reads format {MANIFEST_FORMAT}: re-derive it with "
                           "`tripfinger derive`")
    for key, kind in MANIFEST_KEYS.items():
        if not isinstance(m.get(key), kind):
            raise ConfigError(f"model folder {str(folder)!r}: manifest.json has no {key!r} "
                              f"({kind.__name__}); re-derive it with `tripfinger derive`")
    check_name(m["model"], Path(folder))
    if not trusted:
        trust.check(Path(folder), shipped=is_shipped(Path(folder)))
    return m


class Model:
    """One compiled model: its manifest and layout (read at once), its library, CasADi
    functions and C integrator entries (compiled and loaded on first use)."""

    def __init__(self, name: str = "three_finger"):
        self.ref = str(name)
        self.dir = model_dir(name)
        self.manifest = read_manifest(self.dir)
        m = self.manifest
        try:
            self._layout(m)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ConfigError(f"model folder {str(self.dir)!r}: manifest.json is malformed "
                              f"({type(exc).__name__}: {exc}); re-derive it with "
                              "`tripfinger derive`") from None
        verify_files(self.dir, m, ("model.c",), shipped=is_shipped(self.dir))
        # the model's C files (model.c, outputs.c: compiled side by side) and the integrator
        self.sources = [*(self.dir / f for f in library_sources(m)), INTEGRATOR_C]
        self._fns: dict[str, ca.Function] = {}
        self._terms_lib: Path | None = None

    def _layout(self, m: dict) -> None:
        """The state, parameter and output layout, fingers and checks from the manifest."""
        self.name = m["model"]
        self.state = {e["name"]: Slot(e["name"], e["offset"], e["size"])
                      for e in m["state"]["layout"]}
        self.nx = m["state"]["size"]
        self.np = m["parameters"]["size"]
        self.outputs = {e["name"]: Slot(e["name"], e["offset"], e["size"])
                        for e in m["outputs"]["layout"]}
        self.ny = m["outputs"]["size"]
        self.checks = list(m["validity"])
        self.validity_names = [c["name"] for c in self.checks]
        # Checks on the output samples (rim angle, friction needed; docs/model.md §12).
        self.output_checks = list(m.get("output_checks", []))
        self.fingers = [f["name"] for f in m["fingers"]]
        self.dof = {f["name"]: f["dof"] for f in m["fingers"]}
        self.faces = {f["name"]: f["face"] for f in m["fingers"]}
        self.parameters = {b["name"]: b for b in m["parameters"]["layout"]}
        self.adaptive = has_adaptive_law(m)

    @property
    def hash(self) -> str:
        return self.manifest["c_sources_sha256"]

    @functools.cached_property
    def library(self) -> Path:
        """The model's library (model.c, outputs.c and the integrator), compiled into the
        cache on first use (a cache hit after that: tripfinger/compiled/build.py)."""
        headers = [self.dir / f for f in library_files(self.manifest) if f.endswith(".h")]
        return compile_cached(self.name, self.sources, cflags(), self.dir,
                              headers=(*headers, INTEGRATOR_C.parent / abi.HEADER))

    @functools.cached_property
    def _c(self) -> ctypes.CDLL:
        """The library, loaded, its entries declared."""
        try:
            c = ctypes.CDLL(str(self.library))
        except OSError as exc:
            raise CompileError(f"the compiled {self.name} library {str(self.library)!r} cannot be "
                               f"loaded ({exc}); remove it to rebuild") from None
        abi.declare(c)
        c.tf_rhs.restype = ctypes.c_int
        dp = ctypes.POINTER(ctypes.c_double)
        c.tf_rhs.argtypes = [dp, dp, dp]
        return c

    @property
    def integrate(self):
        """tf_integrate(options, p, x, t_stop, cursor, samples, stats)
        (tripfinger.compiled.integrator_abi)."""
        return self._c.tf_integrate

    @property
    def integrate_batch(self):
        """tf_integrate_batch(runs, n, threads, cancel, done)
        (tripfinger.compiled.integrator_abi)."""
        return self._c.tf_integrate_batch

    def function(self, fname: str) -> ca.Function:
        """A generated CasADi function (rhs, outputs, validity, kinematics, grasp, terms); the
        derivatives are in tripfinger.analysis.jacobians. `terms` lives in its own library,
        compiled the first time it is asked for (terms_library)."""
        if fname not in self._fns:
            lib = self.terms_library() if fname in self._terms_functions() else self.library
            self._fns[fname] = ca.external(fname, str(lib))
        return self._fns[fname]

    def _terms_functions(self) -> list[str]:
        """The functions of terms.c."""
        return list(self.manifest["functions"].get(TERMS_SOURCE, []))

    def terms_library(self) -> Path:
        """The library of terms.c (the KKT terms: tests, the stiffness analysis, the Coulomb
        slip direction), compiled into the cache on first use; never part of a plain run."""
        if self._terms_lib is None:
            verify_files(self.dir, self.manifest, TERMS_SOURCES, shipped=is_shipped(self.dir))
            self._terms_lib = compile_cached(f"{self.name}_terms", [self.dir / TERMS_SOURCE],
                                             cflags(), self.dir)
        return self._terms_lib

    def c_rhs(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        out = np.empty(self.nx)
        self._c.tf_rhs(_ptr(x), _ptr(p), _ptr(out))
        return out

    def outputs_of(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.asarray(self.function("outputs")(x, p)).ravel()

    def kinematics(self, x: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        f = self.function("kinematics")
        res = f.call({"x": x, "p": p})
        return {k: np.asarray(v) for k, v in res.items()}


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


# The Coulomb contact model's functions live in this sub-folder of a model folder.
COULOMB_DIR = "coulomb"


def load(name: str | os.PathLike = "three_finger", contact: str = "rolling") -> Model:
    """The compiled model `name` (a shipped model's name or a model folder), loaded once per
    process; contact = "coulomb": its Coulomb-contact functions (docs/model.md §15)."""
    folder = model_dir(name)
    if contact == "coulomb":
        folder = folder / COULOMB_DIR
        if not (folder / "manifest.json").is_file():
            raise ConfigError(f"model {str(name)!r} has no Coulomb contact functions "
                              f"({COULOMB_DIR}/ is missing); re-derive it with `tripfinger derive`")
    return _load(str(folder), () if is_shipped(folder) else stamp(folder))


@functools.lru_cache(maxsize=None)
def _load(folder: str, files: tuple = ()) -> Model:
    """One Model per folder (and, for a user's folder, per state of its files)."""
    name = Path(folder).name
    return Model(name if name in MODELS and Path(folder) == generated_dir() / name else folder)


def reset_caches() -> None:
    """Forget what this process cached: loaded models, CPU flags, compiler identities (the
    libraries on disk stay; the next `load` reopens them, under the environment then)."""
    _load.cache_clear()
    _cpu_flags.cache_clear()
    _compiler_identity.cache_clear()


def clear_cache() -> None:
    """Remove every cached library (for tests and `tripfinger` maintenance)."""
    shutil.rmtree(cache_dir(), ignore_errors=True)
