"""The hand as data: which fingers, their joint axes, links and faces (docs/model.md §1–§2).

Nothing here is symbolic. The derivation (kinematics, contact, equations) reads these
descriptions, so the two-finger model is the same code run with another `Hand`.
Numbers are Table I's, used only as the manifest's defaults: every one of them is a
run-time parameter of the generated functions.
"""
from __future__ import annotations

from dataclasses import dataclass

AXES = "xyz"


@dataclass(frozen=True)
class Face:
    """The object face a fingertip touches.

    `normal` is the object axis ("X" or "Y") of the face's outward normal, `sign` its
    direction (+1: +r_normal), `distance` the parameter naming the face's distance from the
    object's centre, and `tangents` the two object axes of the contact coordinates (11).
    """

    normal: str
    sign: int
    distance: str
    tangents: tuple[str, str]


@dataclass(frozen=True)
class Finger:
    """One serial finger.

    `joints[k]` lists the elementary rotation axes (of the moving frame) that come before
    link k+1; link k's frame is the product of every rotation up to and including group k.
    Links point along `link_axis` of their own frame. The tip hemisphere's centre x_0j is
    at the end of the last link.
    """

    name: str
    joints: tuple[tuple[str, ...], ...]
    link_axis: str
    face: Face
    root: tuple[float, float, float]
    q0: tuple[float, ...]

    @property
    def dof(self) -> int:
        return sum(len(g) for g in self.joints)

    @property
    def n_links(self) -> int:
        return len(self.joints)


INDEX = Finger(
    name="index",
    joints=(("x", "y"), ("y",), ("y",)),
    link_axis="x",
    face=Face(normal="X", sign=+1, distance="D_i", tangents=("Y", "Z")),
    root=(0.0148, 0.0188, 0.0),
    q0=(0.0, -0.91, -0.83, -0.25),
)
MIDDLE = Finger(
    name="middle",
    joints=(("y", "x"), ("x",), ("x",)),
    link_axis="y",
    face=Face(normal="Y", sign=+1, distance="W_m", tangents=("X", "Z")),
    root=(0.0, 0.0376, 0.0),
    q0=(0.0, 1.09, 0.95, -0.35),
)
THUMB = Finger(
    name="thumb",
    joints=(("z", "y", "x"), ("x",), ("x",)),
    link_axis="y",
    face=Face(normal="Y", sign=-1, distance="W_t", tangents=("X", "Z")),
    root=(0.0, 0.0, 0.0),
    q0=(0.0, 0.0, 2.05, -0.95, -0.35),
)


@dataclass(frozen=True)
class Hand:
    """A set of fingers and the controller family that drives them.

    `controller` is "triple" (the paper's (1), (32)–(34) with the adaptive N̂_j) or
    "pair" (the two-finger blind grasping of docs/model.md §9, no adaptive term).
    """

    name: str
    fingers: tuple[Finger, ...]
    controller: str


THREE_FINGERS = Hand("three_finger", (INDEX, MIDDLE, THUMB), controller="triple")
TWO_FINGERS = Hand("two_finger", (MIDDLE, THUMB), controller="pair")
HANDS = {h.name: h for h in (THREE_FINGERS, TWO_FINGERS)}

# Table I (and docs/model.md §1, §6), the defaults written into each manifest.
LINK_LENGTHS = (0.05, 0.03, 0.02)
LINK_MASS_CENTRES = (0.025, 0.015, 0.010)
LINK_MASSES = (0.05, 0.03, 0.02)
# Table I's diag(a, a, c): c is about the link's own long axis.
LINK_INERTIA_AC = ((1.04e-5, 0.06e-5), (2.25e-6, 0.38e-6), (0.67e-6, 0.25e-6))
TIP_RADIUS = 0.010
STIFFNESS = 3.0e5
XI_COEFF = 500.0
ETA_COEFF = 0.1
JOINT_DAMPING = {4: (1.5e-3, 1.5e-3, 1.0e-3, 0.8e-3), 5: (1.5e-3, 1.5e-3, 1.5e-3, 1.0e-3, 0.8e-3)}
GAMMA_N = 1.0e-4
OBJECT = {
    "D_i": 0.0175, "d": 0.0175, "W_m": 0.01, "W_t": 0.01, "h": 0.035, "m": 0.05,
    "I": (6.8e-6, 1.02e-5, 6.8e-6),
}
OBJECT_X0 = (0.005, 0.025, 0.085)
F_D = 1.0
ALPHA = 100.0


def link_inertia_default(finger: Finger, k: int) -> list[list[float]]:
    """Table I's centroidal inertia of link k, in the link's frame (docs/model.md §1)."""
    a, c = LINK_INERTIA_AC[k]
    diag = [a, a, a]
    diag[AXES.index(finger.link_axis)] = c
    return [[diag[i] if i == j else 0.0 for j in range(3)] for i in range(3)]
