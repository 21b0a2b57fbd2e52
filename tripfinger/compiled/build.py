"""Building a library: compile C sources once into the per-user cache, then reuse it.

The cache key hashes the C sources, the headers, the CasADi version, the compiler's identity
and the flags. A library is loaded only if the SHA-256 of its bytes matches the record written
beside it when it was built, and both are regular files of this user that nobody else may
write; anything else (stale, truncated, foreign) is rebuilt. Builds take a file lock and land
by atomic rename, so many processes starting at once compile once and never load a
half-written file. A long compile says so on stderr every PROGRESS_EVERY seconds.

Trust model: the cache is as trusted as the user's home. A cache folder owned by someone else
or writable by group or others is refused (exit 3, naming the folder and the fix); an existing
folder's mode is never changed; a new one is made 0700. Whoever can write the cache folder can
make this user run their code (as with ~/.bashrc): the checks above keep others out, and the
hash catches damaged files, but no check can tell a library the user planted from one built.
"""
from __future__ import annotations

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
from pathlib import Path

import casadi as ca

from ..base.errors import CacheError, CompileError
from .cachedir import cache_dir

# -pthread: tf_integrate_batch runs on POSIX threads.
# -fno-semantic-interposition: CasADi's C defines its helpers (casadi_sq, called for every
# square: 276 times in three_finger's rhs) as global functions; in a -fPIC library gcc must
# otherwise assume another library could replace them and calls each through the PLT
# instead of inlining x*x. -fno-plt: libm's sin and cos through the GOT, not a PLT stub.
# Together the rhs 2.31 → 2.09 µs in a C loop (the fastest of 7 under load; `make bench`).
BASE_CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-fast-math", "-fno-semantic-interposition",
               "-fno-plt", "-pthread")


# x86-64-v3 (AVX2, FMA) where this CPU has it: the right-hand side 3.2 → 2.3 µs (`make bench`).
# The flags are part of the cache key, so a library built for one CPU is never loaded on another.
X86_64_V3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave", "abm"}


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


def _run_compiler(cmds: list[list[str]], name: str) -> tuple[int, str]:
    """Run the compiler commands side by side (at most one per CPU), showing the elapsed time
    while they run; (the first nonzero return code or 0, that command's stderr). The
    compilers' messages go to temporary files (a pipe could fill and stall one)."""
    live = compile_notes is _stderr_note and sys.stderr.isatty()
    t0 = time.perf_counter()
    next_tick, next_note = 1.0, PROGRESS_EVERY
    jobs = max(1, min(len(cmds), os.cpu_count() or 1))
    waiting, running, result = list(cmds), [], (0, "")
    try:
        while running or (waiting and result[0] == 0):
            while waiting and len(running) < jobs and result[0] == 0:
                err = tempfile.TemporaryFile(mode="w+")
                running.append((subprocess.Popen(waiting.pop(0), stdout=subprocess.DEVNULL,
                                                 stderr=err, text=True), err))
            for proc, err in [r for r in running if r[0].poll() is not None]:
                running.remove((proc, err))
                err.seek(0)
                text = err.read()
                err.close()
                if proc.returncode != 0 and result[0] == 0:
                    result = (proc.returncode, text)
            if not running:
                continue
            time.sleep(0.05)
            elapsed = time.perf_counter() - t0
            if elapsed >= next_tick:
                next_tick += 1.0
                if live:
                    print(f"\rtripfinger: compiling {name}: {elapsed:.0f} s", end="",
                          file=sys.stderr, flush=True)
                elif elapsed >= next_note:
                    _note(f"still compiling {name}: {elapsed:.0f} s so far")
                    next_note += PROGRESS_EVERY
    except BaseException:
        for proc, err in running:
            proc.kill()
            proc.wait()
            err.close()
        raise
    finally:
        if live:
            print("\r\033[K", end="", file=sys.stderr, flush=True)
    return result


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


def build_commands(sources: list[Path], flags: tuple[str, ...], include: Path, objects: Path,
                   out: str) -> list[list[list[str]]]:
    """The compiler commands that build the library `out` from `sources`, in steps whose
    commands may run side by side: one command for one source; else each source compiled to
    an object in `objects`, then the link. (Each .c is compiled on its own either way: the
    code is the same.)"""
    cc, inc = compiler(), f"-I{include}"
    if len(sources) == 1:
        return [[[cc, *flags, inc, str(sources[0]), "-o", out, "-lm"]]]
    compile_flags = tuple(f for f in flags if f != "-shared")
    objs = [str(objects / f"{k}-{s.stem}.o") for k, s in enumerate(sources)]
    return [[[cc, *compile_flags, inc, "-c", str(s), "-o", o] for s, o in zip(sources, objs)],
            [[cc, *flags, *objs, "-o", out, "-lm"]]]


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
            objects = Path(tempfile.mkdtemp(dir=cdir, prefix=f".{name}-objects-"))
            steps = build_commands(sources, flags, include, objects, tmp)
            cmd = steps[-1][0]
            _note(f"compiling {name} for first use (once per model and machine)")
            t0 = time.perf_counter()
            try:
                for step in steps:       # the sources side by side, then the link
                    returncode, stderr = _run_compiler(step, name)
                    if returncode != 0:
                        raise CompileError(f"compiling {name} failed: {stderr.strip()[:2000]}")
            except BaseException:
                os.unlink(tmp)
                raise
            finally:
                shutil.rmtree(objects, ignore_errors=True)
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
