"""A soft fingertip on a smooth convex surface: the superellipsoid contact (docs/model.md §16).

The object is a superellipsoid with semi-axes (a, b, c) along its own X, Y, Z and exponents
(e1, e2) (Barr's; e1 north–south, e2 east–west), all run-time parameters:

    F(p) = (|p_x/a|^(2/e2) + |p_y/b|^(2/e2))^(e2/e1) + |p_z/c|^(2/e1) = 1       (surface)

(1, 1) is the ellipsoid, a = b = c with (1, 1) the sphere, e → 0 the box. F is homogeneous,
F(λp) = λ^(2/e1) F(p), so along the direction d(u, v) = (cos v cos u, cos v sin u, sin v)
the surface lies at the radius ρ(d) = F(d)^(−e1/2): the chart

    c(σ) = ρ(d(σ)) d(σ),  σ = (u, v)  (longitude, latitude; poles on the object's ±Z)

is closed-form for every shape. |s|^m is written (s² + δ²)^(m/2) with δ² = 1e-30: below the
rounding of s² for every s ≠ 0 that matters (|s| ≥ 1e-7), it keeps the derivatives finite
where a coordinate is exactly 0 (the exponent is a parameter, so CasADi cannot know that
(s²)^(m/2−2)·s² vanishes there).

The contact of finger j is where the fingertip centre, p_j = Rᵀ(x_0j − x) in the object
frame, projects onto the surface: the two holonomic conditions

    g_a(σ_j, p_j) = τ_a(σ_j)ᵀ (p_j − c(σ_j)) = 0,   τ_a = ∂c/∂σ_a        (closest point)

fix σ_j. They are kept as state with the differential equation obtained by differentiating
g along the motion (the contact equations of Montana's kind), with a drift term:

    G σ̇_j = −(τᵀ ṗ_j + β g),   G = ∂g/∂σ,   ṗ_j = Rᵀ(J_0j q̇_j − ẋ) − w × p_j  (σ̇)

so that ġ = −β g exactly (β = model.alpha). G = (p − c)·∂²c − τᵀτ is negative definite on a
convex surface while the tip centre is outside it: the equation is regular everywhere but at
the chart's poles. With the unit normal n = τ_u × τ_v/|τ_u × τ_v| (outward) and the
orthonormal tangents t_u = τ_u/|τ_u|, t_v = n × t_u:

    Δr_j = r_j − nᵀ(p_j − c)                      (6): r minus the distance along the normal
    Δṙ_j = −nᵀ ṗ_j                    (σ held: ∂Δr/∂σ = −(∂n/∂σ)ᵀ(p − c) = 0 at g = 0)
    rows  t_aᵀ (ṗ_j − (r_j − Δr_j)(RᵀΩ_j − w) × n) = 0                            (12)–(14)

The rows say that the fingertip's material point at the contact, x_0j − (r − Δr) R n, and the
object's material point there move with the same tangential velocity (derived below from the
two bodies' rigid motions, not typed). On a plane (n, t constant) they are docs/model.md §4's
rows. The energies and the controller are those of the flat faces: P_j = kΔr_j³/3 with this
Δr_j, and the generalized force of P is its gradient in the configuration with σ held — exact
on g = 0 by the envelope property above.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .contact import Contact, FaceFrame
from .kinematics import FingerKinematics
from .parameters import Parameters
from .state import State

DELTA2 = sp.Rational(1, 10**30)   # regularises |s|^m at s = 0 only (module docstring)
POLE_MARGIN = sp.Rational(1, 5)   # validity: cos v > 1/5, |v| < 78.5°, away from the poles


def direction(sigma: sp.Matrix) -> sp.Matrix:
    """d(u, v): the unit direction of the chart (poles on the object's ±Z)."""
    u, v = sigma
    return sp.Matrix([sp.cos(v) * sp.cos(u), sp.cos(v) * sp.sin(u), sp.sin(v)])


def abs_power(s: sp.Expr, m: sp.Expr) -> sp.Expr:
    """|s|^m as (s² + δ²)^(m/2)."""
    return (s**2 + DELTA2) ** (m / 2)


def shape_function(p: sp.Matrix, semi_axes, exponents) -> sp.Expr:
    """F(p) of the superellipsoid (module docstring); F = 1 on the surface."""
    a, b, c = semi_axes
    e1, e2 = exponents
    xy = abs_power(p[0] / a, 2 / e2) + abs_power(p[1] / b, 2 / e2)
    return xy ** (e2 / e1) + abs_power(p[2] / c, 2 / e1)


def surface_point(sigma: sp.Matrix, semi_axes, exponents) -> sp.Matrix:
    """c(σ) = ρ(d) d with ρ = F(d)^(−e1/2), F's homogeneity of degree 2/e1."""
    d = direction(sigma)
    return shape_function(d, semi_axes, exponents) ** (-exponents[0] / 2) * d


def det2(M: sp.Matrix) -> sp.Expr:
    """The determinant of a 2 × 2 matrix, written out (SymPy's det would simplify)."""
    return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]


@dataclass
class Chart:
    """The surface at a finger's contact coordinates σ, object frame."""

    sigma: sp.Matrix
    c: sp.Matrix                   # surface point c(σ)
    tau: list[sp.Matrix]           # τ_u, τ_v = ∂c/∂σ
    normal: sp.Matrix              # outward unit normal n
    tangents: list[sp.Matrix]      # orthonormal t_u, t_v

    def second(self, a: int, b: int) -> sp.Matrix:
        return self.tau[a].diff(self.sigma[b])


def chart(sigma: sp.Matrix, P: Parameters) -> Chart:
    semi, ex = P["object.semi_axes"].symbols, P["object.exponents"].symbols
    c = surface_point(sigma, semi, ex)
    tau = [c.diff(sigma[0]), c.diff(sigma[1])]
    cross = tau[0].cross(tau[1])
    n = cross / sp.sqrt(cross.dot(cross))
    t_u = tau[0] / sp.sqrt(tau[0].dot(tau[0]))
    return Chart(sigma, c, tau, n, [t_u, n.cross(t_u)])


def curvatures(ch: Chart) -> tuple[sp.Expr, sp.Expr]:
    """Principal curvatures (κ_max, κ_min) of the surface at c: the eigenvalues of the shape
    operator, II_ab = −n·∂²c/∂σ_a∂σ_b (> 0 where the surface is convex) written in the
    orthonormal tangents, S = J⁻ᵀ II J⁻¹ with τ = (t_u t_v) J, J upper triangular. S is
    symmetric, so the discriminant ((S_11 − S_22)/2)² + S_12² is a sum of squares."""
    t_u, t_v = ch.tangents
    j11, j12, j22 = sp.sqrt(ch.tau[0].dot(ch.tau[0])), ch.tau[1].dot(t_u), ch.tau[1].dot(t_v)
    Jinv = sp.Matrix([[1 / j11, -j12 / (j11 * j22)], [0, 1 / j22]])
    II = sp.Matrix(2, 2, lambda a, b: -ch.normal.dot(ch.second(a, b)))
    S = Jinv.T * II * Jinv
    mean = (S[0, 0] + S[1, 1]) / 2
    root = sp.sqrt(((S[0, 0] - S[1, 1]) / 2) ** 2 + (S[0, 1] + S[1, 0]) ** 2 / 4)
    return mean + root, mean - root


def tip_centre(kin: FingerKinematics, s: State) -> tuple[sp.Matrix, sp.Matrix]:
    """p_j = Rᵀ(x_0j − x) and its rate ṗ_j = Rᵀ(J_0j q̇_j − ẋ) − w × p_j (object frame)."""
    p = s.R.T * (kin.x_0 - s.x)
    qd = s.fingers[kin.finger.name].qd
    return p, s.R.T * (kin.J_0 * qd - s.xd) - s.w.cross(p)


@dataclass
class SurfaceContact:
    """What the surface adds to a finger's Contact: its chart, the holonomic residual g, G and
    the differential equation of σ. `bindings` maps the placeholder symbols that stand for
    the chart's n, c, t_u, t_v in the Contact (functions of σ only, so constant under every
    derivative in the configuration or the velocities, where σ is held) to their
    expressions; codegen binds them before translating."""

    chart: Chart
    p: sp.Matrix
    p_dot: sp.Matrix
    g: sp.Matrix                   # τᵀ(p − c): zero on the closest point
    G: sp.Matrix                   # ∂g/∂σ
    sigma_dot: sp.Matrix           # −G⁻¹(τᵀṗ + β g)
    guess: sp.Matrix               # σ of the direction of p (exact for a sphere), Newton's start
    bindings: dict


def holonomic(kin: FingerKinematics, s: State, P: Parameters) -> SurfaceContact:
    sigma = s.fingers[kin.finger.name].sigma
    ch = chart(sigma, P)
    p, p_dot = tip_centre(kin, s)
    g = sp.Matrix([t.dot(p - ch.c) for t in ch.tau])
    G = g.jacobian(sigma)
    beta = P["model.alpha"].scalar
    rhs = sp.Matrix([t.dot(p_dot) for t in ch.tau]) + beta * g
    adj = sp.Matrix([[G[1, 1], -G[0, 1]], [-G[1, 0], G[0, 0]]])
    guess = sp.Matrix([sp.atan2(p[1], p[0]), sp.atan2(p[2], sp.sqrt(p[0]**2 + p[1]**2))])
    return SurfaceContact(ch, p, p_dot, g, G, -adj * rhs / det2(G), guess, {})


def placeholders(name: str, what: str) -> sp.Matrix:
    return sp.Matrix([sp.Symbol(f"surf_{what}_{name}_{k}", real=True) for k in range(3)])


def surface_contact(kin: FingerKinematics, s: State, P: Parameters) -> tuple[Contact,
                                                                          SurfaceContact]:
    """The finger's Contact (as derive/contact.py's, with the normal and tangents of σ) and
    its SurfaceContact."""
    name = kin.finger.name
    r, k = P[f"{name}.r"].scalar, P[f"{name}.k"].scalar
    sc = holonomic(kin, s, P)
    ch = sc.chart
    n, c, t_u, t_v = (placeholders(name, w) for w in ("n", "c", "tu", "tv"))
    for ph, e in ((n, ch.normal), (c, ch.c), (t_u, ch.tangents[0]), (t_v, ch.tangents[1])):
        sc.bindings.update(zip(ph, e))
    delta_r = r - n.dot(sc.p - c)
    delta_r_dot = -n.dot(sc.p_dot)
    patch = sp.pi * (2 * r * delta_r - delta_r**2)
    xi = P[f"{name}.xi"].scalar * patch
    eta = P[f"{name}.eta"].scalar * patch
    n_world = s.R * n
    Omega = kin.J_Omega * s.fingers[name].qd
    twist_rate = (n_world.T * (s.R * s.w - Omega))[0, 0]
    frame = FaceFrame(n, [t_u, t_v], n.dot(c), n)
    sigma = s.fingers[name].sigma
    contact = Contact(finger=kin.finger, n=n_world, delta_r=delta_r, delta_r_dot=delta_r_dot,
                      coords=(sigma[0], sigma[1]), r=r, k=k,
                      xi=xi, eta=eta, f=k * delta_r**2 + xi * delta_r_dot, P=k * delta_r**3 / 3,
                      twist_rate=twist_rate, T=eta * twist_rate**2,
                      face_distance=frame.offset, frame=frame)
    return contact, sc


def material_slip(kin: FingerKinematics, contact: Contact, s: State) -> sp.Matrix:
    """World velocity of the fingertip's material point at the contact centre x_c = x_0j −
    (r − Δr) R n minus the object's material point there: ẋ_0j + Ω_j × (x_c − x_0j) −
    (ẋ + R w × (x_c − x)), each body's rigid motion."""
    qd = s.fingers[kin.finger.name].qd
    Omega = kin.J_Omega * qd
    x_c = kin.x_0 - (contact.r - contact.delta_r) * contact.n
    tip = kin.J_0 * qd + Omega.cross(x_c - kin.x_0)
    obj = s.xd + (s.R * s.w).cross(x_c - s.x)
    return tip - obj


def surface_rows(kin: FingerKinematics, contact: Contact, s: State) -> list[sp.Expr]:
    """The two rolling rows (12)–(14) of a finger: the slip velocity along the orthonormal
    tangents R t_u, R t_v (linear in v)."""
    slip = material_slip(kin, contact, s)
    return [((s.R * t).T * slip)[0, 0] for t in contact.frame.tangents]


__all__ = ["Chart", "SurfaceContact", "chart", "curvatures", "direction", "holonomic",
           "shape_function", "surface_contact", "surface_point", "surface_rows"]
