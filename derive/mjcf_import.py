"""A finger's chain from an MJCF file, read by MuJoCo's own compiler (the optional `mjcf` extra).

MuJoCo parses the file, applies its defaults and classes, normalises every quaternion and
axis, and gives each body's pose in its parent (body_pos, body_quat), each joint's anchor and
axis in its body's frame (jnt_pos, jnt_axis) and each body's inertia as a mass, a centre of
mass (body_ipos), an inertial frame (body_iquat) and the principal moments about it
(body_inertia). For a finger named by its tip body (and, where the tree has more than one way
down, its base body) the chain is the hinge joints from the base to the tip, in order:

- a body's joints turn it about their anchors one after the other (MuJoCo's kinematics: each
  hinge rotates the body frame about the point jnt_pos of it); the link a joint moves has its
  frame at the joint's anchor with the body's orientation, so the next joint's origin, the
  link's centre of mass and the child bodies' poses are taken relative to that anchor;
- a body without joints (the tip body, a pad, a sensor) is merged into the link above it:
  the masses add, the centre of mass is their mean, the inertias are moved to it by the
  parallel-axis theorem (derive/chain.py's link frame);
- the tip body's origin is the tip-sphere centre; bodies above the first joint are fixed and
  give the finger's root pose with the joints above the base at their zero (MuJoCo's qpos0).

Slide, ball and free joints, and hinges whose zero is moved by `ref`, are refused with one
line naming the joint. Numbers are rounded to 13 significant digits as the URDF reader does
(derive/importer.py), so the file's decimals come back exactly.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .chain import MAX_JOINTS, Chain, Joint, Link
from .importer import ImportError_, MissingReader, _clean

KINDS = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}
HINGE = 3


class NeedsMujoco(MissingReader):
    """MuJoCo (`pip install 'tripfinger[mjcf]'`) is not installed."""


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise NeedsMujoco("reading MJCF needs MuJoCo, which is not installed: "
                          "pip install 'tripfinger[mjcf]' (or: pip install mujoco)") from None
    return mujoco


@functools.lru_cache(maxsize=8)
def mj_model(path: str):
    """MuJoCo's compiled model of an MJCF file (its errors as one line)."""
    mujoco = _mujoco()
    if not Path(path).is_file():
        raise ImportError_(f"mjcf file {path!r}: cannot be read (no such file)")
    try:
        return mujoco.MjModel.from_xml_path(path)
    except (ValueError, RuntimeError) as exc:
        raise ImportError_(f"mjcf file {path!r}: {' '.join(str(exc).split())[:200]}") from None


def quat_matrix(q) -> np.ndarray:
    """The rotation of a unit quaternion (w, x, y, z), MuJoCo's convention."""
    w, x, y, z = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation; exact zeros for
    the identity."""
    if np.array_equal(R, np.eye(3)):
        return (0.0, 0.0, 0.0)
    return (float(np.arctan2(R[2, 1], R[2, 2])),
            float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))),
            float(np.arctan2(R[1, 0], R[0, 0])))


class _Pose:
    """A rigid transform (R, p): a point x of the child frame is R x + p in the parent's."""

    def __init__(self, R=None, p=None):
        self.R = np.eye(3) if R is None else R
        self.p = np.zeros(3) if p is None else np.asarray(p, float)

    def then(self, R, p) -> "_Pose":
        return _Pose(self.R @ R, self.p + self.R @ np.asarray(p, float))


def _body(model, name: str, where: str) -> int:
    i = _mujoco().mj_name2id(model, _mujoco().mjtObj.mjOBJ_BODY, name)
    if i < 0:
        raise ImportError_(f"{where}: the mjcf file has no body {name!r}")
    return i


def _path(model, tip: int, base: int, names: tuple[str, str], where: str) -> list[int]:
    """The bodies below `base` down to `tip`, top first."""
    out, b = [], tip
    while b != base:
        if b == 0:
            raise ImportError_(f"{where}: body {names[1]!r} is not above {names[0]!r}")
        out.append(b)
        b = int(model.body_parentid[b])
    return out[::-1]


def _joints(model, b: int, where: str) -> list[int]:
    ids = list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
    for j in ids:
        name = model.joint(j).name or f"#{j}"
        kind = int(model.jnt_type[j])
        if kind != HINGE:
            raise ImportError_(f"{where}: joint {name!r} is {KINDS.get(kind, kind)}; a finger "
                               "has hinge (revolute) joints only")
        if model.qpos0[model.jnt_qposadr[j]] != 0:
            raise ImportError_(f"{where}: joint {name!r} has ref = "
                               f"{model.qpos0[model.jnt_qposadr[j]]:g}; a finger's joint "
                               "angles are measured from the body's pose (ref 0)")
    return ids


def _fixed_subtree(model, b: int, path: set[int]) -> list[int]:
    """`b` and the bodies below it without joints, off the finger's path (merged into b)."""
    out, todo = [], [b]
    while todo:
        c = todo.pop()
        out.append(c)
        todo += [k for k in range(model.nbody) if model.body_parentid[k] == c and k != c
                 and k not in path and model.body_jntnum[k] == 0]
    return out


def _inertia_parts(model, b: int, pose: _Pose, path: set[int]):
    """(mass, centre, inertia about the centre) of body b and its jointless subtree, in the
    frame `pose` maps from (b's frame to the link's), each part in that frame."""
    parts, poses = [], {b: pose}
    for c in _fixed_subtree(model, b, path):
        if c != b:
            parent = poses[int(model.body_parentid[c])]
            poses[c] = parent.then(quat_matrix(model.body_quat[c]), model.body_pos[c])
        m = float(model.body_mass[c])
        if m == 0 and not np.any(model.body_inertia[c]):
            continue
        P = poses[c].then(quat_matrix(model.body_iquat[c]), model.body_ipos[c])
        parts.append((m, P.p, P.R @ np.diag(model.body_inertia[c]) @ P.R.T))
    return parts


def combined(parts) -> Link:
    """One link from rigidly joined parts (mass, centre, inertia about the centre): the
    masses add, the centre is the mass-weighted mean and each inertia is moved to it by the
    parallel-axis theorem I + m (|d|² E − d dᵀ), d = c − c̄. A single part is kept as is."""
    if not parts:
        return Link(0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3)
    if len(parts) == 1:
        m, c, I = parts[0]
    else:
        m = sum(p[0] for p in parts)
        c = sum(p[0] * p[1] for p in parts) / m
        I = sum(Ii + mi * (np.dot(ci - c, ci - c) * np.eye(3) - np.outer(ci - c, ci - c))
                for mi, ci, Ii in parts)
    return Link(_clean([m])[0], _clean(c), tuple(_clean(r) for r in (I + I.T) / 2))  # type: ignore


def import_chain(path: str, tip_body: str, base_body: str | None,
                 dome: tuple[float, float, float] | None, where: str) -> Chain:
    """The chain from `base_body` (default: the world body) to `tip_body`."""
    mujoco = _mujoco()
    model = mj_model(str(path))
    tip = _body(model, tip_body, where)
    base = 0 if base_body is None else _body(model, base_body, where)
    bodies = _path(model, tip, base, (tip_body, base_body or "world"), where)
    on_path = set(bodies)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)        # qpos = qpos0: the joints above at their zero
    world = _Pose(data.xmat[base].reshape(3, 3).copy(), data.xpos[base].copy())
    pose, origins, axes, names, links, parts = _Pose(), [], [], [], [], None
    for b in bodies:
        pose = pose.then(quat_matrix(model.body_quat[b]), model.body_pos[b])
        for j in _joints(model, b, where):
            anchor = model.jnt_pos[j]
            if parts is not None:                    # the previous link ends here
                links.append(combined(parts))
            origins.append(pose.then(np.eye(3), anchor))
            axes.append(_clean(model.jnt_axis[j]))
            names.append(model.joint(j).name or f"joint{len(names) + 1}")
            pose, parts = _Pose(p=-np.asarray(anchor, float)), []
        if parts is not None:
            parts += _inertia_parts(model, b, pose, on_path)
    if not 1 <= len(origins) <= MAX_JOINTS:
        raise ImportError_(f"{where}: {len(origins)} hinge joints from the base to "
                           f"{tip_body!r}; a finger has 1 to {MAX_JOINTS}")
    links.append(combined(parts))
    root = world.then(origins[0].R, origins[0].p)
    joints = tuple(Joint(n, (0.0, 0.0, 0.0) if k == 0 else _clean(o.p),  # type: ignore
                         (0.0, 0.0, 0.0) if k == 0 else matrix_rpy(o.R), a, lk)  # type: ignore
                   for k, (n, o, a, lk) in enumerate(zip(names, origins, axes, links)))
    tip_at = _clean(pose.p)
    if dome is None:
        if np.linalg.norm(tip_at) < 1e-12:
            raise ImportError_(f"{where}: the tip body is at the last joint; give 'dome'")
        dome = tip_at  # type: ignore[assignment]
    return Chain(_clean(root.p), matrix_rpy(root.R), joints, tip_at, dome)  # type: ignore
