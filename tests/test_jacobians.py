"""Run-time derivatives from the serialized rhs against finite differences of the compiled C."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from conftest import random_params, random_state
from tripfinger.analysis import jacobians
from tripfinger.compiled import model, trust
from tripfinger.base.errors import ConfigError

# Central differences with step h_k = 1e-7·max(|z_k|, 1e-2): the truncation error is
# ~h²·|f'''| ≈ 1e-14 relative, the rounding error ~eps·max|f|/h_k. An entry passes when
# |exact − fd| ≤ REL_TOL·(its column's scale) + 100·eps·max|f|/h_k: 1e-4 leaves a wide margin
# for columns whose entries are far below the column maximum, and a wrong entry (a sign, a
# missing term) is O(1) relative.
REL_TOL = 1e-4
EPS = np.finfo(float).eps


def _steps(z: np.ndarray) -> np.ndarray:
    return 1e-7 * np.maximum(np.abs(z), 1e-2)


def _fd_columns(fun, z: np.ndarray, idx) -> np.ndarray:
    h = _steps(z)
    cols = []
    for k in idx:
        e = np.zeros_like(z)
        e[k] = h[k]
        cols.append((fun(z + e) - fun(z - e)) / (2 * h[k]))
    return np.stack(cols, axis=-1)


def _within(exact: np.ndarray, fd: np.ndarray, f_scale: float, h: np.ndarray) -> bool:
    allowed = REL_TOL * np.abs(exact).max(axis=0) + 100 * EPS * f_scale / h
    return bool((np.abs(exact - fd) <= allowed).all())


@pytest.fixture(scope="module")
def point(model3):
    rng = np.random.default_rng(7)
    prm = random_params(rng)
    return random_state(model3, prm, rng)


def test_state_jacobian_matches_finite_differences(model3, point):
    x, p = point
    J = jacobians.derivatives("three_finger").jac_x(x, p)
    fd = _fd_columns(lambda z: model3.c_rhs(z, p), x, range(len(x)))
    assert J.shape == (model3.nx, model3.nx)
    assert _within(J, fd, np.abs(model3.c_rhs(x, p)).max(), _steps(x))


def test_parameter_jacobian_matches_finite_differences(model3, point):
    x, p = point
    Jp = jacobians.derivatives("three_finger").jac_p(x, p)
    fd = _fd_columns(lambda z: model3.c_rhs(x, z), p, range(len(p)))
    assert Jp.shape == (model3.nx, model3.np)
    assert (np.abs(Jp).max(axis=0) > 1e-10).sum() > 100  # f depends on most parameters
    assert _within(Jp, fd, np.abs(model3.c_rhs(x, p)).max(), _steps(p))


def test_second_derivative_matches_differences_of_the_jacobian(model3, point):
    x, p = point
    d = jacobians.derivatives("three_finger")
    rng = np.random.default_rng(3)
    dx = rng.normal(0, 1, len(x)) * np.maximum(np.abs(x), 1e-2)
    dp = rng.normal(0, 1, len(p)) * np.maximum(np.abs(p), 1e-2)
    h = 1e-7  # the analysis above, on ∂f/∂x along a direction scaled like (x, p)
    fd = (d.jac_x(x + h * dx, p + h * dp) - d.jac_x(x - h * dx, p - h * dp)) / (2 * h)
    dJ = d.djac(x, p, dx, dp)
    assert np.abs(dJ).max() > 0
    assert _within(dJ.ravel()[:, None], fd.ravel()[:, None], np.abs(d.jac_x(x, p)).max(),
                   np.array([h]))


def test_compiled_derivative_equals_the_interpreted_one(model2, tmp_path, monkeypatch):
    monkeypatch.setenv("TRIPFINGER_CACHE", str(tmp_path))
    rng = np.random.default_rng(5)
    x, p = random_state(model2, random_params(rng, fingers=2), rng)
    compiled = jacobians.Derivatives("two_finger", compiled=True)
    Jc = compiled.jac_x(x, p)
    assert list(tmp_path.glob("two_finger_jac_x-*.so"))  # built into the cache given
    J = jacobians.derivatives("two_finger").jac_x(x, p)
    # same operations, C vs CasADi's virtual machine: equal up to rounding order
    assert np.abs(Jc - J).max() <= 1e-12 * np.abs(J).max()


def test_unknown_derivative_and_tampered_file(tmp_path):
    with pytest.raises(ValueError, match="unknown derivative"):
        jacobians.symbolic("two_finger", "hessian_of_nothing")
    # a model folder (trusted as it is) whose rhs.casadi no longer matches its manifest
    gen = tmp_path / "two_finger"
    shutil.copytree(model.generated_dir() / "two_finger", gen)
    (gen / jacobians.SERIALIZED).write_text((gen / jacobians.SERIALIZED).read_text()[:-10])
    trust.record(gen, "trusted")
    with pytest.raises(ConfigError, match="rhs.casadi does not match the manifest"):
        jacobians.rhs_function(str(gen))
