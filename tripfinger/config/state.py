"""The state vector (layout from the manifest) and consistent initial states (docs/model.md §9)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from . import surface
from ..base.errors import InitialStateError
from ..compiled.model import Model
from .paramtypes import ParamValues, pack


def quat_from_R(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)


def R_from_quat(q: np.ndarray) -> np.ndarray:
    """R(q/|q|), the generated code's convention."""
    w, x, y, z = np.asarray(q, dtype=float)
    n2 = w * w + x * x + y * y + z * z
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]) / n2


def velocity_indices(model: Model) -> np.ndarray:
    """Indices of v = (q̇_j..., ẋ, w) inside the state vector."""
    idx: list[int] = []
    for f in model.fingers:
        s = model.state[f"{f}.qd"]
        idx += range(s.offset, s.offset + s.size)
    for k in ("object.xd", "object.w"):
        s = model.state[k]
        idx += range(s.offset, s.offset + s.size)
    return np.array(idx)


def mass_matrix(model: Model, kin: dict[str, np.ndarray], params: ParamValues) -> np.ndarray:
    """M = blockdiag(H_j, m I₃, I), from the generated kinematics."""
    blocks = [kin[f"H_{f}"] for f in model.fingers]
    blocks += [params.object.m * np.eye(3), np.array(params.object.I)]
    return block_diag(*blocks)


def project_velocity(M: np.ndarray, A: np.ndarray, v_req: np.ndarray) -> np.ndarray:
    """v0 = v_req − M⁻¹Aᵀ(A M⁻¹ Aᵀ)⁻¹ A v_req: the closest v with A v = 0 in M's metric."""
    MinvAt = np.linalg.solve(M, A.T)
    lam = np.linalg.solve(A @ MinvAt, A @ v_req)
    return v_req - MinvAt @ lam


@dataclass(frozen=True)
class InitialState:
    x: np.ndarray
    v_requested: np.ndarray
    v_achieved: np.ndarray
    constraint_residual_requested: float

    def report(self) -> str:
        if not np.any(self.v_requested):
            return "initial velocity zero (consistent)"
        return (f"initial velocity made consistent with the rolling constraints: |v| requested "
                f"{np.linalg.norm(self.v_requested):.4g}, achieved "
                f"{np.linalg.norm(self.v_achieved):.4g} (|A v_req| was "
                f"{self.constraint_residual_requested:.3g})")


def config_state(model: Model, params: ParamValues) -> np.ndarray:
    """A state vector with the configuration and N̂ of `params`, all velocities zero."""
    x = np.zeros(model.nx)
    for f in params.hand:
        x[model.state[f"{f.name}.q"].slice] = f.q0
        if model.adaptive:
            x[model.state[f"{f.name}.N_hat"].slice] = f.N_hat0
    x[model.state["object.x"].slice] = params.object.x0
    x[model.state["object.quat"].slice] = quat_from_R(np.array(params.object.R0))
    if surface.is_surface(model):   # σ_j: the closest points (docs/model.md §16)
        surface.solve_sigma(model, x, pack(params, model.manifest))
    return x


def check_validity(model: Model, x: np.ndarray, p: np.ndarray) -> None:
    """Raise InitialStateError naming the finger and quantity if g(x) > 0 fails."""
    g = np.asarray(model.function("validity")(x, p)).ravel()
    bad = [(check, val) for check, val in zip(model.checks, g)
           if not val > 0 and check["status"] != "transition"]   # mode guards: not validity
    if bad:
        msgs = [_explain(check, val) for check, val in bad]
        raise InitialStateError("initial state outside the model: " + "; ".join(msgs))


def _explain(check: dict, val: float) -> str:
    """One failed validity check (a manifest "validity" record) in words."""
    what = {"contact_lost": "contact lost (delta_r <= 0)",
            "penetration_limit": "penetration delta_r >= r"}.get(
        check["status"], f"contact centre off its face ({check['name']})")
    return f"{check['finger']}: {what}, by {abs(val) * 1e3:.4g} mm"


def initial_state(model: Model, params: ParamValues, p: np.ndarray | None = None
                  ) -> InitialState:
    """Table I-style initial state with the requested velocity made constraint-consistent
    (`p`: the parameter vector of params for model, when the caller has packed it)."""
    p = pack(params, model.manifest) if p is None else p
    x = config_state(model, params)
    check_validity(model, x, p)
    v_req = np.concatenate([np.asarray(f.qd0, float) for f in params.hand]
                           + [np.asarray(params.object.xd0), np.asarray(params.object.w0)])
    res = 0.0
    v0 = v_req
    if np.any(v_req):
        kin = model.kinematics(x, p)
        A = kin["A"]
        res = float(np.linalg.norm(A @ v_req))
        v0 = project_velocity(mass_matrix(model, kin, params), A, v_req)
    x[velocity_indices(model)] = v0
    return InitialState(x, v_req, v0, res)
