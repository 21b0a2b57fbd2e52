"""Shared fixtures. Numerics are strict: float64 throughout, RuntimeWarnings are errors."""
from __future__ import annotations

import math
import os

# The tests that derive in this process (test_backends, test_pinocchio, …) share derive/'s
# unbounded SymPy cache (derive/__init__.py); set before any test module imports SymPy.
os.environ.setdefault("SYMPY_CACHE_SIZE", "none")

import numpy as np
import pytest

from tripfinger.compiled import model as tf_model
from tripfinger.config import params as tf_params
from tripfinger.config import state as tf_state


@pytest.fixture(scope="session")
def model3():
    return tf_model.load("three_finger")


@pytest.fixture(scope="session")
def model2():
    return tf_model.load("two_finger")


@pytest.fixture(scope="session")
def table1():
    return tf_params.table1()


@pytest.fixture(scope="session")
def table1_run():
    """Table I for 10 s at the default tolerances (the reference run of several tests)."""
    from tripfinger.run.simulate import simulate
    return simulate(tf_params.table1(), t_end=10.0)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation (QR of a Gaussian matrix, signs fixed)."""
    Q, Rr = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(Rr))
    return Q if np.linalg.det(Q) > 0 else -Q


def random_inertia(rng: np.random.Generator, I: np.ndarray, spread: float) -> list:
    """A full, non-axisymmetric inertia near I's principal moments, in random axes.

    Built from a second-moment matrix S (I = tr(S)·1 − S), so it is a rigid body's inertia
    (positive definite, triangle inequality) whatever the random factors."""
    a, b, c = np.diag(np.asarray(I, float))
    s = np.array([b + c - a, a + c - b, a + b - c]) / 2 * (1 + spread * rng.uniform(-1, 1, 3))
    Q = random_rotation(rng)
    principal = np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    M = Q @ np.diag(principal) @ Q.T
    return ((M + M.T) / 2).tolist()


def random_spd(rng: np.random.Generator, diag: np.ndarray, spread: float) -> list:
    """A full SPD matrix with eigenvalues near `diag` in random (orthonormal) directions."""
    n = len(diag)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    M = Q @ np.diag(np.asarray(diag) * (1 + spread * rng.uniform(-1, 1, n))) @ Q.T
    return ((M + M.T) / 2).tolist()


def random_params(rng: np.random.Generator, fingers: int = 3, spread: float = 0.2):
    """Table I with every symmetry broken: each scalar scaled by its own random factor in
    [1 − spread, 1 + spread], and every link inertia, the object's inertia, C_j and Γ_Nj
    replaced by full (non-diagonal, non-axisymmetric) SPD matrices in random axes.

    Geometry that fixes the initial contacts (link lengths, radii) is scaled by at most 2 %
    and roots and face distances are left alone, so the random configurations below stay
    near a grasp; the fingers still differ from each other in every parameter.
    """
    base = tf_params.from_dict({"fingers": fingers})
    d = base.to_dict()
    def jiggle(v, s):
        return (np.asarray(v) * (1 + s * rng.uniform(-1, 1, np.shape(v)))).tolist()
    for f in base.hand:
        fd = d[f.name]
        for k in ("lg", "m", "k", "xi", "eta"):
            fd[k] = jiggle(fd[k], spread)
        fd["l"] = jiggle(fd["l"], 0.02)
        fd["r"] = jiggle(fd["r"], 0.02)
        for k in ("I1", "I2", "I3"):
            fd[k] = random_inertia(rng, np.asarray(fd[k]), spread)
        fd["C"] = random_spd(rng, np.diag(fd["C"]), spread)
        if fingers == 3:
            fd["Gamma_N"] = random_spd(rng, np.diag(fd["Gamma_N"]), spread)
    d["object"]["m"] = jiggle(d["object"]["m"], spread)
    d["object"]["I"] = random_inertia(rng, np.asarray(d["object"]["I"]), 0.1)
    d["control"]["f_d"] = jiggle(d["control"]["f_d"], spread)
    d["model"]["alpha"] = jiggle(d["model"]["alpha"], spread)
    d["model"]["gravity"] = rng.uniform(-10, 10, 3).tolist()
    return tf_params.from_dict(d)


def random_state(model, params, rng: np.random.Generator, consistent: bool = True,
                 q_spread: float = 0.05):
    """A random state near the grasp of `params`: perturbed joints, object pose, N̂ and
    random velocities, projected onto A v = 0 (docs/model.md §9) when `consistent`."""
    p = tf_params.pack(params, model.manifest)
    x = tf_state.config_state(model, params)
    for f in params.hand:
        x[model.state[f"{f.name}.q"].slice] += rng.uniform(-q_spread, q_spread, len(f.q0))
        if model.adaptive:
            x[model.state[f"{f.name}.N_hat"].slice] = rng.normal(0, 1e-2, 3)
    x[model.state["object.x"].slice] += rng.uniform(-1e-3, 1e-3, 3)
    qt = x[model.state["object.quat"].slice] + rng.normal(0, 0.02, 4)
    x[model.state["object.quat"].slice] = qt / np.linalg.norm(qt)
    x[model.state["dissipated"].slice] = rng.uniform(0, 1e-2)
    iv = tf_state.velocity_indices(model)
    v = rng.normal(0, 0.5, len(iv))
    if consistent:
        kin = model.kinematics(x, p)
        v = tf_state.project_velocity(tf_state.mass_matrix(model, kin, params), kin["A"], v)
    x[iv] = v
    return x, p


FACE_DISTANCE = {"index": "object.D_i", "middle": "object.W_m", "thumb": "object.W_t"}


def valid_state(model, params, rng: np.random.Generator, q_spread: float = 0.05):
    """A random consistent state where the model holds, 0 < Δr_j < r_j for every finger:
    random_state's configuration, with each finger's face distance moved so that its
    penetration is a random 10–90 % of r_j; velocities projected onto A v = 0 under those
    parameters. Returns (params, x, p)."""
    x, p = random_state(model, params, rng, consistent=False, q_spread=q_spread)
    y = model.outputs_of(x, p)
    moved = {}
    for f in params.hand:
        dr = float(y[model.outputs[f"delta_r_{f.name}"].offset])
        key = FACE_DISTANCE[f.name]
        current = params.object.block(key.split(".")[1])
        moved[key] = current + rng.uniform(0.1, 0.9) * f.r - dr
    params = params.with_values(**moved)
    p = tf_params.pack(params, model.manifest)
    iv = tf_state.velocity_indices(model)
    kin = model.kinematics(x, p)
    x[iv] = tf_state.project_velocity(tf_state.mass_matrix(model, kin, params), kin["A"], x[iv])
    return params, x, p


def static_finger_closure(res) -> dict[str, float]:
    """docs/model.md §8's static finger equations at a run's last sample, written here from
    the kinematics and the ΔD∞ outputs: per finger, the largest entry of
    −J_0ᵀ n Δf + (rows_q)ᵀ Δλ + r Q ΔN relative to the largest of its terms J_0ᵀ n f and
    (rows_q)ᵀ λ (n the outward normal of the finger's face, rows_q its two rolling rows)."""
    model, params = res.model, res.params
    x, y = res.x[-1], res.y[-1]
    kin = model.kinematics(x, tf_params.pack(params, model.manifest))
    R = tf_state.R_from_quat(x[model.state["object.quat"].slice])
    g = lambda n: y[model.outputs[n].slice]  # noqa: E731
    out, col = {}, 0
    for j, f in enumerate(model.fingers):
        fc, n = model.faces[f], model.dof[f]
        n_out = fc["sign"] * R[:, "XYZ".index(fc["normal"])]
        rows = kin["A"][2 * j:2 * j + 2, col:col + n]
        dl = np.array([g(f"Delta_lambda_{a}_{f}")[0] for a in fc["tangents"]])
        lam = np.array([g(f"lambda_{a}_{f}")[0] for a in fc["tangents"]])
        residual = (-kin[f"J0_{f}"].T @ n_out * g(f"Delta_f_{f}")[0] + rows.T @ dl
                    + params.finger(f).r * g("Q")[0] * g(f"Delta_N_{f}"))
        largest = max(np.abs(kin[f"J0_{f}"].T @ n_out * g(f"f_{f}")[0]).max(),
                      np.abs(rows.T @ lam).max())
        out[f] = float(np.abs(residual).max() / largest)
        col += n
    return out


def same_sample(got: float | None, want: float | None, dt: float) -> bool:
    """Two sample times of the output grid (or None, "never") from runs on different machines:
    a threshold crossing moves to the neighbouring sample when it lies within the runs' state
    difference (~rtol) of a grid point, so one sample either way."""
    if got is None or want is None:
        return got is None and want is None
    return abs(got - want) <= dt * (1 + 1e-9)


def same_decade(got: float, want: float) -> bool:
    """A rounding-level number (a residual, a difference of two computations equal up to
    rounding) from another machine or build: its digits depend on each operation's rounding
    (FMA contraction, operation order), only its order of magnitude reproduces, so within a
    factor 10 either way (both positive; both exactly 0 also agree)."""
    if got == 0 or want == 0:
        return got == want
    return got > 0 and want > 0 and abs(math.log10(got / want)) <= 1
