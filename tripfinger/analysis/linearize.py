"""The closed loop linearised on its constraint-consistent tangent space, and its modes.

The state x = (q, x_o, quat, v, N̂, ∫dissipation) has directions the dynamics never leaves
or never feels (docs/model.md §4, §5, §7):

* velocities satisfy the rolling constraints A v = 0 (at v = 0 that subspace is invariant:
  the constraint is stabilised as d(Av)/dt = −α A v), so δv = N_A z_v with N_A an
  orthonormal basis of null(A); under Coulomb contact A has the rows of the sticking
  contacts only (run/modes.holding_rows: a separated contact's rows are released, its
  fingertip's relative velocity free);
* the quaternion's norm is not a degree of freedom (R = R(quat/|quat|)); its direction
  decays at −2α by the norm-restoring term; a rotation δθ (object frame) enters as
  δquat = ½ quat ⊗ (0, δθ);
* ∫dissipation is bookkeeping: no right-hand side depends on it (a structural zero
  eigenvalue with no dynamics), so it is dropped;
* a smooth object's contact coordinates σ are not free (docs/model.md §16): they sit on the
  closest-point conditions g(σ, c) = 0, a manifold that is invariant (ġ = −β g), so a
  configuration direction δc carries δσ = −G⁻¹ (∂g/∂c) δc and the direction off g = 0
  (eigenvalue −β) is dropped like the quaternion's norm. Holding σ instead would glue each
  contact to the object and add a stiffness the model does not have.

With the basis T (nx × nz) of those coordinates z and a left inverse P (P T = I), the
reduced Jacobian is J_r = P (∂f/∂x) T. On an invariant subspace (J T = T K) J_r = K for any
left inverse, so the choice of P does not bias the eigenvalues.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from ..compiled.model import Model
from ..config.state import velocity_indices
from ..run.modes import holding_rows

EPS = float(np.finfo(float).eps)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b, quaternions as (w, x, y, z)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


@dataclass(frozen=True)
class Tangent:
    """Coordinates z of the constraint-consistent tangent space at one state."""

    T: np.ndarray                  # nx × nz: δx = T z
    P: np.ndarray                  # nz × nx: z = P δx, P T = I
    blocks: dict[str, slice]       # z's blocks: "q", "object", "velocity", "N_hat"
    labels: list[str]              # one label per z coordinate

    @property
    def nz(self) -> int:
        return self.T.shape[1]

    @property
    def static(self) -> np.ndarray:
        """z indices of the configuration and the estimates (the unknowns at v = 0)."""
        idx = np.arange(self.nz)
        return np.concatenate([idx[self.blocks[b]] for b in ("q", "object", "N_hat")])


def sigma_indices(model: Model) -> np.ndarray:
    """State indices of the contact coordinates σ (empty for a model without them)."""
    idx = [np.arange(model.nx)[model.state[f"{f}.sigma"].slice] for f in model.fingers
           if f"{f}.sigma" in model.state]
    return np.concatenate(idx) if idx else np.zeros(0, dtype=int)


def configuration_indices(model: Model) -> np.ndarray:
    """State indices of the configuration: joint angles, object position, quaternion."""
    keys = [f"{f}.q" for f in model.fingers] + ["object.x", "object.quat"]
    return np.concatenate([np.arange(model.nx)[model.state[k].slice] for k in keys])


def sigma_slope(model: Model, jac_at_rest: np.ndarray) -> np.ndarray | None:
    """dσ/dx on g = 0 (nσ × nx, non-zero in the configuration columns only), from the state
    Jacobian at the same configuration with v = 0: there σ̇ = −β G⁻¹ g (ṗ is linear in v),
    so ∂σ̇/∂(c, σ) = −β G⁻¹ ∂g/∂(c, σ) where g = 0, and −(∂σ̇/∂σ)⁻¹ ∂σ̇/∂c = −G⁻¹ ∂g/∂c.
    None for a model without contact coordinates."""
    sig = sigma_indices(model)
    if sig.size == 0:
        return None
    conf = configuration_indices(model)
    S = np.zeros((sig.size, model.nx))
    S[:, conf] = -np.linalg.solve(jac_at_rest[np.ix_(sig, sig)], jac_at_rest[np.ix_(sig, conf)])
    return S


def tangent_at(model: Model, deriv, x: np.ndarray, p: np.ndarray,
               jac: np.ndarray | None = None) -> Tangent:
    """`tangent` at (x, p) with A from the model's kinematics and, for a smooth object, σ
    slaved to the configuration (`sigma_slope`; `deriv` a jacobians.Derivatives). `jac`:
    ∂f/∂x at (x, p) if the caller has it, reused when x is at rest (v = 0). A has the rows
    that hold at p (every row, or a Coulomb model's sticking contacts')."""
    A = model.kinematics(x, p)["A"][holding_rows(model, p)]
    if sigma_indices(model).size == 0:
        return tangent(model, x, A)
    iv = velocity_indices(model)
    if jac is None or np.any(x[iv]):
        rest = x.copy()
        rest[iv] = 0.0
        jac = deriv.jac_x(rest, p)
    return tangent(model, x, A, sigma_slope(model, jac))


def tangent(model: Model, x: np.ndarray, A: np.ndarray,
            dsigma: np.ndarray | None = None) -> Tangent:
    """The tangent basis at state x with rolling-constraint matrix A (from `kinematics`);
    `dsigma` (from `sigma_slope`) fills in the contact coordinates of every direction."""
    nx = model.nx
    cols: list[np.ndarray] = []
    rows: list[np.ndarray] = []
    labels: list[str] = []
    blocks: dict[str, slice] = {}

    def unit(i: int) -> np.ndarray:
        e = np.zeros(nx)
        e[i] = 1.0
        return e

    def add(block: str, col: np.ndarray, row: np.ndarray, label: str) -> None:
        start = blocks[block].start if block in blocks else len(cols)
        cols.append(col)
        rows.append(row)
        labels.append(label)
        blocks[block] = slice(start, len(cols))

    for f in model.fingers:
        s = model.state[f"{f}.q"]
        for k in range(s.size):
            add("q", unit(s.offset + k), unit(s.offset + k), f"{f}.q[{k}]")
    s = model.state["object.x"]
    for k in range(3):
        add("object", unit(s.offset + k), unit(s.offset + k), f"object.x[{k}]")
    sq = model.state["object.quat"].slice
    quat = x[sq] / np.linalg.norm(x[sq])
    conj = quat * np.array([1.0, -1.0, -1.0, -1.0])
    # δθ = 2 vec(quat* ⊗ δquat): the rows of that linear map
    to_theta = np.array([2 * quat_mul(conj, e) for e in np.eye(4)]).T[1:]
    for k in range(3):
        col, row = np.zeros(nx), np.zeros(nx)
        col[sq] = 0.5 * quat_mul(quat, np.eye(4)[k + 1])
        row[sq] = to_theta[k]
        add("object", col, row, f"object.theta[{k}]")
    iv = velocity_indices(model)
    # no row holds (every contact released): every velocity is free
    NA = sl.null_space(A) if A.shape[0] else np.eye(iv.size)
    for k in range(NA.shape[1]):
        col = np.zeros(nx)
        col[iv] = NA[:, k]
        add("velocity", col, col.copy(), f"v_null[{k}]")
    blocks.setdefault("N_hat", slice(len(cols), len(cols)))
    if model.adaptive:
        for f in model.fingers:
            s = model.state[f"{f}.N_hat"]
            for k in range(3):
                add("N_hat", unit(s.offset + k), unit(s.offset + k), f"{f}.N_hat[{k}]")
    T = np.array(cols).T
    if dsigma is not None:
        T[sigma_indices(model)] = dsigma @ T
    return Tangent(T, np.array(rows), blocks, labels)


@dataclass(frozen=True)
class Modes:
    """Eigen-decomposition of a reduced Jacobian, sorted by |λ| ascending."""

    eigenvalues: np.ndarray        # complex, s⁻¹
    right: np.ndarray              # nz × nz, columns r_i (J r = λ r)
    left: np.ndarray               # nz × nz, columns l_i (lᴴ J = λ lᴴ), l_iᴴ r_i = 1
    participation: np.ndarray      # nz × nz: |l_ki r_ki| / Σ_k |l_ki r_ki| (unit-free)


def modes(J: np.ndarray) -> Modes:
    """Eigenvalues, right and left eigenvectors (biorthonormal) and participation factors."""
    lam, L, R = sl.eig(J, left=True, right=True)
    order = np.argsort(np.abs(lam), kind="stable")
    lam, L, R = lam[order], L[:, order], R[:, order]
    scale = np.einsum("ki,ki->i", L.conj(), R)
    L = L / scale.conj()
    part = np.abs(L.conj() * R)
    part = part / part.sum(axis=0)
    return Modes(lam, R, L, part)


def zero_tolerance(J: np.ndarray) -> float:
    """|λ| below which an eigenvalue counts as zero: √eps · ρ(J).

    A zero eigenvalue whose Jordan block has size 2 (a nonholonomic drift direction or a
    position with its velocity) moves by ~√(eps·‖J‖²) under rounding of a matrix of norm
    ‖J‖, i.e. by √eps times the Jacobian's scale; a simple one by eps·‖J‖, far less.
    """
    return float(np.sqrt(EPS) * np.abs(np.linalg.eigvals(J)).max())


def block_shares(tan: Tangent, part: np.ndarray) -> dict[str, float]:
    """One mode's participation summed per block of z."""
    return {name: float(part[s].sum()) for name, s in tan.blocks.items() if s.stop > s.start}
