"""A hand's fingers as MJCF (`tripfinger hand export --mjcf`).

Each finger is a nest of bodies under the world body: `<finger>_base` at the finger's root
pose, one body per link holding its hinge joint and its <inertial> (centre of mass, mass,
principal moments and the inertial frame's quaternion, or the full tensor), and an empty body
`<finger>_tip` at the tip-sphere centre. MuJoCo refuses a moving body without mass, so a
massless link (the paper's two-axis joints: a link of zero length between two axes) shares
the body of the link after it, the next joint at its anchor in that body (MuJoCo turns a
body about its joints' anchors one after the other, which is the chain's composition when
the next joint's origin is not rotated). Numbers are written with repr(), so MuJoCo reads the
hand file's floats back exactly; derive/mjcf_import.py reads the file.
"""
from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .chain import Chain, Link, _rpy_np
from .hand import Hand
from .handfile import finger_chain


class ExportError(ValueError):
    """A chain MJCF cannot hold (one line)."""


def _num(v) -> str:
    return " ".join(repr(float(x) + 0.0) for x in v)


def rpy_quat(rpy) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of URDF's R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(rpy[0] / 2), math.sin(rpy[0] / 2)
    cp, sp = math.cos(rpy[1] / 2), math.sin(rpy[1] / 2)
    cy, sy = math.cos(rpy[2] / 2), math.sin(rpy[2] / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _pose(xyz, rpy) -> str:
    out = f'pos="{_num(xyz)}"'
    return out + (f' quat="{_num(rpy_quat(rpy))}"' if any(rpy) else "")


def _massless(link: Link) -> bool:
    return link.mass == 0 and not any(x for r in link.inertia for x in r)


def inertial(link: Link, at) -> str:
    """The <inertial> of a link whose frame is at `at` in its body."""
    pos = _num(np.asarray(at, float) + np.asarray(link.com, float))
    I = np.array(link.inertia, float)
    if not np.any(I - np.diag(np.diag(I))):
        q = f' quat="{_num(rpy_quat(link.inertia_rpy))}"' if any(link.inertia_rpy) else ""
        return (f'<inertial pos="{pos}"{q} mass="{float(link.mass)!r}" '
                f'diaginertia="{_num(np.diag(I))}"/>')
    R = _rpy_np(link.inertia_rpy)
    J = R @ I @ R.T
    six = (J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])
    return f'<inertial pos="{pos}" mass="{float(link.mass)!r}" fullinertia="{_num(six)}"/>'


def _bodies(name: str, chain: Chain) -> list[list[int]]:
    """The chain's joints grouped into MJCF bodies: a massless link joins the next one."""
    groups: list[list[int]] = [[]]
    for k, j in enumerate(chain.joints):
        if groups[-1] and any(j.rpy):
            raise ExportError(f"finger {name!r}: link {k} is massless and joint "
                              f"{j.name!r} is rotated from it; MuJoCo needs mass on a moving "
                              "body")
        groups[-1].append(k)
        if not _massless(j.link):
            groups.append([])
    if groups[-1]:
        raise ExportError(f"finger {name!r}: its last link is massless; MuJoCo needs mass on "
                          "a moving body")
    return groups[:-1]


def finger_mjcf(name: str, chain: Chain) -> list[str]:
    """The bodies of one finger, from its root to its tip."""
    out = [f'    <body name={quoteattr(name + "_base")} {_pose(chain.root, chain.root_rpy)}>']
    at = np.zeros(3)            # the last joint's anchor in the enclosing body
    depth = 2
    for g in _bodies(name, chain):
        first = chain.joints[g[0]]
        depth += 1
        pad = "  " * depth
        out.append(f'{pad}<body name={quoteattr(f"{name}_link{g[-1] + 1}")} '
                   f'{_pose(at + np.asarray(first.xyz, float), first.rpy)}>')
        at = np.zeros(3)
        for k in g:
            j = chain.joints[k]
            if k != g[0]:
                at = at + np.asarray(j.xyz, float)
            out.append(f'{pad}  <joint name={quoteattr(f"{name}_{j.name}")} type="hinge" '
                       f'pos="{_num(at)}" axis="{_num(j.axis)}"/>')
        out.append(f"{pad}  {inertial(chain.joints[g[-1]].link, at)}")
    pad = "  " * (depth + 1)
    out.append(f'{pad}<body name={quoteattr(name + "_tip")} '
               f'pos="{_num(at + np.asarray(chain.tip, float))}"/>')
    out += ["  " * d + "</body>" for d in range(depth, 1, -1)]
    return out


def hand_mjcf(hand: Hand) -> str:
    """The MJCF of every finger of `hand` (the object and the contacts are not in it)."""
    lines = [f"<!-- {hand.name}: written by `tripfinger hand export --mjcf` from its hand file."
             " Fingertip radii, stiffness, gains and faces are the hand file's, not MJCF's. -->",
             f"<mujoco model={quoteattr(hand.name)}>",
             '  <compiler angle="radian" autolimits="true"/>', "  <worldbody>"]
    for f in hand.fingers:
        lines += finger_mjcf(f.name, finger_chain(f))
    return "\n".join(lines + ["  </worldbody>", "</mujoco>"]) + "\n"
