"""`make bench`: tripfinger's speed against a careful NumPy/SciPy baseline.

One table, every row measured in this run on this machine (medians of repeats):
right-hand-side cost (compiled in a C loop, compiled called from Python, the baseline's
lambdified NumPy); Table I for 5 s at rtol 1e-8 and 1e-10 (tripfinger vs the baseline, with
steps, evaluations and real-time factor); a batch of 64 Table I variants on one and two
worker processes; first-use compile time, `make derive` time and the peak memory of
`tripfinger simulate`. It also checks that tripfinger's and the baseline's Table I
trajectories agree, so that speed is never bought with a different answer, and exits 1 if
they do not. The table is printed and saved as bench/results.md.

    .venv/bin/python bench/bench.py            # the full run (`make bench`, ~5 min idle)
    .venv/bin/python bench/bench.py --quick    # a smoke run: short windows, few repeats
"""
from __future__ import annotations

import os

# One BLAS thread everywhere (set before numpy loads; spawned workers inherit it): the
# rows are per-core figures, and an idle OpenBLAS pool spinning beside a worker would be
# charged to the batch.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import ctypes  # noqa: E402
import multiprocessing as mp  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
for _p in (str(ROOT), str(BENCH)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import casadi as ca  # noqa: E402
import scipy  # noqa: E402

import tripfinger.compiled.integrator_abi as abi  # noqa: E402
import tripfinger.compiled.model as tmodel  # noqa: E402
from tripfinger.compiled import build
from tripfinger.config.params import pack, table1  # noqa: E402
from tripfinger.run.simulate import simulate  # noqa: E402
from tripfinger.config.state import initial_state  # noqa: E402

T_END = 5.0
TOLERANCES = ((1e-8, 1e-10), (1e-10, 1e-12))
# The compiled integrator's methods (tripfinger/compiled/csrc/integrator.c, tf_options.method).
ENTRIES = {"DOPRI5": "dopri5", "DOP853": "dop853"}
AGREE_FACTOR = 100.0
DP = ctypes.POINTER(ctypes.c_double)


# --- helpers ------------------------------------------------------------------------------
def median_time(fn, repeats: int) -> float:
    """Median wall seconds of fn() over `repeats` calls."""
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def per_call_us(fn, n: int, repeats: int) -> float:
    """Median µs per call of fn over `repeats` loops of n calls."""
    def loop():
        for _ in range(n):
            fn()
    return median_time(loop, repeats) / n * 1e6


class _Entry:
    """Stands in for Model.integrate so that simulate() integrates with one chosen method
    whatever integrator.method says (name None: the shipped choice, recorded in `seen`)."""

    def __init__(self, fn, name: str | None):
        self._fn, self._name = fn, name
        self.seen: set[str] = set()

    def __call__(self, opt, *args):
        o = opt._obj                        # the tf_options behind ctypes.byref
        self.seen.add({v: k for k, v in abi.METHODS.items()}[o.method])
        if self._name is not None:
            o.method = abi.METHODS[self._name]
        return self._fn(opt, *args)


class _Library:
    """A model library with some of its entries replaced (Model.integrate is a property that
    reads the library's tf_integrate, so the library is what the bench swaps)."""

    def __init__(self, lib, **entries):
        self._lib = lib
        self.__dict__.update(entries)

    def __getattr__(self, name):
        return getattr(self._lib, name)


def _swap_library(model, lib) -> None:
    model.__dict__["_c"] = lib      # Model._c is a cached_property: its value lives here


@contextmanager
def entry(model, name: str | None):
    """simulate() with the integrator entry `name` (None: as shipped, recording its choice)."""
    saved = model._c
    proxy = _Entry(saved.tf_integrate, name)
    _swap_library(model, _Library(saved, tf_integrate=proxy))
    try:
        yield proxy
    finally:
        _swap_library(model, saved)


def available_entries(model) -> dict[str, str]:
    return dict(ENTRIES)


def default_entry(model) -> str:
    """Which integrator entry simulate() calls as shipped (observed, not assumed)."""
    with entry(model, None) as proxy:
        simulate(t_end=0.002)
    names = {v: k for k, v in ENTRIES.items()}
    return ", ".join(names.get(s, s) for s in sorted(proxy.seen)) or "?"


def machine() -> dict:
    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    return {"cpu": cpu, "cores": os.cpu_count(), "usable": affinity,
            "load": os.getloadavg(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "casadi": ca.__version__,
            "cc": build.compiler_identity(), "cflags": " ".join(build.cflags()),
            "platform": platform.platform()}


# --- the table ------------------------------------------------------------------------------
@dataclass
class Row:
    what: str
    tripfinger: str = "—"
    baseline: str = "—"
    ratio: str = "—"
    details: str = ""
    target: str = ""
    verdict: str = ""


@dataclass
class Table:
    rows: list[Row] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def add(self, row: Row) -> None:
        self.rows.append(row)
        print(f"  {row.what}: {row.tripfinger} | {row.baseline} | {row.ratio} | {row.details}"
              f" {row.verdict}", flush=True)

    def markdown(self) -> str:
        head = ["measurement", "tripfinger", "baseline", "baseline ÷ tripfinger", "details",
                "target", "verdict"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in self.rows:
            cells = [r.what, r.tripfinger, r.baseline, r.ratio, r.details, r.target, r.verdict]
            lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
        return "\n".join(lines)


def verdict(value: float, limit: float, smaller_is_better: bool = True) -> str:
    """'met' or 'missed by x%' against a target."""
    ok = value <= limit if smaller_is_better else value >= limit
    if ok:
        return "met"
    miss = (value / limit - 1) if smaller_is_better else (1 - value / limit)
    return f"MISSED by {100 * miss:.0f}%"


def fmt_n(n: float) -> str:
    return f"{n:,.0f}"


# --- rows -----------------------------------------------------------------------------------
def cloop_library(tmp: Path) -> ctypes.CDLL:
    so = tmp / "cloop.so"
    cmd = [build.compiler(), "-O2", "-fPIC", "-shared", str(BENCH / "cloop.c"), "-o", str(so)]
    subprocess.run(cmd, check=True, capture_output=True)
    lib = ctypes.CDLL(str(so))
    lib.tf_bench_loop.restype = ctypes.c_double
    lib.tf_bench_loop.argtypes = [ctypes.c_void_p, ctypes.c_void_p, DP, DP, DP, ctypes.c_long]
    return lib


# The other build of the same sources: portable -O2 where tripfinger.compiled.model ships x86-64-v3.
SUGGESTED_FLAGS = build.BASE_CFLAGS
X86_64_V3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"}


def cpu_has_x86_64_v3() -> bool:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    flags = next((ln.split(":", 1)[1].split() for ln in text.splitlines()
                  if ln.startswith("flags")), [])
    return platform.machine() == "x86_64" and X86_64_V3 <= set(flags) and (
        "abm" in flags or "lzcnt" in flags)


def flagged_library(tmp: Path, model, flags: tuple[str, ...]) -> ctypes.CDLL:
    """The model + integrator library built as tripfinger.compiled.model does, with other flags."""
    so = tmp / "flagged.so"
    src = model.sources
    cmd = [build.compiler(), *flags, f"-I{model.dir}", *map(str, src), "-o", str(so), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    lib = ctypes.CDLL(str(so))
    abi.declare(lib)
    return lib


@contextmanager
def library(model, lib):
    """simulate() with the integrator of another build of the same sources."""
    saved = model._c
    _swap_library(model, lib)
    try:
        yield
    finally:
        _swap_library(model, saved)


def flags_rows(tab: Table, model, P, x, p, entries: dict[str, str], reps: int,
               quick: bool, baseline_5s: float | None, cl) -> None:
    """The portable build (no -march) beside the shipped one, which uses x86-64-v3 where the
    CPU has it (tripfinger.compiled.build.cflags())."""
    if "-march=x86-64-v3" not in build.cflags():
        tab.add(Row("Portable vs x86-64-v3 build", details="not measured: this CPU lacks "
                    "AVX2/FMA, so tripfinger ships the portable build"))
        return
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        lib = flagged_library(Path(tmp), model, SUGGESTED_FLAGS)
        build_s = time.perf_counter() - t0
        n, rreps = (5000, 3) if quick else (50000, 7)
        us = c_loop_us(cl, lib, "rhs", x, p, model.nx, n, rreps)
        tab.add(Row("RHS, C loop, portable build (" + " ".join(SUGGESTED_FLAGS[:1])
                    + ", no -march; TRIPFINGER_PORTABLE=1)", f"{us:.2f} µs",
                    details=f"gcc build {build_s:.0f} s",
                    target="≤ 4 µs", verdict=verdict(us, 4.0)))
        for label, name in entries.items():
            walls = []
            with library(model, lib), entry(model, name):
                for _ in range(reps):
                    t0 = time.perf_counter()
                    r = simulate(P, T_END, rtol=1e-8, atol=1e-10)
                    walls.append(time.perf_counter() - t0)
            wall = statistics.median(walls)
            ratio = baseline_5s / wall if baseline_5s else float("nan")
            v1, v2 = verdict(wall, 0.5), verdict(ratio, 100.0, smaller_is_better=False)
            tab.add(Row(f"Table I 5 s, rtol 1e-08, {label}, portable build (no -march)",
                        f"{wall:.3f} s",
                        f"{baseline_5s:.1f} s" if baseline_5s else "—", f"{ratio:.0f}×",
                        f"median of {reps}; {r.status}; {fmt_n(r.stats['rhs_evaluations'])} "
                        "rhs evals", "≤ 0.5 s and ≥ 100×",
                        "met" if v1 == v2 == "met" else f"wall {v1}; ratio {v2}"))


def c_loop_us(cl, lib, fname: str, x, p, n_out: int, n: int, repeats: int) -> float:
    """µs per call of the library `lib`'s function `fname`, n calls in cloop.c's C loop."""
    fn = ctypes.cast(getattr(lib, fname), ctypes.c_void_p)
    work = ctypes.cast(getattr(lib, fname + "_work"), ctypes.c_void_p)
    out = np.empty(n_out)

    def run():
        cl.tf_bench_loop(fn, work, x.ctypes.data_as(DP), p.ctypes.data_as(DP),
                         out.ctypes.data_as(DP), n)
    return median_time(run, repeats) / n * 1e6


def rhs_rows(tab: Table, model, x, p, baselines, cl, quick: bool) -> dict[str, float]:
    n, reps = (5000, 3) if quick else (50000, 7)
    us_loop = c_loop_us(cl, model._c, "rhs", x, p, model.nx, n, reps)
    cost = {"rhs": us_loop,
            "outputs": c_loop_us(cl, model._c, "outputs", x, p, model.ny, n // 10, reps),
            "validity": c_loop_us(cl, model._c, "validity", x, p, len(model.validity_names),
                                  n, reps)}
    tab.add(Row("RHS, compiled, C loop (bench/cloop.c)", f"{us_loop:.2f} µs",
                details=f"median of {reps} loops × {n:,}; outputs() {cost['outputs']:.2f} µs, "
                        f"validity() {cost['validity']:.2f} µs per call the same way",
                target="≤ 4 µs", verdict=verdict(us_loop, 4.0)))
    m_py = 2000 if not quick else 300
    us_py = per_call_us(lambda: model.c_rhs(x, p), m_py, reps)
    f = model.function("rhs")
    xd, pd = ca.DM(x), ca.DM(p)
    us_ca = per_call_us(lambda: f(xd, pd), m_py, reps)
    tab.add(Row("RHS, compiled, from Python: `model.c_rhs` (ctypes)", f"{us_py:.1f} µs",
                details=f"median of {reps} × {m_py:,} calls"))
    tab.add(Row("RHS, compiled, from Python: CasADi external `rhs`, DM args", f"{us_ca:.1f} µs",
                details=f"median of {reps} × {m_py:,} calls"))
    m_bl = 50 if quick else 300
    for b in baselines:
        b.set_params(p)
        us = per_call_us(lambda: b.rhs(0.0, x), m_bl, reps)
        cost[f"baseline_{b.modules}"] = us
        tab.add(Row(f"RHS, baseline: lambdify(cse=True, modules={b.modules!r}) + "
                    "numpy.linalg.solve", baseline=f"{us:.0f} µs", ratio=f"{us / us_loop:.0f}× "
                    f"(C loop), {us / us_py:.0f}× (`c_rhs`)",
                    details=f"median of {reps} × {m_bl} calls"))
    return cost


def compare(r, bx: np.ndarray, bf: np.ndarray, n: int, rtol: float, atol: float,
            model) -> tuple[bool, str]:
    """tripfinger vs baseline at the common sample times: object pose and contact forces.

    Both integrators keep each step's local error below rtol·|y| + atol; measured against an
    rtol 1e-12 reference their global errors over Table I stay below 10·rtol relative (see
    docs/README-bench.md), so AGREE_FACTOR = 100 leaves a margin without hiding a different
    answer (a wrong sign, gain or term moves these by ≫ 1e-4).
    """
    fs = [f"f_{f}" for f in model.fingers]
    sx, sq = model.state["object.x"].slice, model.state["object.quat"].slice
    dx = np.abs(r.x[:n, sx] - bx[:n, sx]).max()
    dq = np.abs(r.x[:n, sq] - bx[:n, sq]).max()
    tf_f = np.column_stack([r[f][:n] for f in fs])
    df = np.abs(tf_f - bf[:n]).max()
    tol_x = AGREE_FACTOR * (rtol * np.abs(bx[:n, sx]).max() + atol)
    tol_q = AGREE_FACTOR * (rtol + atol)
    tol_f = AGREE_FACTOR * rtol * np.abs(bf[:n]).max()
    ok = bool(dx <= tol_x and dq <= tol_q and df <= tol_f) and len(r.t) >= n
    text = (f"max |Δ| over {n:,} common samples: object x {dx:.1e} m (tol {tol_x:.0e}), "
            f"quat {dq:.1e} (tol {tol_q:.0e}), f_j {df:.1e} N (tol {tol_f:.0e})")
    return ok, text


def table1_rows(tab: Table, model, P, p, base, entries: dict[str, str], default: str,
                reps: int, bl_window: float, bl_reps: int, cost: dict) -> dict:
    summary = {}
    for rtol, atol in TOLERANCES:
        runs = {}
        for label, name in entries.items():
            walls, r = [], None
            with entry(model, name):
                for _ in range(reps):
                    t0 = time.perf_counter()
                    r = simulate(P, T_END, rtol=rtol, atol=atol)
                    walls.append(time.perf_counter() - t0)
            runs[label] = (statistics.median(walls), r)
        n = int(round(min(bl_window, T_END) / P.integrator.dt_out)) + 1
        ref = runs[next(iter(runs))][1]
        bls = [base.simulate(ref.x[0], p, bl_window, rtol, atol, t_eval=ref.t[:n])
               for _ in range(bl_reps)]
        bl = bls[-1]
        bl_wall = statistics.median(b.wall_time for b in bls)
        scale = T_END / bl_window
        bl_5s = bl_wall * scale
        bf = np.array([base.forces(xk) for xk in bl.x])
        window = ("5 s, one full run" if bl_window >= T_END and bl_reps == 1 else
                  f"{bl_window:g} s window × {scale:g} (scaled per simulated second), "
                  f"median of {bl_reps}" if bl_window < T_END else f"median of {bl_reps}")
        for label, (wall, r) in runs.items():
            st = r.stats
            is_default = label in default
            ok, agree = compare(r, bl.x, bf, n, rtol, atol, model)
            if not ok or r.status != "success" or bl.status != 0:
                tab.failures.append(f"Table I rtol {rtol:g}, {label}: {agree}; tripfinger "
                                    f"{r.status}, baseline status {bl.status}")
            ratio = bl_5s / wall
            split = time_split(st, len(r.t), cost, wall)
            target, verd = "", ""
            if rtol == 1e-8:
                target = "≤ 0.5 s and ≥ 100×"
                v1, v2 = verdict(wall, 0.5), verdict(ratio, 100.0, smaller_is_better=False)
                verd = "met" if v1 == v2 == "met" else f"wall {v1}; ratio {v2}"
            tab.add(Row(
                f"Table I 5 s, rtol {rtol:g} / atol {atol:g}: wall s, {label}"
                + (" (what simulate() calls)" if is_default else " (opt-in entry)"),
                f"{wall:.3f} s", f"{bl_5s:.1f} s", f"{ratio:.0f}×",
                f"tripfinger median of {reps}, {st['steps']:,} steps ({st['rejected']:,} "
                f"rejected), {fmt_n(st['rhs_evaluations'])} rhs evals, real-time factor "
                f"{T_END / wall:.1f}×; baseline {window}: {bl.steps * scale:,.0f} steps, "
                f"{fmt_n(bl.nfev * scale)} rhs evals, real-time factor {T_END / bl_5s:.2f}×; "
                f"time split: {split}; agreement: {agree} → "
                f"{'agree' if ok else 'DISAGREE'}", target, verd))
            summary[(rtol, label)] = {"wall": wall, "ratio": ratio, "stats": st,
                                      "baseline_5s": bl_5s}
    fast = min((k for k in summary if k[0] == 1e-8), key=lambda k: summary[k]["wall"])
    with entry(model, entries[fast[1]]):
        bare = median_time(lambda: simulate(P, T_END, rtol=1e-8, atol=1e-10,
                                            check_certificate=False), reps)
    full = summary[fast]["wall"]
    tab.add(Row(f"Table I 5 s, rtol 1e-08, {fast[1]}, check_certificate=False", f"{bare:.3f} s",
                details=f"median of {reps}: the per-chunk certificate check costs "
                f"{1e3 * (full - bare):.0f} ms of the {full:.3f} s above (each sample is "
                "checked once, chunk by chunk)"))
    return summary


def time_split(st: dict, n_samples: int, cost: dict, wall: float) -> str:
    """Where a run's wall time goes, from the counts and the per-call C costs."""
    t_rhs = st["rhs_evaluations"] * cost["rhs"] * 1e-6
    t_val = st["validity_evaluations"] * cost["validity"] * 1e-6
    t_out = n_samples * cost["outputs"] * 1e-6
    rest = wall - t_rhs - t_val - t_out
    return (f"rhs {100 * t_rhs / wall:.0f}%, validity {100 * t_val / wall:.0f}%, outputs "
            f"{100 * t_out / wall:.0f}%, rest (stepper arithmetic, Python chunk loop, "
            f"certificate, initial state) {100 * rest / wall:.0f}%")


# --- the batch -----------------------------------------------------------------------------
def batch_variants(n: int, seed: int = 5) -> list[dict]:
    """n Table I variants with small random initial object velocities (made consistent by
    simulate(): docs/model.md §9's projection)."""
    rng = np.random.default_rng(seed)
    return [{"object.w0": rng.normal(0.0, 0.3, 3).round(6).tolist(),
             "object.xd0": rng.normal(0.0, 2e-3, 3).round(8).tolist()} for _ in range(n)]


_WORKER_ENTRY: str | None = None


def _worker_init(entry_name: str) -> None:
    global _WORKER_ENTRY
    _WORKER_ENTRY = entry_name
    m = tmodel.load("three_finger")
    _swap_library(m, _Library(m._c, tf_integrate=_Entry(m._c.tf_integrate, entry_name)))


def _batch_run(args: tuple[dict, float]) -> tuple[str, float, float]:
    """One variant in a worker: (status, wall s, CPU s of this process)."""
    overrides, t_end = args
    t0, c0 = time.perf_counter(), time.process_time()
    r = simulate(table1().with_values(**overrides), t_end)
    return r.status, time.perf_counter() - t0, time.process_time() - c0


@dataclass
class Batch:
    rate: float          # runs per wall second
    wall: float
    cpu_per_run: float   # mean CPU seconds per run (insensitive to other load on the machine)
    statuses: list[str]
    load: float          # 1-min load average just before


def batch_rate(entry_name: str, variants: list[dict], workers: int, t_end: float) -> Batch:
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(entry_name,)) as ex:
        list(ex.map(_batch_run, [(variants[0], 0.05)] * workers))  # start and warm every worker
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = list(ex.map(_batch_run, [(v, t_end) for v in variants], chunksize=1))
        wall = time.perf_counter() - t0
    return Batch(len(variants) / wall, wall, statistics.fmean(r[2] for r in res),
                 [r[0] for r in res], load)


def batch_rows(tab: Table, entries: dict[str, str], default: str, n: int, t_end: float) -> None:
    variants = batch_variants(n)
    scale = T_END / t_end
    for label, name in entries.items():
        b1 = batch_rate(name, variants, 1, t_end)
        b2 = batch_rate(name, variants, 2, t_end)
        bad = sum(s != "success" for s in b1.statuses + b2.statuses)
        per_hour = b1.rate * 3600 / scale
        per_cpu_hour = 3600 / b1.cpu_per_run / scale
        tag = " (what simulate() calls)" if label in default else " (opt-in entry)"
        tab.add(Row(f"Batch: {n} Table I variants × {t_end:g} s, runs/s, 1 worker, {label}{tag}",
                    f"{b1.rate:.2f} /s", details=f"{b1.wall:.1f} s wall, load {b1.load:.1f} "
                    f"before; = {per_hour:,.0f} five-second runs per hour of wall, "
                    f"{per_cpu_hour:,.0f} per hour of CPU ({b1.cpu_per_run:.3f} CPU s per run); "
                    f"object w0 ~ N(0, 0.3 rad/s), xd0 ~ N(0, 2 mm/s), seed 5; {bad} of "
                    f"{2 * n} runs not 'success'",
                    target="≥ 5,000 per core-hour",
                    verdict=verdict(per_hour, 5000, False)))
        contention = b2.cpu_per_run / b1.cpu_per_run
        tab.add(Row(f"Batch: same, 2 worker processes, {label}", f"{b2.rate:.2f} /s",
                    ratio=f"{b2.rate / b1.rate:.2f}× one worker",
                    details=f"{b2.wall:.1f} s wall, load {b2.load:.1f} before; CPU s per run "
                    f"{b2.cpu_per_run:.3f} ({contention:.2f}× one worker's: with two free "
                    f"cores this would give {2 / contention:.2f}×)",
                    target="≥ 1.8× one worker", verdict=verdict(b2.rate / b1.rate, 1.8, False)))
        if bad:
            tab.failures.append(f"batch {label}: {bad} runs did not succeed")


# --- one-off costs --------------------------------------------------------------------------
def simulate_batch_rows(tab: Table, n: int, t_end: float) -> None:
    """tripfinger.simulate_batch on 1 and 2 threads in this process: the same variants as the
    process-pool rows, integrated in C (GIL released), certificate and checks in Python."""
    from tripfinger import simulate_batch
    runs = [table1().with_values(**v) for v in batch_variants(n)]
    scale = T_END / t_end
    simulate_batch(runs[:2], 0.05, threads=2)           # load the library, start threads once
    out = {}
    for threads in (1, 2):
        load = os.getloadavg()[0]
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_batch(runs, t_end, threads=threads)
        out[threads] = (time.perf_counter() - t0, time.process_time() - c0, load, res)
    alone = simulate(runs[0], t_end)
    same = all(np.array_equal(alone.x, r[3][0].x) for r in out.values())
    bad = sum(r.status != "success" for v in out.values() for r in v[3])
    wall1, cpu1, load1, _ = out[1]
    wall2, cpu2, load2, _ = out[2]
    per_cpu_hour = 3600 * n / cpu1 / scale
    tab.add(Row(f"simulate_batch: {n} Table I variants × {t_end:g} s, 1 thread",
                f"{n / wall1:.2f} /s", details=f"{wall1:.1f} s wall, load {load1:.1f} before; "
                f"= {3600 * n / wall1 / scale:,.0f} five-second runs per hour of wall, "
                f"{per_cpu_hour:,.0f} per core-hour of CPU; run 0 bit-identical to simulate(): "
                f"{'yes' if same else 'NO'}; {bad} of {2 * n} runs not 'success'",
                target="≥ 20,000 per core-hour", verdict=verdict(per_cpu_hour, 20000, False)))
    tab.add(Row(f"simulate_batch: same, 2 threads", f"{n / wall2:.2f} /s",
                ratio=f"{wall1 / wall2:.2f}× one thread",
                details=f"{wall2:.1f} s wall, load {load2:.1f} before; CPU s per run "
                f"{cpu2 / n:.3f} ({cpu2 / cpu1:.2f}× one thread's)",
                target="≥ 1.9× one thread", verdict=verdict(wall1 / wall2, 1.9, False)))
    if not same or bad:
        tab.failures.append(f"simulate_batch: bit-identical {same}, {bad} runs not 'success'")


def first_use_row(tab: Table) -> None:
    # .library: loading a model compiles nothing; its library is built on first use
    code = ("import time; t = time.perf_counter(); import tripfinger.compiled.model as m; "
            "m.load('three_finger').library; print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, TRIPFINGER_CACHE=cache)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        wall = time.perf_counter() - t0
        inner = float(out.stdout.strip().splitlines()[-1])
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, check=True)
        warm = time.perf_counter() - t0
    tab.add(Row("First use: compile the three-finger library into a fresh cache",
                f"{wall:.1f} s", details=f"a new process with an empty $TRIPFINGER_CACHE; "
                f"{inner:.1f} s of it in import + load; the same process once cached: "
                f"{warm:.1f} s", target="≤ 30 s", verdict=verdict(wall, 30.0)))


def derive_row(tab: Table) -> None:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "derive", "--out", out], cwd=ROOT,
                       capture_output=True, check=True)
        wall = time.perf_counter() - t0
    tab.add(Row("`make derive` (`python -m derive --out <tmp>`, both hands)", f"{wall:.1f} s",
                details="SymPy → CasADi → C sources and manifests, into a temp dir",
                target="≤ 60 s", verdict=verdict(wall, 60.0)))


def coulomb_row(tab: Table, reps: int, t_end: float) -> None:
    """Table I under Coulomb contacts with μ_s above every coefficient the rolling run needs
    (so nothing slips: the same motion), against the rolling run, timed alternately in this
    process (median of `reps` each); the goal is a ratio ≤ 1.3."""
    rolling = table1()
    base = simulate(rolling, t_end=t_end)
    need = max(float(base.output(f"mu_{f}").max()) for f in base.model.fingers)
    coulomb = rolling.with_values(**{"contact.model": "coulomb", "contact.mu_static": 2 * need})
    warm = simulate(coulomb, t_end=t_end)      # first use: the Coulomb library and its terms
    walls = {"rolling": [], "coulomb": []}
    for _ in range(reps):
        for name, P in (("rolling", rolling), ("coulomb", coulomb)):
            t0 = time.perf_counter()
            r = simulate(P, t_end=t_end)
            walls[name].append(time.perf_counter() - t0)
    roll, coul = (statistics.median(walls[k]) for k in ("rolling", "coulomb"))
    ratio = coul / roll
    transitions = len(warm.contact["transitions"])
    tab.add(Row(f"Table I {t_end:g} s, contact.model = \"coulomb\" (μ_s = {2 * need:.3g}, twice "
                "the rolling run's largest need)", f"{coul:.3f} s", f"{roll:.3f} s (rolling)",
                f"{ratio:.2f}× of rolling",
                details=f"median of {reps} each, alternating; {transitions} transitions, "
                        f"status {r.status}, {warm.stats['steps']:,} steps against rolling's "
                        f"{base.stats['steps']:,}",
                target="≤ 1.3× of rolling", verdict=verdict(ratio, 1.3)))


def peak_rss_row(tab: Table) -> None:
    """The peak resident memory of `tripfinger simulate` (Table I, figures, result folder),
    as the process itself reports it after the run: VmHWM of /proc/self/status, the peak of
    its own address space. (ru_maxrss would not do: Linux carries the pre-exec peak of a
    forked child, a copy of this bench process with SymPy loaded, across the exec.)"""
    code = ("import sys\nfrom tripfinger.commands.cli import main\n"
            "rc = main(['simulate', '--overwrite', '-q'])\n"
            "hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
            "print('maxrss', hwm[0] if hwm else 'nan', file=sys.stderr)\n"
            "sys.exit(rc)")
    cmd = [sys.executable, "-c", code]
    with tempfile.TemporaryDirectory() as cwd:
        # once first, so that the measured run compiles nothing
        subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
        wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("maxrss ")]
    rss_mb = float(lines[-1].split()[1]) / 1024.0 if lines else float("nan")  # kB
    tab.add(Row("Peak memory (max RSS) of one Table I run", f"{rss_mb:.0f} MB",
                details=f"`tripfinger simulate` (its main() in a new process, which reports "
                        f"its own VmHWM); exit {proc.returncode}, {wall:.1f} s wall incl. "
                        "start-up" + (f"; stderr: {proc.stderr[-200:]}" if proc.returncode
                                      else "")))


# --- main -----------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 0.5 s baseline window, 2 repeats, 8-run batch")
    ap.add_argument("--repeats", type=int, default=None, help="tripfinger Table I repeats (5)")
    ap.add_argument("--baseline-window", type=float, default=None,
                    help="simulated seconds the baseline is timed over (5 = the full run)")
    ap.add_argument("--baseline-repeats", type=int, default=1)
    ap.add_argument("--batch", type=int, default=None, help="batch size (64)")
    ap.add_argument("--out", default=str(BENCH / "results.md"))
    args = ap.parse_args(argv)
    quick = args.quick
    reps = args.repeats or (2 if quick else 5)
    bl_window = args.baseline_window or (0.5 if quick else T_END)
    n_batch = args.batch or (8 if quick else 64)
    batch_t = 1.0 if quick else T_END

    t_start = time.perf_counter()
    mach = machine()
    print(f"machine: {mach['cpu']}, {mach['cores']} cores ({mach['usable']} usable), load "
          f"{mach['load'][0]:.2f}", flush=True)
    model = tmodel.load("three_finger")
    P = table1()
    p = pack(P, model.manifest)
    x = initial_state(model, P).x
    entries = available_entries(model)
    default = default_entry(model)
    print(f"integrator entries: {', '.join(entries)}; simulate() calls {default}", flush=True)

    from baseline import Baseline
    t0 = time.perf_counter()
    baselines = [Baseline(model.manifest, modules=mod) for mod in ("math", "numpy")]
    print(f"baseline built in {time.perf_counter() - t0:.1f} s", flush=True)

    tab = Table()
    with tempfile.TemporaryDirectory() as tmp:
        cl = cloop_library(Path(tmp))
        cost = rhs_rows(tab, model, x, p, baselines, cl, quick)
        fastest = min(baselines, key=lambda b: cost[f"baseline_{b.modules}"])
        summary = table1_rows(tab, model, P, p, fastest, entries, default, reps, bl_window,
                              args.baseline_repeats, cost)
        first = next(iter(entries))
        flags_rows(tab, model, P, x, p, entries, reps, quick,
                   summary.get((1e-8, first), {}).get("baseline_5s"), cl)
    batch_rows(tab, entries, default, n_batch, batch_t)
    simulate_batch_rows(tab, n_batch, batch_t)
    coulomb_row(tab, reps, T_END if not quick else 1.0)
    first_use_row(tab)
    derive_row(tab)
    peak_rss_row(tab)
    elapsed = time.perf_counter() - t_start
    mach_end = os.getloadavg()

    text = render(tab, mach, mach_end, default, fastest.modules, bl_window, elapsed, quick)
    print()
    print(text)
    Path(args.out).write_text(text)
    print(f"\nsaved {args.out}")
    if tab.failures:
        print("\nFAILED:\n  " + "\n  ".join(tab.failures), file=sys.stderr)
        return 1
    return 0


def render(tab: Table, mach: dict, load_end, default: str, bl_modules: str, bl_window: float,
           elapsed: float, quick: bool) -> str:
    lines = [
        "# `make bench` results" + (" (--quick smoke run, not the reference table)" if quick
                                    else ""),
        "",
        f"Machine: {mach['cpu']}, {mach['cores']} cores ({mach['usable']} usable); "
        f"{mach['platform']}; Python {mach['python']}, NumPy {mach['numpy']}, SciPy "
        f"{mach['scipy']}, CasADi {mach['casadi']}; {mach['cc']} with {mach['cflags']}.",
        f"Load average at start {mach['load'][0]:.2f}, at end {load_end[0]:.2f} (the "
        "machine may be shared: rows are measured side by side in one run, so compare "
        "ratios). One BLAS thread. Whole run "
        f"{elapsed / 60:.1f} min.",
        "",
        f"simulate() calls the {default} entry of tripfinger/compiled/csrc/integrator.c; the other "
        "entry is measured through the same simulate() with the C entry swapped. Baseline: "
        f"bench/baseline.py, lambdify(cse=True, modules={bl_modules!r}) (the faster of "
        "'math' and 'numpy', rows 4–5) + numpy.linalg.solve of the 25 × 25 KKT system + "
        "solve_ivp(DOP853), same x0, parameters, tolerances and 1 ms sample grid; "
        + ("timed over the full 5 s." if bl_window >= T_END else
           f"timed over the first {bl_window:g} s and scaled to 5 s per simulated second."),
        "",
        tab.markdown(),
        "",
    ]
    if tab.failures:
        lines += ["**Failures:**", ""] + [f"- {f}" for f in tab.failures] + [""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
