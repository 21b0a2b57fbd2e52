"""`make bench-hand HAND=<hand file>`: a derived hand against the shipped model it describes.

The paper's hand can be written in hand-file format 2 (general chains, its numbers folded into
the expressions as exact rationals) or taken from its URDF. Such a hand must run as fast as
the shipped `three_finger`, whose link numbers are run-time parameters. This derives HAND into
a temporary folder, then runs the same two measurements on both models, alternating them in
separate processes (one compile cache, compiled before timing), and reports medians and
their ratio:

- Table I for 5 s at the default tolerances (`simulate`, wall time of the call, certificate
  included), each model with its own Table I parameters;
- the right-hand side in a C loop (bench/cloop.c, µs per call) at Table I's initial state.

Both must reach the same Table I state, to 1e-9 of the final state's largest entry, or the
comparison is refused: right-hand sides that differ by rounding only may take a few steps
more or fewer, but their trajectories differ by far less than the integrator's rtol 1e-8;
a different model (a link length or an inertia off) differs by far more.

    .venv/bin/python bench/hand_versus.py --hand examples/hands/three_finger_format2.toml
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AGREE = 1e-9   # relative, of the final state's largest entry (see the docstring)

PROBE = r"""
import ctypes, json, subprocess, sys, time
from pathlib import Path
import numpy as np
from tripfinger.compiled import build, model as tm
from tripfinger.config import params as tp
from tripfinger.run.simulate import simulate
ref, cloop = sys.argv[1], sys.argv[2]
P = tp.table1() if ref == "three_finger" else tp.from_dict({"model": {"name": ref}})
m = tm.load(ref)
simulate(P, t_end=0.05)                      # warm: compile, page in
t0 = time.perf_counter()
r = simulate(P, t_end=5.0)
t_sim = time.perf_counter() - t0
p = tp.pack(P, m.manifest)
x = np.ascontiguousarray(r.x[0])
cl = ctypes.CDLL(cloop)
DP = ctypes.POINTER(ctypes.c_double)
cl.tf_bench_loop.restype = ctypes.c_double
cl.tf_bench_loop.argtypes = [ctypes.c_void_p, ctypes.c_void_p, DP, DP, DP, ctypes.c_long]
fn = ctypes.cast(m._c.rhs, ctypes.c_void_p)
work = ctypes.cast(m._c.rhs_work, ctypes.c_void_p)
out = np.empty(m.nx)
n, best = 50000, []
for _ in range(5):
    t0 = time.perf_counter()
    cl.tf_bench_loop(fn, work, x.ctypes.data_as(DP), p.ctypes.data_as(DP), out.ctypes.data_as(DP), n)
    best.append((time.perf_counter() - t0) / n * 1e6)
print(json.dumps({"simulate_s": t_sim, "rhs_us": sorted(best)[2], "steps": int(r.stats["steps"]),
                  "status": str(getattr(r.status, "value", r.status)),
                  "certificate": bool(r.certificate.passed), "x_final": r.x[-1].tolist()}))
"""


def probe(model: str, cloop: Path, cache: Path) -> dict:
    env = dict(os.environ, TRIPFINGER_CACHE=str(cache), OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", PROBE, model, str(cloop)], cwd=ROOT, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"the probe of {model} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hand", required=True, help="the hand file to derive")
    ap.add_argument("--against", default="three_finger", help="the shipped model it describes")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = tmp / "cache"
        cache.mkdir(mode=0o700)
        derived = tmp / "derived"
        print(f"deriving {args.hand} ...", flush=True)
        # derived with the cache the probes use: the trust record of the folder lives there
        subprocess.run([sys.executable, "-m", "tripfinger.commands.cli", "derive", "--hand",
                        args.hand, "--out", str(derived), "-q"], check=True, cwd=ROOT,
                       env=dict(os.environ, TRIPFINGER_CACHE=str(cache)))
        cloop = tmp / "cloop.so"
        subprocess.run([os.environ.get("CC", "gcc"), "-O2", "-fPIC", "-shared",
                        str(ROOT / "bench" / "cloop.c"), "-o", str(cloop)], check=True)
        sides = {"shipped": args.against, "derived": str(derived)}
        for model in sides.values():
            probe(model, cloop, cache)           # compile into the cache before timing
        runs: dict[str, list[dict]] = {"shipped": [], "derived": []}
        for _ in range(args.repeats):
            for side in ("shipped", "derived"):  # alternate: both see the same load
                runs[side].append(probe(sides[side], cloop, cache))
    a, b = runs["shipped"][0], runs["derived"][0]
    scale = max(max(abs(v) for v in a["x_final"]), 1e-300)
    diff = max(abs(u - v) for u, v in zip(a["x_final"], b["x_final"])) / scale
    if diff > AGREE or a["status"] != b["status"] or not b["certificate"]:
        print(f"different answers: status {a['status']} vs {b['status']}, certificate "
              f"{b['certificate']}, final state differs by {diff:.3g} (relative)")
        return 1
    print(f"same Table I answer: steps {a['steps']} and {b['steps']}, final state equal to "
          f"{diff:.2g} relative, certificate passed; load average {os.getloadavg()[0]:.2f}")
    print(f"| measure | {args.against} (shipped) | {args.hand} (derived) | derived / shipped |")
    print("|---|---|---|---|")
    for key, label in (("simulate_s", "Table I 5 s [s]"), ("rhs_us", "rhs, C loop [µs]")):
        old = statistics.median(r[key] for r in runs["shipped"])
        new = statistics.median(r[key] for r in runs["derived"])
        print(f"| {label} | {old:.4g} | {new:.4g} | {new / old:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
