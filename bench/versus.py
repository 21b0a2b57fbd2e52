"""`make bench-versus REV=<commit>`: this checkout's speed against another commit's, side by side.

The machines are shared and noisy, so a figure from another day is no baseline. This runs
the same measurements on both checkouts, for each shipped model both have, alternating old
and new in separate processes (each with its own compile cache, compiled before timing), and
reports medians and their ratio:

- the model's Table I run for 5 s at the default tolerances (`simulate(..., t_end=5)`, wall
  time of the call, certificate included);
- the right-hand side in a C loop (bench/cloop.c, µs per call), and called from Python
  (`model.c_rhs(x, p)` through ctypes, µs per call), at the run's initial state.

Both checkouts must reach the same answer, or the comparison is refused: speed is never
bought with a different answer. The same C gives the same steps and the same final state to
1e-12; C that computes the same equations in another order (a new derivation of a term) gives
a trajectory that differs by rounding, amplified by the run but far below the integrator's
rtol 1e-8: the final states must then agree to 1e-9 of their largest entry, and the step
counts may differ.

    .venv/bin/python bench/versus.py --rev 9dc4346 --repeats 5 [--models three_finger two_finger]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Runs inside each checkout (PYTHONPATH puts that checkout's tripfinger/ first). Only API
# that both the old and the new runtime have.
PROBE = r"""
import ctypes, json, sys, time
import numpy as np
try:                                         # a release before the layers (tried first:
    from tripfinger import model as tm, params as tp   # an editable install would serve the
    from tripfinger.simulate import simulate           # layered modules to an old checkout)
except ImportError:                          # the layered runtime
    from tripfinger.compiled import model as tm
    from tripfinger.config import params as tp
    from tripfinger.run.simulate import simulate
name, cloop = sys.argv[1], sys.argv[2]
P = tp.table1() if name == "three_finger" else tp.from_dict({"model": {"name": name}})
m = tm.load(name)
simulate(P, t_end=0.05)                      # warm: compile, page in
t0 = time.perf_counter()
r = simulate(P, t_end=5.0)
t_sim = time.perf_counter() - t0
p = tp.pack(P, m.manifest)
x = np.ascontiguousarray(r.x[0])
n = 20000
t0 = time.perf_counter()
for _ in range(n):
    m.c_rhs(x, p)
t_rhs = (time.perf_counter() - t0) / n
cl = ctypes.CDLL(cloop)
DP = ctypes.POINTER(ctypes.c_double)
cl.tf_bench_loop.restype = ctypes.c_double
cl.tf_bench_loop.argtypes = [ctypes.c_void_p, ctypes.c_void_p, DP, DP, DP, ctypes.c_long]
lib = m._c if hasattr(m, "_c") else m.lib
fn, work = (ctypes.cast(getattr(lib, f), ctypes.c_void_p) for f in ("rhs", "rhs_work"))
out = np.empty(m.nx)
loops = []
for _ in range(5):
    t0 = time.perf_counter()
    cl.tf_bench_loop(fn, work, x.ctypes.data_as(DP), p.ctypes.data_as(DP), out.ctypes.data_as(DP), 50000)
    loops.append((time.perf_counter() - t0) / 50000)
print(json.dumps({"module": tm.__file__, "simulate_s": t_sim, "rhs_us": t_rhs * 1e6,
                  "loop_us": sorted(loops)[2] * 1e6, "steps": int(r.stats["steps"]),
                  "status": str(getattr(r.status, "value", r.status)),
                  "certificate": bool(getattr(getattr(r, "certificate", None), "passed", False)),
                  "x_final": r.x[-1].tolist()}))
"""

def checkout(rev: str, into: Path) -> Path:
    """`git archive` of `rev` unpacked into `into` (no .git, no venv)."""
    into.mkdir(parents=True)
    tar = into / "src.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(tar), rev],
                   check=True)
    with tarfile.open(tar) as t:
        t.extractall(into / "src", filter="data")
    return into / "src"


SAME_C, SAME_EQUATIONS = 1e-12, 1e-9   # the final states' agreement (see the docstring)


def probe(src: Path, cache: Path, model: str, cloop: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), TRIPFINGER_CACHE=str(cache),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", PROBE, model, str(cloop)], cwd=src, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"the probe of {model} in {src} failed:\n{out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # an editable install can serve a submodule the checkout lacks from another tree: refuse
    if not Path(got["module"]).resolve().is_relative_to(src.resolve()):
        raise SystemExit(f"the probe in {src} ran {got['module']}, not that checkout's code")
    return got


def cloop_library(tmp: Path) -> Path:
    """bench/cloop.c built into `tmp` (the C loop that times a library's rhs)."""
    so = tmp / "cloop.so"
    subprocess.run([os.environ.get("CC", "gcc"), "-O2", "-fPIC", "-shared",
                    str(ROOT / "bench" / "cloop.c"), "-o", str(so)], check=True)
    return so


def alternate(sides: dict[str, tuple[Path, Path, str]], cloop: Path,
              repeats: int) -> dict[str, list[dict]]:
    """Each side's probe (checkout, cache, model) `repeats` times, the sides alternating so
    that both see the same load, after one untimed probe each (the compile)."""
    for side in sides.values():
        probe(*side, cloop)
    runs: dict[str, list[dict]] = {name: [] for name in sides}
    for _ in range(repeats):
        for name, side in sides.items():
            runs[name].append(probe(*side, cloop))
    return runs


def compare(model: str, runs: dict[str, list[dict]]) -> bool:
    """Print the model's rows (runs "old" and "new"); False when their answers differ or the
    new run's certificate failed."""
    a, b = runs["old"][0], runs["new"][0]
    scale = max(max(abs(v) for v in a["x_final"]), 1e-300)
    diff = max(abs(u - v) for u, v in zip(a["x_final"], b["x_final"])) / scale
    same_c = a["steps"] == b["steps"] and diff <= SAME_C
    if a["status"] != b["status"] or diff > SAME_EQUATIONS or not b["certificate"]:
        print(f"{model}: different answers: steps {a['steps']} vs {b['steps']}, status "
              f"{a['status']} vs {b['status']}, certificate {b['certificate']}, final state "
              f"differs by {diff:.3g} (relative)")
        return False
    print(f"{model}: same answer: steps {a['steps']} and {b['steps']}, final states equal to "
          f"{diff:.2g} relative ({'the same steps' if same_c else 'rounding only'})")
    for key, label in (("simulate_s", "Table I 5 s [s]"), ("loop_us", "rhs, C loop [µs]"),
                       ("rhs_us", "c_rhs from Python [µs]")):
        old = statistics.median(r[key] for r in runs["old"])
        new = statistics.median(r[key] for r in runs["new"])
        print(f"| {model} | {label} | {old:.4g} | {new:.4g} | {new / old:.3f} |")
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", required=True, help="the commit to compare against")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--models", nargs="+", default=None,
                    help="shipped models to compare (default: every one both checkouts have)")
    args = ap.parse_args(argv)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        old_src = checkout(args.rev, tmp / "old")
        sides = {"old": (old_src, tmp / "cache-old"), "new": (ROOT, tmp / "cache-new")}
        cloop = cloop_library(tmp)
        both = sorted(d.name for d in (ROOT / "generated").iterdir()
                      if (d / "manifest.json").is_file() and (old_src / "generated" / d.name /
                                                              "manifest.json").is_file())
        models = args.models or both
        for src, cache in sides.values():
            cache.mkdir(mode=0o700)
        print(f"load average at start {os.getloadavg()[0]:.2f}")
        print(f"| model | measure | {args.rev} | this checkout | new / old |")
        print("|---|---|---|---|---|")
        for model in models:
            runs = alternate({k: (src, cache, model) for k, (src, cache) in sides.items()},
                             cloop, args.repeats)
            ok = compare(model, runs) and ok
        print(f"load average at end {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
