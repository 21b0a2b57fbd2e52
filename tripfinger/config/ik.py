"""Initial grasps by inverse kinematics (docs/model.md §9).

A grasp is the object pose (x, R), each finger's contact coordinates on its face and its
penetration Δr_j. Inverting (6) and (11) gives the fingertip centre each finger must reach,

    x_0j = x + R ℓ_j,   ℓ_j[normal] = s_j (a_j + r_j − Δr_j),   ℓ_j[tangents] = contact coords,

with the face's outward normal axis and sign s_j, its distance a from the centre and its
tangential axes, all read from the manifest's fingers (the paper's index: +r_X, a = D_i, tangents
Y, Z). On a polyhedral face (outward unit normal n, tangents t_u, t_v, plane offset c, the
finger's face_* parameters) the same inversion reads x_0j = x + R (n (c + r_j − Δr_j) + u t_u
+ v t_v). On a smooth object (docs/model.md §16) the contact coordinates are the chart's
σ = (u, v) and x_0j = x + R (c(σ) + (r_j − Δr_j) n(σ)), with the surface point c and its
outward normal n from the model's generated `chart` function: the tip centre on the normal
through c, so that c is its closest point (the surface is convex) and §16's Δr is Δr_j.
The fingers are redundant (4 or 5 joints for a 3-D target), so the joint angles
solve

    min |q_j − q_ref,j|²  subject to  x_0j(q_j) = target_j,

q_ref being the configured posture (Table I's by default), by a sequential-quadratic step on
the linearised constraint: δq = J⁺e + (I − J⁺J)(q_ref − q), with J = J_0j and x_0j from the
compiled `kinematics` function (no kinematics are typed here). At the solution the nullspace
part vanishes, which is the first-order optimality condition of the problem.

`grasp.*` configuration keys (see docs/README-sweep.md) are turned into joint angles by
`resolve_grasp`, which `params.from_dict` calls whenever a grasp key is given.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..base.errors import ConfigError, InitialStateError, UnreachableGraspError
from ..compiled.model import Model, load
from .paramtypes import GraspFinger, GraspParams, ParamValues, pack
from .schema import DEFAULT_MODEL, schema
from .state import check_validity, config_state, initial_state
from ..base.values import _fingers_word, _fmt, _matrix, _number, _vector

# Convergence: |x_0j − target| ≤ TOL_X [m] and |(I − J⁺J)(q_ref − q)| ≤ TOL_Q [rad].
TOL_X = 1e-13
TOL_Q = 1e-10
MAX_ITER = 200
MAX_STEP = 0.25  # [rad] largest joint change per iteration (keeps far starts on track)


@dataclass(frozen=True)
class Face:
    """Where finger j touches the box: the face's outward normal (object axis and sign), the
    ObjectParams attribute holding its distance from the centre (`scale` times it: ½ for the
    top and bottom faces at ±h/2), and its tangential axes."""

    finger: str
    normal: int
    sign: float
    distance: str
    tangents: tuple[int, int]
    polyhedral: tuple[str, str] | None = None   # a polyhedral face: its tangents' names
    surface: bool = False                        # a smooth object: coordinates σ = (u, v)
    scale: float = 1.0

    @property
    def coord_names(self) -> tuple[str, str]:
        """Output names of the contact coordinates (11), e.g. ("Y_index", "Z_index")."""
        if self.polyhedral is not None:
            return tuple(f"{a}_{self.finger}" for a in self.polyhedral)  # type: ignore
        return tuple(f"{'XYZ'[a]}_{self.finger}" for a in self.tangents)  # type: ignore

    def geometry(self, params: ParamValues) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(n, t_u, t_v, c) in the object frame: outward normal, tangents, plane offset."""
        if self.polyhedral is not None:
            f = params.finger(self.finger)
            return (np.array(f.face_normal), np.array(f.face_u), np.array(f.face_v),
                    float(f.face_offset))
        eye = np.eye(3)
        return (self.sign * eye[self.normal], eye[self.tangents[0]], eye[self.tangents[1]],
                self.scale * float(params.object.block(self.distance)))


def faces(model: Model) -> dict[str, Face]:
    """Each finger's face, from the manifest's finger records."""
    out = {}
    for f in model.manifest["fingers"]:
        face = f["face"]
        if face.get("kind") in ("polyhedron", "surface"):
            out[f["name"]] = Face(f["name"], -1, 1.0, "", (0, 1), tuple(face["tangents"]),
                                  surface=face["kind"] == "surface")
            continue
        out[f["name"]] = Face(f["name"], "XYZ".index(face["normal"]), float(face["sign"]),
                              face["distance"], tuple("XYZ".index(a) for a in face["tangents"]),
                              scale=0.5 if face.get("half") else 1.0)
    return out


def tip_target(face: Face, x: np.ndarray, R: np.ndarray, distance: float, r: float,
               coords: np.ndarray, delta_r: float) -> np.ndarray:
    """The fingertip centre x_0j that realises a contact on a box face: (6) and (11) solved
    for x_0j."""
    eye = np.eye(3)
    return target_on((face.sign * eye[face.normal], eye[face.tangents[0]], eye[face.tangents[1]],
                      distance), x, R, r, coords, delta_r)


def target_on(geometry: tuple[np.ndarray, np.ndarray, np.ndarray, float], x: np.ndarray,
              R: np.ndarray, r: float, coords: np.ndarray, delta_r: float) -> np.ndarray:
    """x_0j = x + R (n (c + r − Δr) + u t_u + v t_v) on the face (n, t_u, t_v, c)."""
    n, t_u, t_v, c = geometry
    local = n * (c + r - delta_r) + coords[0] * t_u + coords[1] * t_v
    return np.asarray(x, float) + np.asarray(R, float) @ local


def surface_target(model: Model, p: np.ndarray, finger: str, x: np.ndarray, R: np.ndarray,
                   r: float, coords: np.ndarray, delta_r: float) -> np.ndarray:
    """x_0j = x + R (c(σ) + (r − Δr) n(σ)) on a smooth object, σ = coords (module docstring)."""
    xs = _template(model)
    xs[model.state[f"{finger}.sigma"].slice] = coords
    chart = model.function("chart").call({"x": xs, "p": p})
    c, n = (np.asarray(chart[f"{k}_{finger}"]).ravel() for k in ("c", "n"))
    return np.asarray(x, float) + np.asarray(R, float) @ (c + (r - delta_r) * n)


def grasp_target(model: Model, p: np.ndarray, face: Face, params: ParamValues,
                 g: dict[str, Any], f: Any) -> np.ndarray:
    """Finger f's tip-centre target for the grasp g (parse_grasp's) on its face or surface."""
    if face.surface:
        return surface_target(model, p, f.name, g["x"], g["R"], f.r, g[f.name],
                              g["delta_r"][f.name])
    return target_on(face.geometry(params), g["x"], g["R"], f.r, g[f.name], g["delta_r"][f.name])


def _pinv_step(J: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The minimum-norm Gauss–Newton step J⁺e, damped near a singular J (the finger
    stretched out) so that a target out of reach makes the finger point at it."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = 0.0 if s.min() > 1e-4 else 1e-8
    dq = Vt.T @ (s / (s * s + lam2) * (U.T @ e))
    big = np.abs(dq).max()
    return dq * (MAX_STEP / big) if big > MAX_STEP else dq


def _nullspace(J: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(I − J⁺J) d: the part of d that does not move the fingertip (to first order)."""
    _, _, Vt = np.linalg.svd(J, full_matrices=False)
    return d - Vt.T @ (Vt @ d)


@dataclass(frozen=True)
class IKSolution:
    q: dict[str, np.ndarray]
    residual: dict[str, float]   # |x_0j(q) − target| [m]
    optimality: dict[str, float]  # |(I − J⁺J)(q_ref − q)| [rad]
    iterations: int              # kinematics evaluations, all fingers


def _template(model: Model) -> np.ndarray:
    x = np.zeros(model.nx)
    x[model.state["object.quat"].slice] = (1.0, 0.0, 0.0, 0.0)
    return x


class _Finger:
    """The fingertip centre x_0j(q) and J_0j(q) of one finger, by the compiled kinematics."""

    def __init__(self, model: Model, p: np.ndarray, name: str, target: np.ndarray) -> None:
        self.model, self.p, self.name, self.target = model, p, name, target
        self.x = _template(model)
        self.slot = model.state[f"{name}.q"].slice
        self.calls = 0

    def error(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.x[self.slot] = q
        kin = self.model.kinematics(self.x, self.p)
        self.calls += 1
        return self.target - kin[f"x0_{self.name}"].ravel(), kin[f"J0_{self.name}"]

    def restore(self, q: np.ndarray, max_iter: int = 60) -> tuple[np.ndarray, float, np.ndarray]:
        """Gauss–Newton onto the constraint x_0j(q) = target (quadratic near a solution)."""
        for _ in range(max_iter):
            e, J = self.error(q)
            if np.linalg.norm(e) <= TOL_X:
                break
            q = q + _pinv_step(J, e)
        return q, float(np.linalg.norm(e)), J


def _solve_finger(fg: _Finger, q_ref: np.ndarray, q_start: np.ndarray,
                  max_iter: int) -> tuple[np.ndarray, float, float]:
    """min |q − q_ref|² on x_0j(q) = target: restore onto the constraint, then alternate a
    step towards q_ref in the nullspace of J with a restoration, halving the step whenever
    the restored point is not closer to q_ref (so the distance decreases monotonically)."""
    q, res, J = fg.restore(q_start)
    if res > TOL_X:
        return q, res, float("nan")
    dist = float(np.sum((q - q_ref) ** 2))
    beta = 1.0
    null = _nullspace(J, q_ref - q)
    for _ in range(max_iter):
        if np.linalg.norm(null) <= TOL_Q or beta < 1e-8:
            break
        q_try, res_try, J_try = fg.restore(q + beta * null)
        d_try = float(np.sum((q_try - q_ref) ** 2))
        if res_try <= TOL_X and d_try <= dist * (1 + 4 * np.finfo(float).eps):
            q, dist, J = q_try, d_try, J_try
            null = _nullspace(J, q_ref - q)
            beta = min(1.0, 2 * beta)
        else:
            beta /= 2
    e, _ = fg.error(q)
    return q, float(np.linalg.norm(e)), float(np.linalg.norm(_nullspace(J, q_ref - q)))


def solve(model: Model, p: np.ndarray, targets: dict[str, np.ndarray],
          q_ref: dict[str, np.ndarray], q_start: dict[str, np.ndarray] | None = None, *,
          max_iter: int = MAX_ITER) -> IKSolution:
    """Joint angles with x_0j(q_j) = targets[j], closest to q_ref (from q_start, default q_ref).

    Raises UnreachableGraspError naming each finger that misses its target, and by how much."""
    q: dict[str, np.ndarray] = {}
    res: dict[str, float] = {}
    opt: dict[str, float] = {}
    calls = 0
    fingers = {}
    for f, target in targets.items():
        fingers[f] = fg = _Finger(model, p, f, np.asarray(target, float))
        start = np.array((q_start or q_ref)[f], dtype=float)
        q[f], res[f], opt[f] = _solve_finger(fg, np.asarray(q_ref[f], float), start, max_iter)
        calls += fg.calls
    missed = [f for f in targets if not res[f] <= TOL_X]
    if missed:
        raise UnreachableGraspError("grasp unreachable: " + "; ".join(
            _unreachable(model, p, f, fingers[f], q[f], res[f]) for f in missed))
    return IKSolution(q=q, residual=res, optimality=opt, iterations=calls)


def _unreachable(model: Model, p: np.ndarray, f: str, fg: _Finger, q: np.ndarray,
                 residual: float) -> str:
    fg.x[fg.slot] = q
    root = model.kinematics(fg.x, p)[f"points_{f}"][:, 0]
    target = fg.target
    points = model.kinematics(fg.x, p)[f"points_{f}"]   # joint origins, then the tip centre
    reach = float(np.sum(np.linalg.norm(np.diff(points, axis=1), axis=0)))
    dist = float(np.linalg.norm(target - root))
    why = (f"the target is {dist * 1e3:.4g} mm from its root, the finger reaches "
           f"{reach * 1e3:.4g} mm" if dist > reach else "no joint angles found")
    return (f"{f}: fingertip centre misses its target by {residual * 1e3:.4g} mm "
            f"(target {np.array2string(target * 1e3, precision=3)} mm; {why})")


# ---------------------------------------------------------------------------------------------
# Grasps in configurations (the `grasp.*` keys)

def current_grasp(params: ParamValues) -> dict[str, Any]:
    """The grasp realised by the configured joint angles and object pose (velocities zero):
    {"x", "R", "<finger>": (u, v) contact coordinates, "delta_r": {finger: Δr}}."""
    model = load(params.model_name)
    p = pack(params, model.manifest)
    y = model.outputs_of(config_state(model, params), p)
    out: dict[str, Any] = {"x": np.array(params.object.x0), "R": np.array(params.object.R0),
                           "delta_r": {}}
    for f, face in faces(model).items():
        out[f] = np.array([y[model.outputs[n].offset] for n in face.coord_names])
        out["delta_r"][f] = float(y[model.outputs[f"delta_r_{f}"].offset])
    return out


def _delta_r(value: Any, fingers: list[str], notes: list[str]) -> dict[str, float]:
    """grasp.delta_r: one number, one per finger, or (a two-finger model inside a shipped
    three-finger sweep) one per finger of the paper's hand, the extra ones ignored."""
    key = "grasp.delta_r"
    if not isinstance(value, (list, tuple, np.ndarray)):
        v = _number(key, value)
        return {f: v for f in fingers}
    paper = list(schema(DEFAULT_MODEL).fingers)
    if len(value) == len(fingers):
        vals = dict(zip(fingers, value))
    elif len(value) == len(paper) and set(fingers) <= set(paper):
        vals = dict(zip(paper, value))
        for i, f in enumerate(paper):
            if f not in fingers:
                notes.append(f"{_fingers_word(len(fingers))} fingers: ignored {key}[{i}] ({f})")
    else:
        raise ConfigError(f"{key} = {_fmt(value)}: expected one number (every finger) or "
                          f"{len(fingers)} numbers ({', '.join(fingers)})"
                          + ("" if len(fingers) == len(paper) or not set(fingers) <= set(paper)
                             else f" or {len(paper)} ({', '.join(paper)})"))
    return {f: _number(f"{key}[{f}]", vals[f]) for f in fingers}


def parse_grasp(user: dict[str, Any], params: ParamValues, notes: list[str]) -> dict[str, Any]:
    """The requested grasp: user `grasp.*` values over the current grasp's (docs/model.md §9)."""
    model = load(params.model_name)
    fingers = list(model.fingers)
    g = current_grasp(params)
    if "grasp.R" in user and "grasp.rotvec" in user:
        raise ConfigError("grasp.R and grasp.rotvec both given: give one orientation")
    if "grasp.x" in user:
        g["x"] = np.array(_vector("grasp.x", user["grasp.x"], 3))
    if "grasp.R" in user:
        R = np.array(_matrix("grasp.R", user["grasp.R"], 3))
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ConfigError(f"grasp.R = {user['grasp.R']!r}: must be a rotation matrix "
                              "(orthonormal, det +1)")
        g["R"] = R
    if "grasp.rotvec" in user:
        g["R"] = Rotation.from_rotvec(_vector("grasp.rotvec", user["grasp.rotvec"], 3)).as_matrix()
    for f in fingers:
        key = f"grasp.{f}"
        if key in user:
            g[f] = np.array(_vector(key, user[key], 2))
    if "grasp.delta_r" in user:
        g["delta_r"] = _delta_r(user["grasp.delta_r"], fingers, notes)
    return g


def resolve_grasp(params: ParamValues, user: dict[str, Any]) -> ParamValues:
    """Params whose initial joint angles realise the `grasp.*` request `user` by IK.

    The configured q0 of each finger is the reference posture; the object's x0 and R0 become
    the grasp's pose. Raises UnreachableGraspError or InitialStateError (a contact off its
    face, Δr outside (0, r)) naming the finger."""
    notes = list(params.notes)
    g = parse_grasp(user, params, notes)
    model = load(params.model_name)
    p = pack(params, model.manifest)
    face = faces(model)
    targets = {f.name: grasp_target(model, p, face[f.name], params, g, f) for f in params.hand}
    q_ref = {f.name: np.array(f.q0) for f in params.hand}
    sol = solve(model, p, targets, q_ref)
    R = tuple(tuple(float(v) for v in row) for row in g["R"])
    hand = tuple(replace(f, q0=tuple(float(v) for v in sol.q[f.name])) for f in params.hand)
    obj = replace(params.object, x0=tuple(float(v) for v in g["x"]), R0=R)
    grasp = GraspParams(
        x=obj.x0, R=R,
        fingers=tuple(GraspFinger(name=f.name, coords=tuple(float(v) for v in g[f.name]),
                                  delta_r=float(g["delta_r"][f.name]),
                                  q_ref=f.q0, residual=sol.residual[f.name])
                      for f in params.hand))
    worst = max(sol.residual.values())
    notes.append(f"initial joint angles from inverse kinematics of the grasp (closest to the "
                 f"configured q0; fingertip residual <= {worst:.1e} m, {sol.iterations} kinematics "
                 "evaluations)")
    out = replace(params, hand=hand, object=obj, grasp=grasp, notes=tuple(notes))
    try:
        check_validity(model, config_state(model, out), p)
    except InitialStateError as exc:
        raise InitialStateError(f"grasp: {exc}") from None
    return out


def grasp_params(params: Any, **grasp: Any) -> Any:
    """params with an initial grasp, e.g. grasp_params(P, x=[...], index=[Y, Z],
    delta_r=3e-4) (the keys of the [grasp] section)."""
    return params.with_values(**{f"grasp.{k}": v for k, v in grasp.items()})


def grasp_state(params: Any, **grasp: Any) -> np.ndarray:
    """The consistent initial state vector of `params` with the grasp `grasp` (see
    grasp_params); velocities from params, made consistent with the rolling constraints."""
    P = grasp_params(params, **grasp) if grasp else params
    return initial_state(load(P.model_name), P).x


__all__ = ["faces", "Face", "target_on", "IKSolution", "current_grasp", "grasp_params", "grasp_state",
           "resolve_grasp", "solve", "tip_target"]
