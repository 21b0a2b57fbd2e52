"""`make bench-versus REV=<commit>`: this checkout's speed against another commit's, side by side.

The machines are shared and noisy, so a figure from another day is no baseline. This runs
the same two measurements on both checkouts, alternating old and new in separate processes
(each with its own compile cache, compiled before timing), and reports medians and their
ratio:

- Table I for 5 s at the default tolerances (`simulate(table1(), t_end=5)`, wall time of the
  call, certificate included);
- the compiled right-hand side called from Python (`model.c_rhs(x, p)`, µs per call) at
  Table I's initial state.

Both checkouts must give the same Table I answer (final state to 1e-12 relative, the same
step count) or the comparison is refused: speed is never bought with a different answer.

    .venv/bin/python bench/versus.py --rev 9dc4346 --repeats 5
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
import json, sys, time
import numpy as np
try:                                         # a release before the layers (tried first:
    from tripfinger import model as tm, params as tp   # an editable install would serve the
    from tripfinger.simulate import simulate           # layered modules to an old checkout)
except ImportError:                          # the layered runtime
    from tripfinger.compiled import model as tm
    from tripfinger.config import params as tp
    from tripfinger.run.simulate import simulate
P = tp.table1()
m = tm.load("three_finger")
simulate(P, t_end=0.05)                      # warm: compile, page in
t0 = time.perf_counter()
r = simulate(P, t_end=5.0)
t_sim = time.perf_counter() - t0
p = tp.pack(P, m.manifest)
x = r.x[0].copy()
n = 20000
t0 = time.perf_counter()
for _ in range(n):
    m.c_rhs(x, p)
t_rhs = (time.perf_counter() - t0) / n
print(json.dumps({"module": tm.__file__, "simulate_s": t_sim, "rhs_us": t_rhs * 1e6, "steps": int(r.stats["steps"]),
                  "status": str(getattr(r.status, "value", r.status)),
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


def probe(src: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), TRIPFINGER_CACHE=str(cache),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=src, env=env, check=True,
                         capture_output=True, text=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # an editable install can serve a submodule the checkout lacks from another tree: refuse
    if not Path(got["module"]).resolve().is_relative_to(src.resolve()):
        raise SystemExit(f"the probe in {src} ran {got['module']}, not that checkout's code")
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", required=True, help="the commit to compare against")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sides = {"old": (checkout(args.rev, tmp / "old"), tmp / "cache-old"),
                 "new": (ROOT, tmp / "cache-new")}
        for src, cache in sides.values():
            cache.mkdir(mode=0o700)
            probe(src, cache)                    # compile into the cache before timing
        runs: dict[str, list[dict]] = {"old": [], "new": []}
        for _ in range(args.repeats):
            for side in ("old", "new"):          # alternate: both see the same load
                runs[side].append(probe(*sides[side]))
    a, b = runs["old"][0], runs["new"][0]
    scale = max(max(abs(v) for v in a["x_final"]), 1e-300)
    diff = max(abs(u - v) for u, v in zip(a["x_final"], b["x_final"])) / scale
    if a["steps"] != b["steps"] or diff > 1e-12 or a["status"] != b["status"]:
        print(f"different answers: steps {a['steps']} vs {b['steps']}, status {a['status']} vs "
              f"{b['status']}, final state differs by {diff:.3g} (relative)")
        return 1
    print(f"same Table I answer: {a['steps']} steps, final state equal to {diff:.2g} relative")
    print(f"| measure | {args.rev} | this checkout | new / old |")
    print("|---|---|---|---|")
    for key, label in (("simulate_s", "Table I 5 s [s]"), ("rhs_us", "c_rhs from Python [µs]")):
        old = statistics.median(r[key] for r in runs["old"])
        new = statistics.median(r[key] for r in runs["new"])
        print(f"| {label} | {old:.4g} | {new:.4g} | {new / old:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
