"""The stability docs' measurements through the Python API: `.venv/bin/python examples/stability_checks.py`
(`make docs` takes docs/README-stability.md's numbers from these functions and the CLI:
docsgen/sources/stability.py); `--timings` measures the derivatives' cost instead.

Table I (three fingers): the spectrum at 10 s against the ln|v| fit over 2–6 s, the creep,
the fast modes against the explicit step, the ΔD∞ components against the equilibrium
manifold. Two fingers and the end of a spin run: the rotation about the opposition axis.
"""
from __future__ import annotations

import numpy as np

from tripfinger.analysis import equilibrium as eqm
from tripfinger.config import params
from tripfinger.analysis import stability
from tripfinger.analysis.jacobians import derivatives
from tripfinger.run.simulate import simulate
from tripfinger.studies.spin import base_params, opposition_axis, run_spin, settled_state

DOP853_BOUND = 6.19   # |hλ| on the ray Re/Im ≈ −0.045 (docs/README-bench.md)


def fit_rate(t: np.ndarray, speed: np.ndarray, t0: float = 2.0, t1: float = 6.0) -> float:
    m = (t >= t0) & (t <= t1)
    return float(-np.polyfit(t[m], np.log(speed[m]), 1)[0])


def delta_d_along_manifold(model, x_eq: np.ndarray, p: np.ndarray) -> dict[str, list[float]]:
    """Each ΔD∞ output at the equilibrium, and its largest rate of change along a unit
    direction of the equilibrium manifold (central differences, step 1e-6 in tangent
    coordinates: truncation ~1e-12, rounding ~1e-10 relative)."""
    import scipy.linalg as sl
    lin = stability.linearise(model, x_eq, p)
    tan = lin.tangent
    K = lin.J[tan.blocks["velocity"]][:, tan.static]
    N = sl.null_space(K, rcond=np.sqrt(np.finfo(float).eps))
    y0 = model.outputs_of(x_eq, p)
    h = 1e-6
    grads = []
    for k in range(N.shape[1]):
        dz = np.zeros(tan.nz)
        dz[tan.static] = N[:, k] * h
        yp = model.outputs_of(eqm.retract(model, x_eq, tan, dz), p)
        ym = model.outputs_of(eqm.retract(model, x_eq, tan, -dz), p)
        grads.append((yp - ym) / (2 * h))
    G = np.abs(np.array(grads)).max(axis=0)
    out = {}
    for name, s in model.outputs.items():
        if name.startswith("Delta_"):
            out[name] = [float(np.abs(y0[s.slice]).max()), float(G[s.slice].max())]
    return out


def table1() -> None:
    P = params.table1()
    r = simulate(P, t_end=10.0)
    m = r.model
    p = params.pack(P, m.manifest)
    d = stability.analyse(m, r.x[-1], p)
    fit = fit_rate(r.t, r.speed)
    print(f"Table I at 10 s: slowest decay {d['slowest_decay_rate']:.5g} 1/s, ln|v| fit 2–6 s "
          f"{fit:.5g} 1/s ({(d['slowest_decay_rate'] / fit - 1) * 100:+.2f} %)")
    print(f"  n_zero {d['n_zero']} (tol {d['zero_tolerance']:.3g}), predicted "
          f"{d['n_zero_predicted']}: " + ", ".join(f"{k} {v['value']}" for k, v in
                                                 d["n_zero_predicted_terms"].items()))
    e = d["equilibrium"]
    print(f"  equilibrium: residual {e['residual_max_vdot']:.3g} after {e['iterations']} "
          f"Newton steps; distance {e['distance']}")
    print(f"  creep at 10 s: {d['creep']}")
    for T in (12.0, 20.0, 25.0):
        rr = simulate(P, t_end=T)
        print(f"  |v|({T:g} s) = {rr.speed[-1]:.5g}, dissipation {rr.output('dissipation')[-1]:.3g} W")
    f = d["fastest_mode"]
    lam = complex(f["re"], f["im"])
    print(f"  fastest mode {lam:.5g} (Re/Im {f['re'] / f['im']:.3g}): DOP853 step bound "
          f"{DOP853_BOUND / abs(lam):.3g} s; mean accepted step over 10 s "
          f"{10.0 / r.stats['steps']:.3g} s ({r.stats['steps']} steps)")
    eq = eqm.find(m, derivatives(m.name), r.x[-1], p)
    print("  ΔD∞ at the equilibrium [value, max rate along the manifold]:")
    for k, v in delta_d_along_manifold(m, eq.x, p).items():
        print(f"    {k}: {v[0]:.3g}, {v[1]:.3g}")


def opposition_rows() -> list[dict]:
    """Two and three fingers, settled (10 s) and at the end of a 2 rad/s spin (5 s): the zero
    count, and the rotation about the opposition axis at the nearby Newton equilibrium."""
    from tripfinger.compiled.model import load
    rows = []
    for fingers in (2, 3):
        P = base_params(fingers)
        x = settled_state(P)
        m = load(P.model_name)
        p = params.pack(P, m.manifest)
        spin = run_spin(P, x, 2.0).result
        for label, state, speed in (("settled", x, None), ("spin", spin.x[-1], spin.speed[-1])):
            d = stability.analyse(m, state, p)
            eq = eqm.find(m, derivatives(m.name), state, p)
            lin = stability.linearise(m, eq.x, p)
            n = opposition_axis(m.kinematics(eq.x, p))
            rot = stability.rotation_about(lin, n)
            rows.append({"fingers": fingers, "state": label, "analysis": d,
                         "n_zero": d["n_zero"], "n_zero_predicted": d["n_zero_predicted"],
                         "slowest_decay_rate": d["slowest_decay_rate"],
                         "speed": None if speed is None else float(speed), **rot})
    return rows


def opposition() -> None:
    for r in opposition_rows():
        print(f"{r['fingers']} fingers, {r['state']}: n_zero {r['n_zero']}, predicted "
              f"{r['n_zero_predicted']}, slowest decay {r['slowest_decay_rate']:.4g} 1/s; "
              f"rotation about the opposition axis: static residual "
              f"{r['static_residual']:.3g}, angle to the manifold "
              f"{r['angle_to_manifold']:.3g} rad")


def timings() -> None:
    """The derivatives' cost (a tool measurement, this machine): forming each function on
    first use, evaluating jac_x and djac, and building jac_x as C in a fresh cache."""
    import os
    import tempfile
    import time
    from tripfinger.compiled.model import load
    m = load("three_finger")
    P = params.table1()
    p = params.pack(P, m.manifest)
    x = simulate(P, t_end=0.5).x[-1]
    d = derivatives("three_finger")
    args = {"jac_x": (x, p), "jac_p": (x, p), "jvp_p": (x, p, p),
            "djac": (x, p, np.ones_like(x), p)}
    for kind, a in args.items():
        t0 = time.perf_counter()
        getattr(d, kind)(*a)
        formed = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(20):
            getattr(d, kind)(*a)
        print(f"  {kind}: {formed:.2g} s to form, {(time.perf_counter() - t0) / 20 * 1e3:.2g} ms "
              "per evaluation")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["TRIPFINGER_CACHE"] = cache
        t0 = time.perf_counter()
        derivatives("three_finger", compiled=True).jac_x(x, p)
        print(f"  jac_x compiled in a fresh cache: {time.perf_counter() - t0:.2g} s")


if __name__ == "__main__":
    import sys
    if "--timings" in sys.argv:
        timings()
    else:
        table1()
        opposition()
