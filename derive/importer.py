"""A finger's chain from a URDF file, read by Pinocchio (the optional `hands` extra).

Pinocchio parses the file, resolves every frame and merges the links of fixed joints
into their parent (their inertias added), which is what a hand file needs: for a finger named
by its tip link (and, where the tree has more than one way down, its base link), the revolute
joints from the base to the tip, each joint's placement in its parent's frame, its axis, and
the inertia of the body it moves (mass, centre of mass and inertia about it, in the joint's
frame). The tip link's origin is the tip-sphere centre. Joints above the base link are held at
zero in the finger's root pose. A prismatic joint, a URDF continuous joint or any other kind
is refused with one line naming it. MJCF is read by MuJoCo's compiler (derive/mjcf_import.py).
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from .chain import MAX_JOINTS, Chain, Joint, Link

REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
            "JointModelRZ": (0.0, 0.0, 1.0)}


class ImportError_(ValueError):
    """A robot description that cannot give the finger asked for (one line)."""


class MissingReader(RuntimeError):
    """The library that reads a robot description is not installed (exit 3)."""


class NeedsPinocchio(MissingReader):
    """Pinocchio (`pip install 'tripfinger[hands]'`) is not installed."""


def _pin():
    try:
        import pinocchio
    except ModuleNotFoundError:
        raise NeedsPinocchio("reading URDF needs Pinocchio, which is not installed: "
                             "pip install 'tripfinger[hands]' (or: pip install pin)") from None
    return pinocchio


@functools.lru_cache(maxsize=8)
def robot(path: str, kind: str):
    """Pinocchio's model of a URDF file (`kind` "urdf", the word its errors use)."""
    pin = _pin()
    if not Path(path).is_file():
        raise ImportError_(f"{kind} file {path!r}: cannot be read (no such file)")
    try:
        return pin.buildModelFromUrdf(path)
    except (RuntimeError, ValueError) as exc:
        raise ImportError_(f"{kind} file {path!r}: {' '.join(str(exc).split())[:200]}") from None


def _axis(pin, jm, kind: str, name: str) -> tuple[float, float, float]:
    short = jm.shortname()
    if short in REVOLUTE:
        return REVOLUTE[short]
    if short == "JointModelRevoluteUnaligned":
        return tuple(float(x) for x in jm.extract().axis)  # type: ignore[return-value]
    what = "continuous" if "RUB" in short or "Unbounded" in short else (
        "prismatic" if "Prismatic" in short or short.startswith("JointModelP") else short)
    raise ImportError_(f"joint {name!r} is {what}; a finger has revolute joints only")


def _clean(v) -> tuple[float, ...]:
    """Numbers to 13 significant digits (a change of at most 5e-14 relative): Pinocchio's
    frame arithmetic (an inertia moved to the joint's origin and back, I_c + m c² − m c²)
    leaves ~1e-14 relative noise, below any robot description's precision; rounded, the file's
    decimals come back exactly (tests/test_import.py)."""
    return tuple(float(f"{float(x):.13g}") + 0.0 for x in np.ravel(v))


def _rpy(pin, R: np.ndarray) -> tuple[float, float, float]:
    if np.allclose(R, np.eye(3), rtol=0, atol=1e-15):
        return (0.0, 0.0, 0.0)
    return tuple(float(x) for x in pin.rpy.matrixToRpy(R))  # type: ignore[return-value]


def _frame(model, name: str, kind: str, where: str) -> int:
    if not model.existFrame(name):
        raise ImportError_(f"{where}: the {kind} file has no link {name!r}")
    return model.getFrameId(name)


def import_chain(path: str, kind: str, tip_link: str, base_link: str | None,
                 dome: tuple[float, float, float] | None, where: str) -> Chain:
    """The chain from `base_link` (default: the tree's root) to `tip_link`."""
    pin = _pin()
    model = robot(str(path), kind)
    tip = model.frames[_frame(model, tip_link, kind, where)]
    stop = 0
    if base_link is not None:
        stop = model.frames[_frame(model, base_link, kind, where)].parentJoint
    ids, j = [], tip.parentJoint
    while j != stop:
        if j == 0:
            raise ImportError_(f"{where}: link {base_link!r} is not above {tip_link!r}")
        ids.append(j)
        j = model.parents[j]
    ids.reverse()
    if not 1 <= len(ids) <= MAX_JOINTS:
        raise ImportError_(f"{where}: {len(ids)} joints from the base to {tip_link!r}; a "
                           f"finger has 1 to {MAX_JOINTS}")
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    root_M = data.oMi[stop] * model.jointPlacements[ids[0]]
    joints = []
    for k, i in enumerate(ids):
        name = model.names[i]
        M = model.jointPlacements[i]
        xyz, rpy = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) if k == 0 else (
            _clean(M.translation), _rpy(pin, M.rotation))
        inertia = model.inertias[i]
        I = np.array(inertia.inertia)
        joints.append(Joint(name, xyz, rpy, _axis(pin, model.joints[i], kind, name),  # type: ignore
                            Link(_clean([inertia.mass])[0], _clean(inertia.lever),
                                 tuple(_clean(r) for r in (I + I.T) / 2))))
    tip_at = _clean(tip.placement.translation)
    if dome is None:
        if np.linalg.norm(tip_at) < 1e-12:
            raise ImportError_(f"{where}: the tip link is at the last joint; give 'dome'")
        dome = tip_at  # type: ignore[assignment]
    return Chain(_clean(root_M.translation),  # type: ignore[arg-type]
                 _rpy(pin, root_M.rotation), tuple(joints), tip_at, dome)  # type: ignore
