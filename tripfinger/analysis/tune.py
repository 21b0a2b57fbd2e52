"""Tuning: run-time parameters chosen to maximise the slowest decay rate.

Objective: σ(θ) = min over the non-zero modes of −Re λ(θ), at the equilibrium x*(θ) of the
closed loop (tripfinger.analysis.equilibrium) — the rate the ln|v| tail decays at
(docs/README-stability.md).

Gradient by eigenvalue sensitivity (no finite differences of σ): for a simple eigenvalue λ
of the full Jacobian J = ∂f/∂x at x* with right and left eigenvectors r, l,

    dλ/dθ_k = lᴴ (dJ/dθ_k) r / (lᴴ r),
    dJ/dθ_k = ∂²f/∂x∂p · dp/dθ_k + ∂²f/∂x² · dx*/dθ_k        (jacobians.djac)

where dx*/dθ_k, the shift of the equilibrium, solves the static equations' linearisation
K dc = −∂v̇/∂p · dp/dθ_k at v = 0 (minimum norm: the equilibrium manifold leaves the
component along it free, as Newton's step does). σ is a minimum over modes, so θ moves by
a trust-region step that maximises the linearised minimum over the slow modes (a small
linear programme) inside the user's bounds; a step is accepted when σ, re-linearised at
its own equilibrium (Newton from the previous one), grows.

With contact.model = "coulomb" σ is the stuck grasp's: at an equilibrium where every contact
sticks the Coulomb model's equations are the rolling model's (tripfinger/run/stick.py), so θ is
tuned on those, from the base run's last sample (refused unless every contact sticks there),
and the tuned configuration is simulated with Coulomb contacts like the base.

Settling-time model: after t₀ the slowest mode dominates |v|, so |v|(t) ≈ |v|(t₀)·e^{−σ(t−t₀)}
and |v| < thr at t_s ≈ t₀ + ln(|v|(t₀)/thr)/σ, with t₀ = min(2 s, half the base run's
settling time) and |v|(t₀) measured on the base run and assumed unchanged by θ (the early
transient is set by the initial state and the fast modes). The tuned configuration is then simulated and its settling time measured.
Its files and the `tripfinger tune` command: tripfinger/commands/tune_command.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sl
from scipy.optimize import linprog

from . import equilibrium as eqm
from ..base.errors import ConfigError
from .jacobians import derivatives
from .linearize import zero_tolerance
from ..compiled.model import Model, load
from ..config.params import Params, flatten, pack
from ..run.settling import THRESHOLD
from ..run import stick
from ..run.settling import settling_time as settled_from
from ..run.result import Result
from ..run.simulate import simulate
from .stability import linearise, slowest_index

SCALES = {"scale.C": "C", "scale.Gamma_N": "Gamma_N"}
T0 = 2.0              # s: the start of the slowest mode's tail on Table I (docs/README-stability.md)



# ---------------------------------------------------------------- the tuned parameters

def overrides(base: Params, theta: dict[str, float]) -> dict[str, Any]:
    """Dotted-key overrides for θ: scale.C / scale.Gamma_N multiply every finger's base
    matrix; any other key is a scalar of the configuration (e.g. control.f_d)."""
    out: dict[str, Any] = {}
    for key, v in theta.items():
        if key in SCALES:
            what = SCALES[key]
            for f in base.hand:
                if f.get(what) is None:
                    raise ConfigError(f"{key}: the model's controller has no {what} (the pair "
                                      "controller has no adaptive gain)")
                out[f"{f.name}.{what}"] = (np.asarray(getattr(f, what)) * v).tolist()
        else:
            out[key] = v
    return out


def check_names(base: Params, bounds: dict[str, tuple[float, float]]) -> None:
    flat = flatten(base.to_dict())
    for key, (lo, hi) in bounds.items():
        if key not in SCALES and not isinstance(flat.get(key), (int, float)):
            raise ConfigError(f"--param {key!r}: not a scalar run-time parameter; use "
                              f"scale.C, scale.Gamma_N or a scalar key such as control.f_d")
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError(f"--param {key}: bounds [{lo}, {hi}] must be finite with lo < hi")


def initial_theta(base: Params, names: list[str]) -> dict[str, float]:
    flat = flatten(base.to_dict())
    return {k: 1.0 if k in SCALES else float(flat[k]) for k in names}


def with_theta(base: Params, theta: dict[str, float]) -> Params:
    return base.with_values(**overrides(base, theta))


# ---------------------------------------------------------------- σ and its gradient

@dataclass(frozen=True)
class Point:
    theta: dict[str, float]
    params: Params
    p: np.ndarray
    x_eq: np.ndarray
    rate: float                    # σ: slowest decay rate [1/s]
    mode: complex                  # its eigenvalue
    gradient: dict[str, float]     # dσ/dθ (of the slowest mode)
    candidates: list[tuple[float, dict[str, float]]]  # (−Re λ, d(−Re λ)/dθ) of the slow modes


CANDIDATE_RANGE = 3.0  # modes with −Re λ ≤ 3σ may become the slowest within one step


def dp_dtheta(base: Params, theta: dict[str, float], manifest: dict) -> dict[str, np.ndarray]:
    """∂p/∂θ_k: the packed parameter vector is linear in each θ_k (a scale or the value
    itself), so a difference of two packings is exact up to rounding."""
    out = {}
    for k, v in theta.items():
        h = max(abs(v), 1.0)
        hi = pack(with_theta(base, {**theta, k: v + h}), manifest)
        lo = pack(with_theta(base, {**theta, k: v}), manifest)
        out[k] = (hi - lo) / h
    return out


def jacobian_change(model: Model, lin: Any, dp: np.ndarray) -> np.ndarray:
    """dJ/dθ = ∂²f/∂x∂p·dp + ∂²f/∂x²·dx*, with dx* the equilibrium's shift: the minimum-norm
    solution of K dc = −(∂v̇/∂p)·dp at v = 0."""
    d = derivatives(str(model.dir))
    tan = lin.tangent
    rows, cols = tan.blocks["velocity"], tan.static
    K = lin.J[rows][:, cols]
    dz = np.zeros(tan.nz)
    dz[cols] = np.linalg.lstsq(K, -(tan.P @ d.jvp_p(lin.x, lin.p, dp))[rows], rcond=None)[0]
    return d.djac(lin.x, lin.p, tan.T @ dz, dp)


def eigen_sensitivities(J: np.ndarray, lams: list[complex],
                        dJs: dict[str, np.ndarray]) -> list[dict[str, complex]]:
    """dλ/dθ_k = lᴴ (dJ/dθ_k) r / (lᴴ r) for each λ (a simple eigenvalue of the full J)."""
    w, L, R = sl.eig(J, left=True, right=True)
    out = []
    for lam in lams:
        i = int(np.argmin(np.abs(w - lam)))
        r, l = R[:, i], L[:, i]
        out.append({k: complex(l.conj() @ dJ @ r / (l.conj() @ r)) for k, dJ in dJs.items()})
    return out


def evaluate(base: Params, theta: dict[str, float], x_near: np.ndarray,
             with_gradient: bool = True) -> Point:
    """σ(θ) at the equilibrium near x_near, and the sensitivities of the slow modes."""
    params = with_theta(base, theta)
    model = load(params.model_name)   # the rolling model: with Coulomb contacts, the stuck grasp's
    p = pack(params, model.manifest)  # equations (tripfinger/run/stick.py)
    eq = eqm.find(model, derivatives(str(model.dir)), x_near, p)
    if not eq.converged:
        raise ConfigError(f"θ = {theta}: no equilibrium found near the settled state "
                          f"(residual {eq.residual:.3g})")
    lin = linearise(model, eq.x, p)
    lam = lin.modes.eigenvalues
    i = slowest_index(lin, zero_tolerance(lin.J))
    if i is None:
        raise ConfigError(f"θ = {theta}: no non-zero mode at the equilibrium")
    rate = float(-lam[i].real)
    slow = [complex(z) for z in lam if abs(z) >= zero_tolerance(lin.J) and z.imag >= 0
            and -z.real <= CANDIDATE_RANGE * rate]
    cands: list[tuple[float, dict[str, float]]] = []
    grad: dict[str, float] = {}
    if with_gradient:
        dJs = {k: jacobian_change(model, lin, dp)
               for k, dp in dp_dtheta(base, theta, model.manifest).items()}
        sens = eigen_sensitivities(derivatives(str(model.dir)).jac_x(eq.x, p), slow, dJs)
        cands = [(float(-z.real), {k: float(-v.real) for k, v in s.items()})
                 for z, s in zip(slow, sens)]
        grad = min(cands, key=lambda c: c[0])[1]
    return Point(dict(theta), params, p, eq.x, rate, complex(lam[i]), grad, cands)


def clip(theta: dict[str, float], bounds: dict[str, tuple[float, float]]) -> dict[str, float]:
    return {k: float(min(max(v, bounds[k][0]), bounds[k][1])) for k, v in theta.items()}


def lp_step(pt: Point, bounds: dict[str, tuple[float, float]], radius: float) -> dict[str, float]:
    """The step maximising min_i (σ_i + g_i·dθ) over the slow modes, |dθ_k| ≤ radius·width_k,
    inside the bounds (a linear programme in (dθ, t))."""
    names = list(bounds)
    n = len(names)
    A, b = [], []
    for rate_i, g in pt.candidates:   # t − g·dθ ≤ σ_i
        A.append([-g[k] for k in names] + [1.0])
        b.append(rate_i)
    box = []
    for k in names:
        lo, hi = bounds[k]
        w = radius * (hi - lo)
        box.append((max(lo - pt.theta[k], -w), min(hi - pt.theta[k], w)))
    res = linprog(c=[0.0] * n + [-1.0], A_ub=A, b_ub=b, bounds=box + [(None, None)])
    if not res.success:
        return dict(pt.theta)
    return clip({k: pt.theta[k] + float(res.x[j]) for j, k in enumerate(names)}, bounds)


def optimise(base: Params, bounds: dict[str, tuple[float, float]], x_settled: np.ndarray,
             theta0: dict[str, float] | None = None, iterations: int = 15) -> list[Point]:
    """Trust-region ascent of σ = min_i σ_i: each step solves the linearised max-min (LP)
    and is accepted when the re-linearised σ grows; the path of accepted points."""
    theta = clip(theta0 or initial_theta(base, list(bounds)), bounds)
    pt = evaluate(base, theta, x_settled)
    path = [pt]
    radius = 0.25   # of each parameter's bound width
    for _ in range(iterations):
        if radius < 1e-3:
            break
        trial = lp_step(pt, bounds, radius)
        if all(abs(trial[k] - pt.theta[k]) < 1e-12 for k in bounds):
            break
        try:
            new: Point | None = evaluate(base, trial, pt.x_eq)
        except ConfigError:
            new = None
        if new is not None and new.rate > pt.rate:
            pt = new
            path.append(pt)
            radius = min(radius * 1.5, 0.5)
        else:
            radius /= 2
    return path


# ---------------------------------------------------------------- settling: model and measurement

def run_settling_time(res: Result, threshold: float = THRESHOLD) -> float | None:
    """A run's settling time: settling.settling_time of its samples."""
    return settled_from(res.t, res.speed, threshold)


def predicted_settling(rate: float, t0: float, speed_t0: float,
                       threshold: float = THRESHOLD) -> float:
    """t_s ≈ t₀ + ln(|v|(t₀)/threshold)/σ."""
    return t0 + math.log(speed_t0 / threshold) / rate


@dataclass
class Tuning:
    names: list[str]
    bounds: dict[str, tuple[float, float]]
    path: list[Point]
    base_run: Result
    tuned_run: Result
    t0: float
    speed_t0: float

    @property
    def base(self) -> Point:
        return self.path[0]

    @property
    def tuned(self) -> Point:
        return self.path[-1]

    def summary(self) -> dict[str, Any]:
        pb = predicted_settling(self.base.rate, self.t0, self.speed_t0)
        pt = predicted_settling(self.tuned.rate, self.t0, self.speed_t0)
        mb, mt = run_settling_time(self.base_run), run_settling_time(self.tuned_run)
        out = {
            "parameters": self.names, "bounds": {k: list(v) for k, v in self.bounds.items()},
            "settling_model": "t_s = t0 + ln(|v|(t0)/threshold)/sigma; t0 = min(2 s, half the "
                              "base run's settling time) and |v|(t0) from the base run, sigma "
                              "the slowest decay rate at the equilibrium",
            "threshold": THRESHOLD, "t0": self.t0, "speed_t0": self.speed_t0,
            "base": {"theta": self.base.theta, "rate": self.base.rate,
                     "mode": [self.base.mode.real, self.base.mode.imag],
                     "predicted_settling": pb, "measured_settling": mb,
                     "status": self.base_run.status},
            "tuned": {"theta": self.tuned.theta, "rate": self.tuned.rate,
                      "mode": [self.tuned.mode.real, self.tuned.mode.imag],
                      "predicted_settling": pt, "measured_settling": mt,
                     "status": self.tuned_run.status},
            "path": [{"theta": q.theta, "rate": q.rate, "gradient": q.gradient}
                     for q in self.path],
            "predicted_factor": pb / pt,
            "measured_factor": (mb / mt) if mb is not None and mt else None,
        }
        if out["measured_factor"] is not None:
            out["factor_error"] = out["measured_factor"] / out["predicted_factor"] - 1
        return out


def tune(base: Params, bounds: dict[str, tuple[float, float]], t_settle: float = 30.0,
         iterations: int = 15) -> Tuning:
    """Tune θ within bounds from `base`; simulate base and tuned until t_settle."""
    check_names(base, bounds)
    if not (math.isfinite(t_settle) and t_settle > T0 + 1.0):
        raise ConfigError(f"--t-settle {t_settle!r}: must be a number > {T0 + 1:g} s (the "
                          f"settling model starts at t0 = {T0:g} s)")
    base_run = simulate(base, t_end=t_settle)
    if base_run.status != "success":
        raise ConfigError(f"base run: {base_run.status}: {base_run.message}")
    t0 = tail_start(base_run)
    k0 = int(np.searchsorted(base_run.t, t0 - 1e-9))
    x_settled = base_run.x[-1]
    if base.contact.coulomb:   # σ of the stuck grasp; the tuned run below is Coulomb's again
        x_settled = stick.rolling_view(base, base_run.model, x_settled, base_run.y[-1],
                                       base_run.t[-1], "tripfinger tune")[1]
    path = optimise(base, bounds, x_settled, iterations=iterations)
    tuned_run = simulate(path[-1].params, t_end=t_settle)
    return Tuning(list(bounds), bounds, path, base_run, tuned_run, t0,
                  float(base_run.speed[k0]))


def tail_start(base_run: Result) -> float:
    """t₀ of the settling model: T0 (2 s, where Table I's ln|v| becomes a straight line), or
    half the base run's settling time if it settles sooner (two fingers: 1.5 s)."""
    ts = run_settling_time(base_run)
    return T0 if ts is None else min(T0, ts / 2)
