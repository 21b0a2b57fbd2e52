"""A finger as a general serial chain of revolute joints (hand-file format 2), as data.

Each joint has an origin (translation `xyz` and roll-pitch-yaw rotation `rpy`, URDF's
convention R = Rz(yaw) Ry(pitch) Rx(roll), from the previous link's frame, the first from the
finger's root frame), a unit `axis` in the frame after its origin, and the link it moves: its
mass, centre of mass `com` (link frame) and inertia about the centre of mass, given in the
link frame or in an inertial frame rotated by `inertia_rpy` (URDF's <inertial><origin rpy>).
The fingertip sphere's centre `tip` and the dome axis `dome` (the direction the rim check
measures from) are in the last link's frame; the root pose is `root` (position) and
`root_rpy` (rotation) in the world frame.

Nothing here is symbolic: derive/kinematics.py turns a Chain into expressions, keeping every
number exact (the decimal the file wrote, as a rational; an angle that is a multiple of π/2
as its exact cosine and sine), and tripfinger's URDF export writes the same numbers back.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

MAX_JOINTS = 8
ZERO3 = (0.0, 0.0, 0.0)


class ChainError(ValueError):
    """A finger chain that cannot describe a serial revolute finger (one line)."""


@dataclass(frozen=True)
class Link:
    """A rigid link: mass [kg], centre of mass (link frame) [m], inertia about the centre of
    mass [kg m²] in the inertial frame, which is the link frame rotated by `inertia_rpy`."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    inertia_rpy: tuple[float, float, float] = ZERO3


@dataclass(frozen=True)
class Joint:
    """A revolute joint: origin (xyz [m], rpy [rad]) in the previous link's frame, its unit
    axis in the joint frame, and the link it carries."""

    name: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    link: Link


@dataclass(frozen=True)
class Chain:
    """A finger: root pose (world), joints in order, tip-sphere centre and dome axis in the
    last link's frame."""

    root: tuple[float, float, float]
    root_rpy: tuple[float, float, float]
    joints: tuple[Joint, ...]
    tip: tuple[float, float, float]
    dome: tuple[float, float, float]

    @property
    def dof(self) -> int:
        return len(self.joints)


def _vec(where: str, v: Any, n: int = 3) -> tuple[float, ...]:
    if (not isinstance(v, list) or len(v) != n
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
        raise ChainError(f"{where} = {v!r}: expected {n} numbers")
    if not all(math.isfinite(x) for x in v):
        raise ChainError(f"{where} = {v!r}: every entry must be finite")
    return tuple(float(x) for x in v)


def inertia_matrix(where: str, v: Any) -> tuple[tuple[float, float, float], ...]:
    """A 3x3 symmetric inertia from [ixx, iyy, izz] (principal), [ixx, ixy, ixz, iyy, iyz,
    izz] (URDF's six) or the full matrix; positive semi-definite to rounding."""
    if isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
        M = [list(_vec(where, r)) for r in v]
    elif isinstance(v, list) and len(v) == 6:
        xx, xy, xz, yy, yz, zz = _vec(where, v, 6)
        M = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
    else:
        d = _vec(where, v)
        M = [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
    scale = max(abs(x) for r in M for x in r) or 1.0
    if any(abs(M[i][j] - M[j][i]) > 1e-12 * scale for i in range(3) for j in range(3)):
        raise ChainError(f"{where} = {v!r}: an inertia is symmetric")
    # Eigenvalues >= 0 to rounding (a massless link has a zero inertia).
    if np.linalg.eigvalsh(np.array(M)).min() < -1e-12 * scale:
        raise ChainError(f"{where} = {v!r}: an inertia is positive semi-definite")
    return tuple(tuple(r) for r in M)  # type: ignore[return-value]


def _unit(where: str, v: Any) -> tuple[float, float, float]:
    a = _vec(where, v)
    if math.sqrt(sum(x * x for x in a)) < 1e-9:
        raise ChainError(f"{where} = {v!r}: an axis is a non-zero vector")
    return a  # type: ignore[return-value]


def parse_chain(where: str, t: dict) -> Chain:
    """A finger's chain from its hand-file table (format 2): root, root_rpy, tip, dome and the
    [[finger.joint]] tables."""
    joints = t.get("joint")
    if not isinstance(joints, list) or not 1 <= len(joints) <= MAX_JOINTS or any(
            not isinstance(j, dict) for j in joints):
        raise ChainError(f"{where}: expected 1 to {MAX_JOINTS} [[finger.joint]] tables, got "
                         f"{len(joints) if isinstance(joints, list) else joints!r}")
    out = []
    for i, j in enumerate(joints):
        w = f"{where}.joint[{i}]"
        unknown = set(j) - {"name", "xyz", "rpy", "axis", "mass", "com", "inertia",
                            "inertia_rpy"}
        if unknown:
            raise ChainError(f"{w}: unknown key {sorted(unknown)[0]!r}")
        if "axis" not in j or "mass" not in j or "inertia" not in j:
            raise ChainError(f"{w}: needs axis, mass and inertia")
        mass = j["mass"]
        if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not (
                math.isfinite(mass) and mass >= 0):
            raise ChainError(f"{w}.mass = {mass!r}: expected a number >= 0")
        name = j.get("name", f"joint{i + 1}")
        if not isinstance(name, str):
            raise ChainError(f"{w}.name = {name!r}: expected a string")
        link = Link(float(mass), _vec(f"{w}.com", j.get("com", [0, 0, 0])),  # type: ignore
                    inertia_matrix(f"{w}.inertia", j["inertia"]),
                    _vec(f"{w}.inertia_rpy", j.get("inertia_rpy", [0, 0, 0])))  # type: ignore
        out.append(Joint(name, _vec(f"{w}.xyz", j.get("xyz", [0, 0, 0])),  # type: ignore
                         _vec(f"{w}.rpy", j.get("rpy", [0, 0, 0])),  # type: ignore
                         _unit(f"{w}.axis", j["axis"]), link))
    if "tip" not in t:
        raise ChainError(f"{where}: missing key 'tip' (the fingertip centre, last link frame)")
    tip = _vec(f"{where}.tip", t["tip"])
    dome = _unit(f"{where}.dome", t["dome"]) if "dome" in t else None
    if dome is None:
        if math.sqrt(sum(x * x for x in tip)) < 1e-12:
            raise ChainError(f"{where}: tip is at the last joint; give the dome axis 'dome'")
        dome = tip  # the dome points along the last link, from its joint to the tip
    return Chain(_vec(f"{where}.root", t.get("root", [0, 0, 0])),  # type: ignore[arg-type]
                 _vec(f"{where}.root_rpy", t.get("root_rpy", [0, 0, 0])),  # type: ignore
                 tuple(out), tip, dome)  # type: ignore[arg-type]


CHAIN_KEYS = ("joint", "root", "root_rpy", "tip", "dome")


def _diag3(v: Any) -> tuple[tuple[float, float, float], ...]:
    if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
        return tuple(tuple(float(x) for x in r) for r in v)  # type: ignore[return-value]
    return tuple(tuple(float(v[i]) if i == j else 0.0 for j in range(3))  # type: ignore
                 for i in range(3))


def from_format1(joints: tuple[tuple[str, ...], ...], link_axis: str,
                 root: tuple[float, float, float], values: dict[str, Any]) -> Chain:
    """A format-1 finger as a general chain, its run-time parameters (`values`: l, lg, m and
    I1..In) taken as numbers: the joints of link k at its origin, the first of them l_(k-1)
    along the previous link, the link's inertia carried by its last joint."""
    e = tuple(1.0 if a == link_axis else 0.0 for a in "xyz")
    out = []
    for k, group in enumerate(joints):
        for i, a in enumerate(group):
            last = i == len(group) - 1
            xyz = tuple(float(values["l"][k - 1]) * x for x in e) if k and i == 0 else ZERO3
            link = (Link(float(values["m"][k]), tuple(float(values["lg"][k]) * x for x in e),
                         _diag3(values[f"I{k + 1}"])) if last
                    else Link(0.0, ZERO3, ((0.0,) * 3,) * 3))  # type: ignore[arg-type]
            out.append(Joint(f"{a}{k + 1}" if len(group) == 1 else f"{a}{k + 1}_{i + 1}",
                             xyz, ZERO3, tuple(1.0 if b == a else 0.0 for b in "xyz"),  # type: ignore
                             link))
    tip = tuple(float(values["l"][-1]) * x for x in e)
    return Chain(tuple(root), ZERO3, tuple(out), tip, e)  # type: ignore[arg-type]


def _toml(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(float(v))


def chain_toml(chain: Chain) -> list[str]:
    """A chain as the lines of a format-2 finger table (after its name and face)."""
    lines = [f"root = {_toml(chain.root)}"]
    if any(chain.root_rpy):
        lines.append(f"root_rpy = {_toml(chain.root_rpy)}")
    lines += [f"tip = {_toml(chain.tip)}", f"dome = {_toml(chain.dome)}"]
    for j in chain.joints:
        lk = j.link
        I = lk.inertia
        diag = all(I[a][b] == 0 for a in range(3) for b in range(3) if a != b)
        lines += ["", "[[finger.joint]]", f'name = "{j.name}"', f"xyz = {_toml(j.xyz)}"]
        if any(j.rpy):
            lines.append(f"rpy = {_toml(j.rpy)}")
        lines += [f"axis = {_toml(j.axis)}", f"mass = {_toml(lk.mass)}",
                  f"com = {_toml(lk.com)}",
                  f"inertia = {_toml([I[a][a] for a in range(3)] if diag else I)}"]
        if any(lk.inertia_rpy):
            lines.append(f"inertia_rpy = {_toml(lk.inertia_rpy)}")
    return lines


def _rpy_np(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp_, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
            @ np.array([[cp, 0, sp_], [0, 1, 0], [-sp_, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def _axis_np(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def tip_pose(chain: Chain, q) -> tuple[np.ndarray, np.ndarray]:
    """The tip-sphere centre (world) and the last link's rotation at joint angles q
    (numbers, for `tripfinger hand show`; the derivation is derive/kinematics.py)."""
    R, p = _rpy_np(chain.root_rpy), np.asarray(chain.root, float)
    for j, qj in zip(chain.joints, q):
        p = p + R @ np.asarray(j.xyz, float)
        R = R @ _rpy_np(j.rpy) @ _axis_np(j.axis, qj)
    return p + R @ np.asarray(chain.tip, float), R
