"""Where the right-hand side's time goes: each term of the KKT system timed alone in C.

    .venv/bin/python bench/rhs_breakdown.py

Builds the three-finger terms the way derive/codegen.py does (derive.codegen.Generated),
makes one CasADi function per piece (blocks of M and A; F and its parts — bias (Coriolis)
forces, contact damping, potential forces, control torques; Ȧv; all terms; the full rhs with
its Schur-complement solve), generates C for them into a temp dir, compiles with
tripfinger.compiled.model's CFLAGS and times each in a C loop (bench/cloop.c) at Table I's initial
state. Build-time only (needs SymPy); not part of `make bench` (it takes ~40 s).
"""
from __future__ import annotations

import ctypes
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import casadi as ca  # noqa: E402

import tripfinger.compiled.model as tmodel  # noqa: E402
from tripfinger.config.params import pack, table1  # noqa: E402
from tripfinger.config.state import initial_state  # noqa: E402

DP = ctypes.POINTER(ctypes.c_double)


def pieces(g, m) -> dict[str, ca.SX]:
    """Named pieces of the right-hand side, as SX over (x, p)."""
    U = m.F + m.bias + m.potential_force + m.damping   # the control torques (F = U − …)
    return {
        "M blocks + A": ca.vertcat(*[ca.vec(H) for H in g.H], ca.vec(g.A)),
        "F: bias (Coriolis) forces": g.cv(m.bias),
        "F: contact damping (ξ, η)": g.cv(m.damping),
        "F: potential forces": g.cv(m.potential_force),
        "F: control torques": g.cv(U),
        "F (all of it)": g.F,
        "Ȧv": g.Adot_v,
        "all terms (M, A, F, Ȧv)": ca.vertcat(*[ca.vec(H) for H in g.H], ca.vec(g.A), g.F,
                                               g.Adot_v),
        "rhs (terms + Schur solve + (33) + ∫dissipation)": g.xdot,
    }


def main() -> int:
    sys.setrecursionlimit(100000)
    from derive.codegen import Generated
    from derive.equations import build
    from derive.hand import THREE_FINGERS

    t0 = time.perf_counter()
    m = build(THREE_FINGERS)
    g = Generated(m)
    fns = [(label, ca.Function(f"piece{k}", [g.xs, g.ps], [e], ["x", "p"], ["y"],
                               {"cse": True}))
           for k, (label, e) in enumerate(pieces(g, m).items())]
    print(f"derived in {time.perf_counter() - t0:.1f} s", flush=True)
    model = tmodel.load("three_finger")
    P = table1()
    p = pack(P, model.manifest)
    x = initial_state(model, P).x
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("pieces.c")
        for _, f in fns:
            cg.add(f)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            cg.generate()
        finally:
            os.chdir(cwd)
        so = Path(tmp) / "pieces.so"
        cc = tmodel.compiler()
        subprocess.run([cc, *tmodel.CFLAGS, str(Path(tmp) / "pieces.c"), "-o", str(so), "-lm"],
                       check=True)
        loop_so = Path(tmp) / "cloop.so"
        subprocess.run([cc, "-O2", "-fPIC", "-shared", str(ROOT / "bench" / "cloop.c"), "-o",
                        str(loop_so)], check=True)
        lib = ctypes.CDLL(str(so))
        cl = ctypes.CDLL(str(loop_so))
        cl.tf_bench_loop.restype = ctypes.c_double
        cl.tf_bench_loop.argtypes = [ctypes.c_void_p, ctypes.c_void_p, DP, DP, DP, ctypes.c_long]
        out = np.empty(4096)
        n = 20000
        print(f"\n| piece | SX instructions | µs per call (C loop, median of 7 × {n:,}) |")
        print("|---|---|---|")
        for k, (label, f) in enumerate(fns):
            fn = ctypes.cast(getattr(lib, f"piece{k}"), ctypes.c_void_p)
            work = ctypes.cast(getattr(lib, f"piece{k}_work"), ctypes.c_void_p)
            ts = []
            for _ in range(7):
                t1 = time.perf_counter()
                cl.tf_bench_loop(fn, work, x.ctypes.data_as(DP), p.ctypes.data_as(DP),
                                 out.ctypes.data_as(DP), n)
                ts.append((time.perf_counter() - t1) / n * 1e6)
            print(f"| {label} | {f.n_instructions():,} | {statistics.median(ts):.2f} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
