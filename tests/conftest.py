"""Shared fixtures. Numerics are strict: float64 throughout, RuntimeWarnings are errors."""
from __future__ import annotations

import numpy as np
import pytest

from tripfinger import model as tf_model
from tripfinger import params as tf_params
from tripfinger import state as tf_state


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
    from tripfinger.simulate import simulate
    return simulate(tf_params.table1(), t_end=10.0)


def random_params(rng: np.random.Generator, fingers: int = 3, spread: float = 0.2):
    """Table I with every scalar parameter scaled by a random factor in [1 − spread, 1 + spread].

    Geometry that fixes the initial contacts (roots, link lengths, face distances) is scaled
    less, so the random configurations below stay near a valid grasp.
    """
    base = tf_params.from_dict({"fingers": fingers})
    d = base.to_dict()
    def jiggle(v, s):
        return (np.asarray(v) * (1 + s * rng.uniform(-1, 1, np.shape(v)))).tolist()
    for f in base.hand:
        fd = d[f.name]
        for k in ("lg", "m", "k", "xi", "eta"):
            fd[k] = jiggle(fd[k], spread)
        for k in ("I1", "I2", "I3"):
            fd[k] = (np.asarray(fd[k]) * (1 + spread * rng.uniform(-1, 1))).tolist()
        fd["C"] = (np.diag(jiggle(np.diag(fd["C"]), spread))).tolist()
        if fingers == 3:
            fd["Gamma_N"] = (np.diag(jiggle(np.diag(fd["Gamma_N"]), spread))).tolist()
    d["object"]["m"] = jiggle(d["object"]["m"], spread)
    d["object"]["I"] = np.diag(jiggle(np.diag(d["object"]["I"]), 0.1)).tolist()
    d["control"]["f_d"] = jiggle(d["control"]["f_d"], spread)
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
        if model.triple:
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
