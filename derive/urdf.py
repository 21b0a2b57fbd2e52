"""A hand's fingers as URDF (`tripfinger hand export --urdf`).

Each finger is a chain from the world link: a fixed joint `<finger>_root` at the finger's root
pose, then one revolute joint per chain joint (origin xyz/rpy, axis) carrying a link whose
<inertial> holds the mass, the centre of mass and the inertia (its <origin rpy> the inertial
frame), and a fixed joint to a massless link `<finger>_tip` at the tip-sphere centre. A
format-1 finger is written from its default parameters (derive/handfile.py's chain). The
numbers are written with repr(), so a reader gets the hand file's floats back exactly.
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

from .chain import Chain
from .hand import Hand
from .handfile import finger_chain

WORLD = "world"
# URDF requires limits on a revolute joint; the derivation has none (the joints are free).
LIMIT = '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" ' \
        'velocity="1000"/>'


def _num(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _origin(xyz, rpy) -> str:
    return f'<origin xyz="{_num(xyz)}" rpy="{_num(rpy)}"/>'


def tip_link(finger: str) -> str:
    """The URDF link at finger `finger`'s tip-sphere centre."""
    return f"{finger}_tip"


def base_link(finger: str) -> str:
    """The URDF link at finger `finger`'s root (its chain starts here)."""
    return f"{finger}_base"


def finger_urdf(name: str, chain: Chain) -> list[str]:
    """The joints and links of one finger, from the world link to its tip link."""
    out = [f'  <joint name={quoteattr(name + "_root")} type="fixed">',
           f'    <parent link="{WORLD}"/><child link={quoteattr(base_link(name))}/>',
           f"    {_origin(chain.root, chain.root_rpy)}", "  </joint>",
           f"  <link name={quoteattr(base_link(name))}/>"]
    parent = base_link(name)
    for k, j in enumerate(chain.joints):
        child = f"{name}_link{k + 1}"
        lk = j.link
        I = lk.inertia
        out += [f'  <joint name={quoteattr(f"{name}_{j.name}")} type="revolute">',
                f"    <parent link={quoteattr(parent)}/><child link={quoteattr(child)}/>",
                f"    {_origin(j.xyz, j.rpy)}", f'    <axis xyz="{_num(j.axis)}"/>',
                f"    {LIMIT}", "  </joint>",
                f"  <link name={quoteattr(child)}>", "    <inertial>",
                f"      {_origin(lk.com, lk.inertia_rpy)}",
                f'      <mass value="{float(lk.mass)!r}"/>',
                f'      <inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" '
                f'iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>',
                "    </inertial>", "  </link>"]
        parent = child
    out += [f'  <joint name={quoteattr(name + "_tip_joint")} type="fixed">',
            f"    <parent link={quoteattr(parent)}/><child link={quoteattr(tip_link(name))}/>",
            f"    {_origin(chain.tip, (0.0, 0.0, 0.0))}", "  </joint>",
            f"  <link name={quoteattr(tip_link(name))}/>"]
    return out


def hand_urdf(hand: Hand) -> str:
    """The URDF of every finger of `hand` (the object and the contacts are not URDF's)."""
    lines = ['<?xml version="1.0"?>',
             f"<!-- {hand.name}: written by `tripfinger hand export --urdf` from its hand file."
             " Fingertip radii, stiffness, gains and faces are the hand file's, not URDF's. -->",
             f"<robot name={quoteattr(hand.name)}>", f'  <link name="{WORLD}"/>']
    for f in hand.fingers:
        lines += finger_urdf(f.name, finger_chain(f))
    return "\n".join(lines + ["</robot>"]) + "\n"
