"""Finger kinematics (docs/model.md §1–§2): link frames, fingertip centres x_0j, J_0j, J_Ωj, H_j.

Every finger is a serial chain of revolute joints (derive/chain.py; a format-1 finger is one
whose joints of a link share its origin and whose numbers are run-time parameters). Frames
are products of each joint's origin rotation and its rotation about its axis; angular-velocity
Jacobians are built column by column from the partial products (world frame: prefix products;
link frame: suffix products), which keeps the expressions small (docs/model.md §10); nothing
is simplified. An identity origin rotation is skipped, and a coordinate axis uses the
elementary rotation, so exact numbers stay exact and the paper's hand gives its own expressions.
"""
from __future__ import annotations

import functools

import math
from dataclasses import dataclass

import sympy as sp

from .chain import Chain
from .hand import AXES, Finger
from .parameters import Parameters

E = {a: sp.Matrix([1 if i == k else 0 for i in range(3)]) for k, a in enumerate(AXES)}


def rot(axis: str, angle) -> sp.Matrix:
    """Right-handed elementary rotation about x, y or z."""
    c, s = sp.cos(angle), sp.sin(angle)
    if axis == "x":
        return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def axis_rotation(axis: sp.Matrix, angle) -> sp.Matrix:
    """Rotation by `angle` about the unit vector `axis` (Rodrigues); about ±e_x, ±e_y, ±e_z
    it is the elementary rotation itself."""
    nz = [i for i in range(3) if axis[i] != 0]
    if len(nz) == 1 and abs(axis[nz[0]]) == 1:
        return rot(AXES[nz[0]], angle if axis[nz[0]] > 0 else -angle)
    K = sp.Matrix([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    c, s = sp.cos(angle), sp.sin(angle)
    return c * sp.eye(3) + s * K + (1 - c) * (axis * axis.T)


def exact(x: float) -> sp.Expr:
    """A hand file's number as the decimal it wrote (0.05 → 1/20), exactly."""
    return sp.Integer(0) if x == 0 else sp.Rational(repr(float(x)))


def _angle_trig(a: float) -> tuple[sp.Expr, sp.Expr]:
    """(cos a, sin a): exact when a is a multiple of π/2 (to 1e-12 rad), floats otherwise."""
    k = round(a / (math.pi / 2))
    if abs(a - k * math.pi / 2) < 1e-12:
        return [sp.Integer(v) for v in ((1, 0), (0, 1), (-1, 0), (0, -1))[k % 4]]  # type: ignore
    return sp.Float(math.cos(a)), sp.Float(math.sin(a))


def rpy_matrix(rpy) -> sp.Matrix | None:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll); None for the identity (zero angles)."""
    if all(a == 0 for a in rpy):
        return None
    (cr, sr), (cp, sp_), (cy, sy) = (_angle_trig(a) for a in rpy)
    Rx = sp.Matrix([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = sp.Matrix([[cp, 0, sp_], [0, 1, 0], [-sp_, 0, cp]])
    Rz = sp.Matrix([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    R = Rz * Ry * Rx
    return None if R == sp.eye(3) else R


def exact_vector(v) -> sp.Matrix:
    return sp.Matrix([exact(x) for x in v])


def unit_axis(v) -> sp.Matrix:
    """The unit vector along `v`: exact when v is (3/5, 4/5, 0) or integers like (1, 1, 0);
    a decimal that is a unit vector only to rounding is normalised in floating point."""
    a = exact_vector(v)
    n2 = (a.T * a)[0, 0]
    if n2 == 1:
        return a
    if sum(x != 0 for x in v) == 1 or all(float(x).is_integer() for x in v):
        return a / sp.sqrt(n2)
    n = math.sqrt(sum(float(x) ** 2 for x in v))
    return sp.Matrix([sp.Float(float(x) / n) for x in v])


@dataclass
class SymJoint:
    """One joint of the symbolic chain: origin translation (parent link frame; None = zero),
    origin rotation (None = identity) and unit axis."""

    t: sp.Matrix | None
    R: sp.Matrix | None
    axis: sp.Matrix


@dataclass
class SymLink:
    """A link with the joints that come before it (a format-1 link may follow several joints
    at one origin): mass, centre of mass and inertia about it, both in the link frame."""

    joints: list[SymJoint]
    mass: sp.Expr
    com: sp.Matrix
    inertia: sp.Matrix


@dataclass
class SymChain:
    root: sp.Matrix
    root_R: sp.Matrix | None
    links: list[SymLink]
    tip: sp.Matrix
    dome: sp.Matrix


def format1_chain(finger: Finger, P: Parameters) -> SymChain:
    """The paper's finger: joints of link k at its origin, link k along `link_axis` with
    length l_k, mass centre lg_k and inertia I_k (run-time parameters)."""
    name, e = finger.name, E[finger.link_axis]
    lengths = P[f"{name}.l"].symbols
    links = []
    for k, group in enumerate(finger.joints):
        joints = [SymJoint(lengths[k - 1] * e if k and i == 0 else None, None, E[a])
                  for i, a in enumerate(group)]
        links.append(SymLink(joints, P[f"{name}.m"].symbols[k], P[f"{name}.lg"].symbols[k] * e,
                             P[f"{name}.I{k + 1}"].matrix()))
    return SymChain(P[f"{name}.root"].matrix(), None, links, lengths[-1] * e, e)


def format2_chain(chain: Chain) -> SymChain:
    """A general chain (derive/chain.py) with its numbers exact."""
    links = []
    for j in chain.joints:
        t = exact_vector(j.xyz)
        lk = j.link
        I_c = sp.Matrix(3, 3, [exact(x) for r in lk.inertia for x in r])
        R_in = rpy_matrix(lk.inertia_rpy)
        links.append(SymLink([SymJoint(None if t == sp.zeros(3, 1) else t, rpy_matrix(j.rpy),
                                       unit_axis(j.axis))],
                             exact(lk.mass), exact_vector(lk.com),
                             I_c if R_in is None else R_in * I_c * R_in.T))
    return SymChain(exact_vector(chain.root), rpy_matrix(chain.root_rpy), links,
                    exact_vector(chain.tip), unit_axis(chain.dome))


def symbolic_chain(finger: Finger, P: Parameters) -> SymChain:
    return format1_chain(finger, P) if finger.chain is None else format2_chain(finger.chain)


@dataclass
class Body:
    """A link with mass, for the Newton–Euler bias forces: the last joint that moves it, its
    mass, world centre of mass, world rotation and inertia about the centre (link frame)."""

    last: int
    mass: sp.Expr
    com: sp.Matrix
    R: sp.Matrix
    inertia: sp.Matrix


@dataclass
class FingerKinematics:
    """Everything the derivation needs about one finger, as SymPy expressions."""

    finger: Finger
    frames: list[sp.Matrix]          # world_R_link k
    joints: list[sp.Matrix]          # proximal joint origin of each link, then the tip centre
    x_0: sp.Matrix                   # fingertip centre x_0j
    J_0: sp.Matrix                   # ∂x_0j/∂q_j
    J_Omega: sp.Matrix               # world angular velocity of the last link per q̇_j
    H: sp.Matrix                     # inertia matrix H_j
    dome: sp.Matrix                  # dome axis in the last link's frame
    origins: list[sp.Matrix]         # world origin of each joint
    bodies: list[Body]               # the links that have mass

    @property
    def mass_centres(self) -> list[sp.Matrix]:
        return [b.com for b in self.bodies]

    @property
    def masses(self) -> list[sp.Expr]:
        return [b.mass for b in self.bodies]


def _moved(p: sp.Matrix, R: sp.Matrix, t: sp.Matrix) -> sp.Matrix:
    """p + R t, with t's zero entries left out (R t = Σ t_i R e_i)."""
    for i in range(3):
        if t[i] != 0:
            p = p + t[i] * R * E[AXES[i]]
    return p


def finger_kinematics(finger: Finger, q: sp.Matrix, P: Parameters) -> FingerKinematics:
    ch = symbolic_chain(finger, P)
    flat = [(j, k) for k, lk in enumerate(ch.links) for j in lk.joints]
    n = len(flat)
    # T_j = (origin rotation) · (rotation about the axis): the joint's rotation from its parent.
    rots = [axis_rotation(j.axis, q[i]) for i, (j, _) in enumerate(flat)]
    T = [r if j.R is None else j.R * r for r, (j, _) in zip(rots, flat)]
    prefix = [sp.eye(3) if ch.root_R is None else ch.root_R]  # world R of joint j's parent
    before = []                                                # world R after j's origin
    for (j, _), r in zip(flat, rots):
        before.append(prefix[-1] if j.R is None else prefix[-1] * j.R)
        prefix.append(before[-1] * r)

    frames, joints, origins, bodies = [], [], [], []
    origin = ch.root
    H = sp.zeros(n, n)
    first = 0
    for link in ch.links:
        for i in range(first, first + len(link.joints)):
            if flat[i][0].t is not None:
                origin = _moved(origin, prefix[i], flat[i][0].t)
            origins.append(origin)
            if i == first:
                joints.append(origin)
        last = first + len(link.joints) - 1
        R_link = prefix[last + 1]
        frames.append(R_link)
        first = last + 1
        if link.mass == 0 and link.inertia == sp.zeros(3, 3):
            continue
        c = _moved(origin, R_link, link.com)
        bodies.append(Body(last, link.mass, c, R_link, link.inertia))
        J_v = c.jacobian(q)
        # Link-frame angular velocity: column j = (rotations after j up to this link)ᵀ axis_j.
        J_w = sp.zeros(3, n)
        suffix = sp.eye(3)
        for j in range(last, -1, -1):
            J_w[:, j] = suffix.T * flat[j][0].axis
            suffix = T[j] * suffix
        H += link.mass * (J_v.T * J_v) + J_w.T * link.inertia * J_w
    x_0 = _moved(origin, prefix[-1], ch.tip)
    joints.append(x_0)
    J_0 = x_0.jacobian(q)
    J_Omega = sp.zeros(3, n)
    for j in range(n):
        J_Omega[:, j] = before[j] * flat[j][0].axis
    return FingerKinematics(finger, frames, joints, x_0, J_0, J_Omega, H, ch.dome, origins,
                            bodies)


def joint_derivatives(H: sp.Matrix, q: sp.Matrix) -> tuple[sp.Matrix, ...]:
    """∂H/∂q_k for each joint k. The bias forces, the Christoffel matrix and Ḣ all need them;
    they are differentiated once per derivation (the slowest step of `make derive`)."""
    return _joint_derivatives(sp.ImmutableMatrix(H), tuple(q))


@functools.lru_cache(maxsize=64)
def _joint_derivatives(H: sp.ImmutableMatrix, q: tuple) -> tuple[sp.Matrix, ...]:
    return tuple(sp.Matrix(H).diff(qk) for qk in q)


def bias_forces(H: sp.Matrix, q: sp.Matrix, qd: sp.Matrix) -> sp.Matrix:
    """Velocity terms of Lagrange's equations: Ḣ q̇ − ½ ∂(q̇ᵀ H q̇)/∂q.

    Equals {½Ḣ + S_j} q̇ of (26)–(28) with S_j skew-symmetric.
    """
    dH = joint_derivatives(H, q)
    # ∂(H q̇)/∂q, column k = (∂H/∂q_k) q̇: the same sums as (H q̇).jacobian(q) forms
    Hdot_qd = sp.Matrix.hstack(*[dH_k * qd for dH_k in dH]) * qd
    grad = sp.Matrix([(qd.T * dH_k * qd)[0, 0] for dH_k in dH]) / 2
    return Hdot_qd - grad


def newton_euler_bias(kin: FingerKinematics, qd: sp.Matrix) -> sp.Matrix:
    """The same velocity terms as `bias_forces`, Ḣ q̇ − ½ ∂(q̇ᵀ H q̇)/∂q = {½Ḣ + S_j} q̇ of
    (26)–(28), by the recursive Newton–Euler equations at q̈ = 0 (no gravity), in O(n)
    products instead of the n derivatives ∂H/∂q_k:

    forward, joint i with world axis z_i at world origin o_i (the body after it):
        ω_i = ω_{i−1} + z_i q̇_i,   α_i = α_{i−1} + (ω_{i−1} × z_i) q̇_i,
        a(o_i) = a(o_{i−1}) + α_{i−1} × (o_i − o_{i−1}) + ω_{i−1} × (ω_{i−1} × (o_i − o_{i−1}))
        a body's centre c: a_c = a(o_i) + α_i × (c − o_i) + ω_i × (ω_i × (c − o_i))
        its force f = m a_c, its moment about c  n = R (I α_L + ω_L × I ω_L), (·)_L = Rᵀ(·)
    backward, the force F_i and the moment N_i about o_i of every body after joint i:
        F_i = F_{i+1} + Σ f,   N_i = N_{i+1} + (o_{i+1} − o_i) × F_{i+1} + Σ (n + (c − o_i) × f)
        τ_i = z_iᵀ N_i.
    The finger's root is fixed. tests/test_chain.py checks it equals bias_forces; the Pinocchio
    test checks both against Pinocchio's RNEA."""
    n = len(qd)
    z = [kin.J_Omega[:, i] for i in range(n)]
    o = kin.origins
    zero = sp.zeros(3, 1)
    w, alpha, acc = zero, zero, zero          # of the body before joint i, at o_{i−1}
    ws, alphas, accs = [], [], []
    for i in range(n):
        r = o[i] - o[i - 1] if i else zero
        if i:
            acc = acc + alpha.cross(r) + w.cross(w.cross(r))
        alpha = alpha + w.cross(z[i]) * qd[i]
        w = w + z[i] * qd[i]
        ws.append(w)
        alphas.append(alpha)
        accs.append(acc)
    forces: list[list[tuple[sp.Matrix, sp.Matrix]]] = [[] for _ in range(n)]
    for b in kin.bodies:
        i = b.last
        rc = b.com - o[i]
        a_c = accs[i] + alphas[i].cross(rc) + ws[i].cross(ws[i].cross(rc))
        w_L, alpha_L = b.R.T * ws[i], b.R.T * alphas[i]
        moment = b.R * (b.inertia * alpha_L + w_L.cross(b.inertia * w_L))
        f = b.mass * a_c
        forces[i].append((f, moment + rc.cross(f)))
    tau = [sp.Integer(0)] * n
    F, N = zero, zero
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            N = N + (o[i + 1] - o[i]).cross(F)
        for f, m in forces[i]:
            F, N = F + f, N + m
        tau[i] = (z[i].T * N)[0, 0]
    return sp.Matrix(tau)


def christoffel_coriolis(H: sp.Matrix, q: sp.Matrix, qd: sp.Matrix) -> sp.Matrix:
    """The Christoffel-symbol Coriolis matrix Cor(q, q̇), with Cor q̇ = bias_forces (tests)."""
    n = len(q)
    Cor = sp.zeros(n, n)
    dH = joint_derivatives(H, q)
    for i in range(n):
        for j in range(n):
            Cor[i, j] = sum((dH[k][i, j] + dH[j][i, k] - dH[i][j, k]) * qd[k] for k in range(n)) / 2
    return Cor
