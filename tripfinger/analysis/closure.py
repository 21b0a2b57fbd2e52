"""Force closure and grasp quality under Coulomb friction cones, for any grasp matrix.

A contact j contributes G_j (d × (1 + k)): its wrench per unit normal force (column 0) and
per unit tangential force (k = 1 in the plane, 2 in space). Its friction cone
{c_n ≥ 0, |c_t| ≤ μ c_n} is replaced by the cone over the edges

    e = (1, ±μ)                                   (k = 1: exact)
    e_l = (1, μ cos 2πl/m, μ sin 2πl/m), l < m     (k = 2: the inscribed m-gon, conservative;
                                                    the circumscribed one is it scaled by
                                                    1/cos(π/m))

and the primitive wrenches are w_jl = S G_j e_l, S = diag(I, I/ρ) dividing torques by the
torque scale ρ (a length) so that forces and torques share a unit (Ferrari & Canny 1992).

* force closure (Murray, Li & Sastry 1994, §5.3): the w_jl positively span R^d, i.e. they
  have rank d and some combination with every coefficient ≥ 1 sums to zero (a linear
  program, scipy.optimize.linprog);
* μ_min: the smallest μ with force closure, by bisection on that test (closure is monotone
  in μ); for the m-gon, the exact cone's value lies in [μ_min cos(π/m), μ_min];
* ε_L1, ε_L∞ (Ferrari & Canny 1992): the radius of the largest ball about the origin inside
  the convex hull (scipy.spatial.ConvexHull, Qhull) of ∪_j {w_jl} (total normal force ≤ 1)
  and of the Minkowski sum ⊕_j conv({0} ∪ {w_jl}) (each normal force ≤ 1); 0 when the grasp
  is not force-closed;
* the largest wrench s·u the contacts can apply along a direction u with every normal force
  at most 1 (a linear program), e.g. u = +Z: the weight it can hold.
"""
from __future__ import annotations

import itertools

import numpy as np
import scipy.linalg as sl
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

DEFAULT_EDGES = 8          # cone edges for a spatial contact
MU_MAX = 1e3               # above this μ a grasp that is still not closed is "never"
MU_RTOL = 1e-6             # relative width of the bisection's last bracket
MU_ATOL = 1e-9             # below this the infimum is reported as 0 (closed for any μ > 0)


def cone_edges(k: int, mu: float, m: int = DEFAULT_EDGES) -> np.ndarray:
    """Columns (1 + k) × n_edges: the cone's generators with unit normal component."""
    if k == 0:
        return np.ones((1, 1))
    if k == 1:
        return np.array([[1.0, 1.0], [mu, -mu]])
    a = 2 * np.pi * np.arange(m) / m
    return np.vstack([np.ones(m), mu * np.cos(a), mu * np.sin(a)])


def scaling(d: int, rho: float) -> np.ndarray:
    """S: torques divided by ρ (d = 6: 3 + 3; d = 3: the plane's 2 + 1)."""
    n_force = {6: 3, 3: 2}[d]
    return np.diag([1.0] * n_force + [1.0 / rho] * (d - n_force))


def primitive_wrenches(Gs: list[np.ndarray], mu: float, rho: float,
                       m: int = DEFAULT_EDGES) -> list[np.ndarray]:
    """Per contact, d × n_edges: S G_j e_l."""
    S = scaling(Gs[0].shape[0], rho)
    return [S @ Gj @ cone_edges(Gj.shape[1] - 1, mu, m) for Gj in Gs]


def _rank(W: np.ndarray) -> int:
    s = sl.svdvals(W)
    return int((s > max(W.shape) * np.finfo(float).eps * s[0]).sum()) if s.size else 0


def positively_spans(W: np.ndarray) -> bool:
    """The columns of W positively span R^d: rank d and W α = 0 for some α ≥ 1."""
    d, n = W.shape
    if _rank(W) < d:
        return False
    res = linprog(np.zeros(n), A_eq=W, b_eq=np.zeros(d), bounds=[(1.0, None)] * n,
                  method="highs")
    return res.status == 0


def force_closed(Gs: list[np.ndarray], mu: float, rho: float, m: int = DEFAULT_EDGES) -> bool:
    """Force closure of the contacts Gs under friction μ (linearised as cone_edges says)."""
    return positively_spans(np.hstack(primitive_wrenches(Gs, mu, rho, m)))


def mu_min(Gs: list[np.ndarray], rho: float, m: int = DEFAULT_EDGES) -> float | None:
    """The smallest μ for which the grasp is force-closed (None: not even at MU_MAX)."""
    if not force_closed(Gs, MU_MAX, rho, m):
        return None
    if force_closed(Gs, 0.0, rho, m):
        return 0.0
    lo, hi = 0.0, 1.0
    while not force_closed(Gs, hi, rho, m):
        lo, hi = hi, 2 * hi
    while hi - lo > MU_RTOL * hi:
        if hi < MU_ATOL:
            return 0.0
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if force_closed(Gs, mid, rho, m) else (mid, hi)
    return hi


def _ball_radius(points: np.ndarray) -> float:
    """The distance from the origin to the boundary of conv(points) (0 if outside)."""
    try:
        hull = ConvexHull(points)
    except QhullError:      # flat: the hull has no interior in R^d
        return 0.0
    # facets: normal·x + offset ≤ 0 inside, normals unit; distance −offset if inside
    return max(0.0, float(np.min(-hull.equations[:, -1])))


def epsilon_L1(Gs: list[np.ndarray], mu: float, rho: float, m: int = DEFAULT_EDGES) -> float:
    """Ferrari–Canny ε with the total normal force bounded by 1."""
    W = np.hstack(primitive_wrenches(Gs, mu, rho, m)).T
    return _ball_radius(np.vstack([W, np.zeros(W.shape[1])]))


def epsilon_Linf(Gs: list[np.ndarray], mu: float, rho: float,
                 m: int = DEFAULT_EDGES) -> float:
    """Ferrari–Canny ε with every normal force bounded by 1 (Minkowski sum of the contacts'
    truncated cones)."""
    sets = [np.hstack([np.zeros((W.shape[0], 1)), W]).T
            for W in primitive_wrenches(Gs, mu, rho, m)]
    points = np.array([np.sum(c, axis=0) for c in itertools.product(*sets)])
    return _ball_radius(points)


def largest_along(Gs: list[np.ndarray], mu: float, u: np.ndarray,
                  m: int = DEFAULT_EDGES) -> float:
    """The largest s such that the contacts can apply the wrench s·u (unscaled units) with
    each normal force at most 1 under friction μ; 0 if only s ≤ 0 is possible."""
    Ws = [Gj @ cone_edges(Gj.shape[1] - 1, mu, m) for Gj in Gs]
    n = sum(W.shape[1] for W in Ws)
    A_eq = np.hstack([*Ws, -np.reshape(u, (-1, 1))])
    A_ub = np.zeros((len(Ws), n + 1))
    col = 0
    for j, W in enumerate(Ws):
        A_ub[j, col:col + W.shape[1]] = 1.0
        col += W.shape[1]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=A_ub, b_ub=np.ones(len(Ws)), A_eq=A_eq, b_eq=np.zeros(len(u)),
                  bounds=[(0, None)] * (n + 1), method="highs")
    return abs(float(res.x[-1])) if res.status == 0 else 0.0   # s ≥ 0: no −0.0


__all__ = ["DEFAULT_EDGES", "cone_edges", "epsilon_L1", "epsilon_Linf", "force_closed",
           "largest_along", "mu_min", "positively_spans", "primitive_wrenches"]
