"""The scene of Fig. 5: the hand and the object at one sample, projected by one camera.

The scene is projected orthographically by one `Camera` for the whole run (camera.py) and drawn
in 2-D with matplotlib (Agg, no pyplot), depth-sorted by the painter's algorithm: the object's
visible faces (its solid, solids.py, placed by x and R), each finger's links as segments between the joint
origins of `model.kinematics` (`points_<finger>`), each fingertip as the silhouette of a
hemisphere of radius r centred at x_0j, its dome along the dome axis (docs/model.md §12), and
each contact patch — the disc of radius √(2rΔr − Δr²) on the face around the contact centre —
as an outline (dashed where the face is turned away).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from scipy.spatial import ConvexHull

from .camera import Camera
from .figures import finger_colors
from .solids import FACES, solid
from ..run.modes import modes_at
from ..run.result import Result
from ..config.paramtypes import pack
from ..config.shapes import Superellipsoid


# The contact patch's outline by contact mode: black while sticking (rolling), orange while
# slipping, red once separated (Coulomb contact, docs/model.md §15).
PATCH_COLORS = {"stick": "black", "slip": "#e08000", "separated": "#c0392b"}


# Finger colours by the face the finger touches (the paper's index +X, middle +Y, thumb −Y).
BOX_COLOR = "#e0b060"


BOX_EDGE = "#6b4a10"


SIZE_PX = (480, 560)


DPI = 80


def hemisphere_outline(centre: np.ndarray, axis: np.ndarray, r: float, camera: Camera,
                       n: int = 24) -> np.ndarray:
    """Screen polygon of a hemisphere (centre, dome towards `axis`): the convex hull of
    points sampled on its dome and rim (a hemisphere is convex, so is its projection)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = []
    for ph in np.linspace(0, np.pi / 2, 7):
        ring = np.cos(ph) * (np.outer(np.cos(th), e1) + np.outer(np.sin(th), e2)) + np.sin(ph) * a
        pts.append(ring)
    pts = np.asarray(centre, float) + r * np.concatenate(pts)
    xy, _ = camera.project(pts)
    return xy[ConvexHull(xy).vertices]


def disc_outline(centre: np.ndarray, normal: np.ndarray, radius: float, camera: Camera,
                 n: int = 32) -> np.ndarray:
    """Screen polygon of a disc (a contact patch) of `radius` around `centre` in the plane
    with `normal`."""
    a = np.asarray(normal, float) / np.linalg.norm(normal)
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.asarray(centre, float) + radius * (np.outer(np.cos(th), e1)
                                                + np.outer(np.sin(th), e2))
    return camera.project(pts)[0]


@dataclass
class Pose:
    """What one frame draws, in world coordinates."""

    t: float
    corners: np.ndarray                       # the object's vertices, N × 3 (box: FACES order)
    faces: tuple[tuple[tuple[int, ...], np.ndarray], ...]  # vertex indices, outward normal
    links: dict[str, np.ndarray]              # finger → 4 × 3 (root, joint 2, joint 3, x_0j)
    radius: dict[str, float]
    normals: dict[str, np.ndarray]            # finger → outward normal of its face (world)
    delta_r: dict[str, float]                 # finger → penetration Δr_j
    # Coulomb contact (docs/model.md §15): finger → "stick", "slip" or "separated"; None:
    # rolling contacts (every one sticks)
    modes: dict[str, str] | None = None

    def contact(self, f: str) -> np.ndarray:
        """The contact centre x_0j − (r − Δr_j) n_j on the face (world)."""
        return self.links[f][-1] - (self.radius[f] - self.delta_r[f]) * self.normals[f]

    def patch_radius(self, f: str) -> float:
        """Radius √(2rΔr − Δr²) of the contact patch (docs/model.md §3)."""
        r, dr = self.radius[f], self.delta_r[f]
        return math.sqrt(max(2 * r * dr - dr * dr, 0.0))

    def rim_angle(self, f: str) -> float:
        """Degrees between the dome axis (link 3's direction) and the direction from the tip
        centre to the contact; past 90° the contact is beyond the hemisphere's rim."""
        axis = self.links[f][-1] - self.links[f][-2]
        c = float(axis @ -self.normals[f]) / float(np.linalg.norm(axis))
        return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def poses(res: Result, indices: list[int]) -> list[Pose]:
    """The poses at the given sample indices, from the trajectory and the generated
    kinematics (`points_<finger>`)."""
    model, params = res.model, res.params
    p = pack(params, model.manifest)
    X = res.x
    Rs = res.rotation()
    xs = res.state("object.x")
    body = solid(params)
    out = []
    for k in indices:
        kin = model.kinematics(X[k], p)
        links = {f: np.asarray(kin[f"points_{f}"]).T.copy() for f in model.fingers}
        R = Rs[k]
        out.append(Pose(float(res.t[k]), xs[k] + body.vertices @ R.T,
                        tuple((idx, R @ n) for idx, n in body.faces), links,
                        {f.name: f.r for f in params.hand},
                        contact_normals(model, params, X[k], p, R),
                        {f: float(np.ravel(res.output(f"delta_r_{f}")[k])[0])
                         for f in model.fingers},
                        None if res.contact is None else modes_at(model, res.y[k])))
    return out


def contact_normals(model: Any, params: Any, x: np.ndarray, p: np.ndarray,
                    R: np.ndarray) -> dict[str, np.ndarray]:
    """Each finger's outward contact normal (world) at state x: the face's, or on a smooth
    surface the normal at the contact (the generated grasp frame)."""
    if not isinstance(params.object.shape, Superellipsoid):
        return {f: R @ contact_normal(params, model, f) for f in model.fingers}
    frames = model.function("grasp").call({"x": x, "p": p})
    return {f: -np.asarray(frames[f"frame_{f}"])[:, 0] for f in model.fingers}


def contact_normal(params: Any, model: Any, finger: str) -> np.ndarray:
    """The outward unit normal, object frame, of the face `finger` touches: the box face the
    hand file names, or the finger's face_normal parameter on a polyhedral model."""
    f = params.finger(finger)
    if f.get("face_normal") is not None:
        return np.asarray(f.face_normal, float)
    face = next(m["face"] for m in model.manifest["fingers"] if m["name"] == finger)
    return face["sign"] * np.eye(3)["XYZ".index(face["normal"])]


class Scene:
    """One axes drawing poses from a fixed camera; `draw(pose)` updates its artists."""

    def __init__(self, ax: Axes, camera: Camera, model: Any, limits: tuple,
                 label: str = "", n_faces: int = len(FACES)) -> None:
        """The model's fingers, coloured by the face each touches (figures.finger_colors)."""
        fingers = finger_colors(model)
        tips = finger_colors(model, tips=True)
        self.ax, self.camera, self.fingers = ax, camera, list(fingers)
        ax.set_aspect("equal")
        ax.set_xlim(limits[0], limits[1])
        ax.set_ylim(limits[2], limits[3])
        ax.set_axis_off()
        self.faces = [ax.add_patch(Polygon(np.zeros((4, 2)), closed=True, fc=BOX_COLOR,
                                           ec=BOX_EDGE, lw=1.2)) for _ in range(n_faces)]
        self.links = {f: ax.plot([], [], "-o", color=c, lw=4, ms=4,
                                 solid_capstyle="round", label=f)[0] for f, c in fingers.items()}
        self.tips = {f: ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, fc=tips[f],
                                             ec=c, lw=1.0)) for f, c in fingers.items()}
        self.patches = {f: ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, fill=False,
                                                ec="black", lw=1.3, zorder=40))
                        for f in fingers}
        self.text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=11,
                            family="monospace")
        self.label = label
        ax.legend(handles=list(self.links.values()), loc="lower right", fontsize=8)

    def draw(self, pose: Pose) -> None:
        """Painter's order: fingers touching a hidden face, then the box's visible faces,
        then fingers touching a visible face; fingers among themselves by depth."""
        cam = self.camera
        _, _, towards = cam.basis()
        xy, _ = cam.project(pose.corners)
        centre = pose.corners.mean(axis=0)
        for patch, (idx, normal) in zip(self.faces, pose.faces):
            patch.set_xy(xy[list(idx)])
            patch.set_visible(float(normal @ towards) > 0)  # convex: a face seen from outside
            patch.set_zorder(10)
        for f in self.fingers:
            pts = pose.links[f]
            sxy, sd = cam.project(pts)
            front = float(pose.normals[f] @ towards) > 0
            # the last point is the tip centre (a finger has any number of links)
            z = (20 if front else 0) + 4 / (1 + math.exp(-100 * float(sd[-1] - centre @ towards)))
            self.links[f].set_data(sxy[:, 0], sxy[:, 1])
            self.links[f].set_zorder(z)
            self.tips[f].set_xy(hemisphere_outline(pts[-1], pts[-1] - pts[-2], pose.radius[f],
                                                   cam))
            self.tips[f].set_zorder(z + 0.5)
            self.patches[f].set_xy(disc_outline(pose.contact(f), pose.normals[f],
                                                pose.patch_radius(f), cam))
            self.patches[f].set_linestyle("-" if front else "--")
            mode = "stick" if pose.modes is None else pose.modes[f]
            self.patches[f].set_edgecolor(PATCH_COLORS[mode])   # slipping, separated marked
            self.patches[f].set_linewidth(1.3 if mode == "stick" else 2.5)
        moving = "" if pose.modes is None else "  ".join(
            f"{f} {m}" for f, m in pose.modes.items() if m != "stick")
        self.text.set_text(f"{self.label}t = {pose.t:6.3f} s" + (f"\n{moving}" if moving else ""))

    def pixel(self, point: np.ndarray, height: int) -> tuple[int, int]:
        """(row, column) of a world point in the rendered image of `height` pixels."""
        xy, _ = self.camera.project(point)
        disp = self.ax.transData.transform(xy)[0]
        return int(round(height - disp[1] - 0.5)), int(round(disp[0] - 0.5))


def limits(ps: list[Pose], camera: Camera, margin: float = 0.012) -> tuple:
    """Screen bounds covering every drawn point of every pose, with a margin [m]."""
    pts = np.concatenate([np.concatenate([p.corners, *p.links.values()]) for p in ps])
    xy, _ = camera.project(pts)
    lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return lo[0], hi[0], lo[1], hi[1]


def _figure(ncols: int = 1) -> Figure:
    w, h = SIZE_PX
    fig = Figure(figsize=(w * ncols / DPI, h / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99, wspace=0.02)
    return fig
