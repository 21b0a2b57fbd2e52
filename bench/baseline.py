"""The baseline a careful NumPy user would write first.

The same SymPy expressions as the generated model (derive.equations.build of the three-finger
hand), lambdified once with ``cse=True`` into ONE function that returns every term of the
KKT system of docs/model.md §5 as a flat list; the 25 × 25 system

    [[M, Aᵀ], [A, 0]] [v̇; λ] = [F; −Ȧv − α A v]

solved with numpy.linalg.solve into preallocated arrays; integrated by
scipy.integrate.solve_ivp(method="DOP853"). Ȧv is the SymPy time derivative of A·v along the
velocities (derive.state.time_derivative, Ṙ = R[w×]). The state vector and the parameter
vector are exactly the runtime's (generated/three_finger/manifest.json), so both
integrators start from the same x0 and their trajectories can be compared sample by sample.
Orientation: the state holds a quaternion; R = R̃(q)/|q|² and q̇ = ½ q ⊗ (0, w) + α(1 − |q|²) q,
as the generated code does.

Speed choices (measured in bench.py, the faster is used): scalar arguments are passed as
Python floats (``tolist()``), and the lambdified code may call ``math`` instead of ``numpy``
for sin/cos (on scalars numpy's ufuncs are ~10× slower than math's and turn every later
product into a numpy scalar).
"""
from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import DOP853, solve_ivp

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def quat_to_R(q: np.ndarray) -> np.ndarray:
    """R(q) = R̃(q)/|q|² (q = (w, x, y, z), object → world), as derive/sx.py."""
    w, x, y, z = q
    n2 = w * w + x * x + y * y + z * z
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]) / n2


def quat_rate(q: np.ndarray, w: np.ndarray, gain: float) -> np.ndarray:
    """q̇ = ½ q ⊗ (0, w) + gain·(1 − |q|²)·q, as derive/sx.py."""
    a, b, c, d = q
    p, qq, r = w
    prod = 0.5 * np.array([-b * p - c * qq - d * r, a * p + c * r - d * qq,
                           a * qq + d * p - b * r, a * r + b * qq - c * p])
    return prod + gain * (1.0 - q @ q) * q


@dataclass
class Run:
    """One baseline integration."""

    t: np.ndarray
    x: np.ndarray          # samples × nx, the runtime's state layout
    wall_time: float
    nfev: int
    steps: int
    status: int
    message: str


@functools.lru_cache(maxsize=None)
def symbolic() -> dict:
    """The SymPy terms of the three-finger KKT system and the argument symbols (built once)."""
    from derive.equations import build
    from derive.hand import load_hand, shipped_hands
    from derive.state import time_derivative

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 100000))
    t0 = time.perf_counter()
    m = build(load_hand(shipped_hands()["three_finger"]))
    s = m.s
    fingers = list(s.fingers)
    Adot_v = time_derivative(m.A * s.v, s)
    N_dot = [e for name in fingers for e in m.ctrl.N_hat_dot[name]]
    terms = [e for Hb in m.H_blocks for e in Hb] + list(m.A) + list(m.F) + list(Adot_v) \
        + N_dot + [m.energy.dissipation]
    # Arguments in the runtime's order: configuration with R as nine symbols, velocities,
    # N̂; the quaternion is turned into R before the call.
    args_x = (list(s.q_all) + list(s.x) + list(s.R) + list(s.qd_all) + list(s.xd)
              + list(s.w) + [e for name in fingers for e in s.fingers[name].N_hat])
    return {"terms": terms, "forces": [c.f for c in m.contacts], "args": [args_x, m.P.symbols],
            "fingers": fingers, "nv": s.v.shape[0], "nc": m.A.shape[0],
            "block_sizes": [Hb.shape[0] for Hb in m.H_blocks],
            "seconds": time.perf_counter() - t0}


class Baseline:
    """Lambdified three-finger model: rhs(t, x) for solve_ivp, over packed parameters p."""

    def __init__(self, manifest: dict, modules: str = "math"):
        import sympy as sp

        sym = symbolic()
        t0 = time.perf_counter()
        self.modules = modules
        self.fingers = sym["fingers"]
        self.nv, self.nc, self.block_sizes = sym["nv"], sym["nc"], sym["block_sizes"]
        self._terms = sp.lambdify(sym["args"], sym["terms"], modules=modules, cse=True)
        self._forces = sp.lambdify(sym["args"], sym["forces"], modules=modules, cse=True)
        self.derive_seconds = sym["seconds"]
        self.lambdify_seconds = time.perf_counter() - t0

        lay = {e["name"]: slice(e["offset"], e["offset"] + e["size"])
               for e in manifest["state"]["layout"]}
        self.nx = manifest["state"]["size"]
        nq = sum(f["dof"] for f in manifest["fingers"])
        self.nq = nq
        self.i_x = lay["object.x"]
        self.i_quat = lay["object.quat"]
        self.i_v = slice(lay[f"{self.fingers[0]}.qd"].start, lay["object.w"].stop)
        self.i_w = lay["object.w"]
        self.i_N = slice(lay[f"{self.fingers[0]}.N_hat"].start, lay[f"{self.fingers[-1]}.N_hat"].stop)
        self.i_diss = lay["dissipated"].start
        offs = {e["name"]: e["offset"] for e in manifest["parameters"]["layout"]}
        self.i_alpha = offs["model.alpha"]
        # Preallocated KKT matrix and right-hand side; M's off-diagonal blocks stay zero.
        n = self.nv + self.nc
        self._K = np.zeros((n, n))
        self._b = np.zeros(n)
        # Where each returned term goes: flat indices into K, slices of the term list.
        k_M, off = [], 0
        for nb in self.block_sizes:
            k_M += [(off + i) * n + off + j for i in range(nb) for j in range(nb)]
            off += nb
        nv, nc = self.nv, self.nc
        k_A = [(nv + i) * n + j for i in range(nc) for j in range(nv)]
        self._k_MA = np.array(k_M + k_A)
        self._k_At = np.array([j * n + nv + i for i in range(nc) for j in range(nv)])
        self._n_MA = len(self._k_MA)
        self._s_A = slice(len(k_M), self._n_MA)
        self._s_F = slice(self._n_MA, self._n_MA + nv)
        self._s_Adv = slice(self._s_F.stop, self._s_F.stop + nc)
        self._s_N = slice(self._s_Adv.stop, self._s_Adv.stop + (self.i_N.stop - self.i_N.start))
        self._p: list[float] = []
        self._alpha = 0.0

    def set_params(self, p: np.ndarray) -> None:
        self._p = [float(v) for v in p]
        self._alpha = float(p[self.i_alpha])

    def _args(self, x: np.ndarray) -> list[float]:
        R = quat_to_R(x[self.i_quat])
        xl = x.tolist()
        return (xl[:self.nq] + xl[self.i_x] + R.ravel().tolist() + xl[self.i_v]
                + xl[self.i_N])

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """ẋ of the closed loop: the KKT solve of docs/model.md §5 plus (33) and ∫dissipation."""
        vals = np.array(self._terms(self._args(x), self._p))
        K, b, nv = self._K, self._b, self.nv
        K.flat[self._k_MA] = vals[:self._n_MA]          # M's blocks and A, in one scatter
        K.flat[self._k_At] = vals[self._s_A]            # Aᵀ
        A = vals[self._s_A].reshape(self.nc, nv)
        v = x[self.i_v]
        b[:nv] = vals[self._s_F]
        b[nv:] = -vals[self._s_Adv] - self._alpha * (A @ v)
        sol = np.linalg.solve(K, b)
        xd = np.empty(self.nx)
        nq = self.nq
        xd[:nq] = v[:nq]
        xd[self.i_x] = v[nq:nq + 3]
        xd[self.i_quat] = quat_rate(x[self.i_quat], x[self.i_w], self._alpha)
        xd[self.i_v] = sol[:nv]
        xd[self.i_N] = vals[self._s_N]
        xd[self.i_diss] = vals[-1]
        return xd

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Normal contact forces f_j (21), fingers in the model's order."""
        return np.array(self._forces(self._args(x), self._p))

    def simulate(self, x0: np.ndarray, p: np.ndarray, t_end: float, rtol: float, atol: float,
                 t_eval: np.ndarray | None = None) -> Run:
        """solve_ivp(DOP853) from x0 over [0, t_end]; samples at t_eval."""
        self.set_params(p)
        steps = [0]

        class Counted(DOP853):  # solve_ivp's DOP853, counting accepted steps
            def _step_impl(self):
                ok, msg = super()._step_impl()
                steps[0] += ok
                return ok, msg

        t0 = time.perf_counter()
        sol = solve_ivp(self.rhs, (0.0, t_end), np.array(x0, dtype=float), method=Counted,
                        rtol=rtol, atol=atol, t_eval=t_eval)
        wall = time.perf_counter() - t0
        return Run(t=sol.t, x=sol.y.T, wall_time=wall, nfev=int(sol.nfev), steps=steps[0],
                   status=int(sol.status), message=str(sol.message))
