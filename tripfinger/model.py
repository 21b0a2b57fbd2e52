"""Load a generated model: compile its C once into a per-user cache, then open it.

The cache key hashes the generated C, the runtime's integrator C, the CasADi version, the
compiler's identity and the flags. A library is loaded only if the SHA-256 of its bytes
matches the record written beside it when it was built, and both are regular files of this
user that nobody else may write; anything else (stale, truncated, foreign) is rebuilt.
Builds take a file lock and land by atomic rename, so many processes starting at once compile
once and never load a half-written file.

Trust model: the cache is as trusted as the user's home. A cache folder owned by someone else
or writable by group or others is refused (exit 3, naming the folder and the fix); an existing
folder's mode is never changed; a new one is made 0700. Whoever can write the cache folder can
make this user run their code (as with ~/.bashrc): the checks above keep others out, and the
hash catches damaged files, but no check can tell a library the user planted from one built.
"""
from __future__ import annotations

import ctypes
import fcntl
import functools
import hashlib
import json
import os
import platform
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from . import textfile, trust
from .cachedir import cache_dir, check_trusted_dir  # noqa: F401 (re-exported)
from .errors import CacheError, CompileError, ConfigError
from .modelfiles import check_name, stamp, verify_files

PACKAGE_DIR = Path(__file__).resolve().parent
MODELS = ("three_finger", "two_finger", "three_finger_polyhedron", "three_finger_surface")
# The model-folder format this runtime reads (derive/codegen.py MANIFEST_FORMAT).
MANIFEST_FORMAT = 2
BASE_CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-fast-math")
# x86-64-v3 (AVX2, FMA) where this CPU has it: the right-hand side 3.2 → 2.3 µs (`make bench`).
# The flags are part of the cache key, so a library built for one CPU is never loaded on another.
X86_64_V3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave", "abm"}


def generated_dir() -> Path:
    """generated/ of a source checkout, or its copy inside an installed wheel."""
    for cand in (PACKAGE_DIR.parent / "generated", PACKAGE_DIR / "_generated"):
        if (cand / "three_finger" / "manifest.json").is_file():
            return cand
    raise CompileError("generated/ not found beside the package: reinstall tripfinger or run "
                       "`make derive`")


def _trusted_file(path: Path) -> bool:
    """A regular file (not a link) of this user that nobody else may write."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


@functools.lru_cache(maxsize=None)
def _cpu_flags() -> set[str]:
    """The CPU's feature flags (read once per process: the hardware does not change)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def cflags() -> tuple[str, ...]:
    """Compiler flags of the model library ($TRIPFINGER_PORTABLE=1: no CPU-specific ones; read
    each call)."""
    if (platform.machine() == "x86_64" and not os.environ.get("TRIPFINGER_PORTABLE")
            and X86_64_V3 <= _cpu_flags()):
        return BASE_CFLAGS + ("-march=x86-64-v3",)
    return BASE_CFLAGS


def compiler() -> str:
    """The C compiler: $CC (read each call), default gcc."""
    return os.environ.get("CC", "gcc")


def compiler_identity() -> str:
    """The first line of `$CC --version` (part of a library's build key)."""
    return _compiler_identity(compiler())


@functools.lru_cache(maxsize=None)
def _compiler_identity(cc: str) -> str:
    """`cc --version`, run once per compiler per process (reset_caches() forgets it)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise CompileError(f"C compiler {cc!r} not usable ({exc}); install gcc or set "
                           "CC") from exc
    return out.splitlines()[0] if out else cc


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def build_key(sources: list[Path], flags: tuple[str, ...], headers: tuple[Path, ...] = ()) -> str:
    h = hashlib.sha256()
    for s in [*sources, *headers]:
        h.update(s.name.encode())
        h.update(s.read_bytes())
    h.update(ca.__version__.encode())
    h.update(compiler_identity().encode())
    h.update(" ".join(flags).encode())
    return h.hexdigest()


def _valid_record(lib: Path, record: Path, key: str) -> bool:
    if not (_trusted_file(lib) and _trusted_file(record)):
        return False
    try:
        rec = json.loads(record.read_text())
        return rec.get("key") == key and rec.get("sha256") == _sha256(lib)
    except (OSError, ValueError):
        return False


def _stderr_note(message: str) -> None:
    print(f"tripfinger: {message}", file=sys.stderr, flush=True)


# Where the one-line notes before, during and after a compile go; None: nowhere (the CLI's -q).
compile_notes = _stderr_note
# While a compile runs: on a terminal, one line rewritten every second with the elapsed time;
# elsewhere (logs, CI) a note every PROGRESS_EVERY seconds. No estimate is shown: the time
# depends on the machine and its load far more than on the source size.
PROGRESS_EVERY = 15.0


def _note(message: str) -> None:
    if compile_notes is not None:
        compile_notes(message)


def _run_compiler(cmd: list[str], name: str) -> tuple[int, str]:
    """Run the compiler, showing the elapsed time while it runs; (return code, its stderr).
    The compiler's messages go to a temporary file (a pipe could fill and stall it)."""
    live = compile_notes is _stderr_note and sys.stderr.isatty()
    t0 = time.perf_counter()
    next_note = PROGRESS_EVERY
    with tempfile.TemporaryFile(mode="w+") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, text=True)
        try:
            while True:
                try:
                    proc.wait(timeout=1.0)
                    break
                except subprocess.TimeoutExpired:
                    elapsed = time.perf_counter() - t0
                    if live:
                        print(f"\rtripfinger: compiling {name}: {elapsed:.0f} s", end="",
                              file=sys.stderr, flush=True)
                    elif elapsed >= next_note:
                        _note(f"still compiling {name}: {elapsed:.0f} s so far")
                        next_note += PROGRESS_EVERY
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        finally:
            if live:
                print("\r\033[K", end="", file=sys.stderr, flush=True)
        err.seek(0)
        return proc.returncode, err.read()


def compile_cached(name: str, sources: list[Path], flags: tuple[str, ...],
                   include: Path, headers: tuple[Path, ...] = ()) -> Path:
    """Return a cached shared library built from `sources` (and `headers` they include),
    building it if needed."""
    key = build_key(sources, flags, headers)
    cdir = cache_dir()
    lib = cdir / f"{name}-{key[:24]}.so"
    record = lib.with_suffix(".json")
    if lib.exists() and _valid_record(lib, record, key):
        return lib
    try:
        return _build(name, sources, flags, include, key, cdir, lib, record)
    except CompileError:
        raise
    except OSError as exc:
        raise CacheError(f"compile cache {str(cdir)!r}: {exc.strerror or exc}"
                         f"{f' ({exc.filename})' if exc.filename else ''}; free space there or "
                         "set TRIPFINGER_CACHE to another folder of your own") from None


def _build(name: str, sources: list[Path], flags: tuple[str, ...], include: Path, key: str,
           cdir: Path, lib: Path, record: Path) -> Path:
    lock_path = cdir / f"{name}.lock"
    if lock_path.exists() and not _trusted_file(lock_path):
        raise CacheError(f"compile cache {str(cdir)!r}: {lock_path.name} is not a regular file "
                         f"of yours; remove {str(lock_path)!r}")
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if lib.exists() and _valid_record(lib, record, key):
                return lib
            fd, tmp = tempfile.mkstemp(dir=cdir, prefix=f".{name}-", suffix=".so")
            os.close(fd)
            cmd = [compiler(), *flags, f"-I{include}", *map(str, sources), "-o", tmp, "-lm"]
            _note(f"compiling {name} for first use (once per model and machine)")
            t0 = time.perf_counter()
            try:
                returncode, stderr = _run_compiler(cmd, name)
            except BaseException:
                os.unlink(tmp)
                raise
            if returncode != 0:
                os.unlink(tmp)
                raise CompileError(f"compiling {name} failed: {stderr.strip()[:2000]}")
            _note(f"compiled {name} in {time.perf_counter() - t0:.1f} s")
            rec_tmp = record.with_suffix(".json.tmp")
            try:
                rec_tmp.write_text(json.dumps({"key": key, "sha256": _sha256(Path(tmp)),
                                               "command": cmd[:len(flags) + 1]}))
                os.replace(tmp, lib)
                os.replace(rec_tmp, record)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                rec_tmp.unlink(missing_ok=True)
                raise
            with open(cdir / "build.log", "a") as log:
                log.write(f"{lib.name} pid={os.getpid()}\n")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return lib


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


# What a manifest must hold for the runtime to read it (derive/codegen.py writes them all).
MANIFEST_KEYS = {"model": str, "controller": str, "fingers": list, "state": dict,
                 "parameters": dict, "outputs": dict, "validity": list,
                 "c_sources_sha256": str, "serialized": dict}


def read_manifest(folder: Path, trusted: bool = False) -> dict:
    """A model folder's manifest, refused with one line if unreadable, of another format,
    missing a key, naming the model by anything but an identifier, or (unless `trusted`: the
    caller vouches) in a folder this user has not derived or trusted (tripfinger.trust)."""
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
    """One compiled model: its manifest, CasADi functions and the C integrator entry."""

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
        self.library = compile_cached(
            self.name, [self.dir / "model.c", PACKAGE_DIR / "csrc" / "integrator.c"], cflags(),
            self.dir, headers=(self.dir / "tf_status.h",))
        try:
            self._c = ctypes.CDLL(str(self.library))
        except OSError as exc:
            raise CompileError(f"the compiled {self.name} library {str(self.library)!r} cannot be "
                               f"loaded ({exc}); remove it to rebuild") from None
        self._declare()
        self._fns: dict[str, ca.Function] = {}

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
        # The adaptive law (33) and its N̂_j states: the paper's controller ("tahara").
        self.triple = m["controller"] == "tahara"

    @property
    def hash(self) -> str:
        return self.manifest["c_sources_sha256"]

    def _declare(self) -> None:
        c = self._c
        dp = ctypes.POINTER(ctypes.c_double)
        lp = ctypes.POINTER(ctypes.c_long)
        ip = ctypes.POINTER(ctypes.c_int)
        for fn in (c.tf_integrate, c.tf_integrate_dop853):
            fn.restype = ctypes.c_int
            fn.argtypes = [dp, dp, dp, ctypes.c_double, ctypes.c_double, lp, ctypes.c_double,
                           ctypes.c_double, dp, ctypes.c_double, ctypes.c_long, dp, dp, dp,
                           ctypes.c_int, ip, ip, lp]
        self.integrators = {"dopri5": c.tf_integrate, "dop853": c.tf_integrate_dop853}
        c.tf_rhs.restype = ctypes.c_int
        c.tf_rhs.argtypes = [dp, dp, dp]
        c.tf_rhs_loop.restype = ctypes.c_double
        c.tf_rhs_loop.argtypes = [dp, dp, dp, ctypes.c_long]

    def function(self, fname: str) -> ca.Function:
        """A generated CasADi function (rhs, outputs, validity, kinematics, terms); the
        derivatives are in tripfinger.jacobians."""
        if fname not in self._fns:
            self._fns[fname] = ca.external(fname, str(self.library))
        return self._fns[fname]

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
        if not (folder / "manifest.json").is_file() and \
                read_manifest(folder.parent).get("object") == "surface":
            raise ConfigError(f"contact.model = \"coulomb\": the smooth-surface model "
                              f"{str(name)!r} has rolling contacts only (docs/model.md §16)")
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
