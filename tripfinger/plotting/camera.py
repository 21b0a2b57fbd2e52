"""The camera of the scene: an orthographic view from azimuth and elevation (`--view ELEV,AZIM`),
and the automatic choice of the view that hides no fingertip behind the object (auto_camera)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

from ..base.errors import ConfigError

@dataclass(frozen=True)
class Camera:
    """Orthographic view from azimuth/elevation (degrees; azimuth from +X towards +Y)."""

    azimuth: float = -35.0
    elevation: float = 22.0

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, towards-camera) unit vectors in world coordinates."""
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        u = np.array([-math.sin(az), math.cos(az), 0.0])
        return u, np.cross(d, u), d

    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Screen coordinates (N × 2, metres) and depth (N, larger = nearer the camera)."""
        u, v, d = self.basis()
        pts = np.atleast_2d(np.asarray(pts, dtype=float))
        return np.stack([pts @ u, pts @ v], axis=1), pts @ d


def parse_view(text: str) -> Camera:
    """`--view ELEV,AZIM` (degrees) as a Camera; one line for anything else."""
    parts = text.split(",")
    try:
        elev, azim = (float(v) for v in parts)
    except ValueError:
        raise ConfigError(f"--view = {text!r}: expected ELEV,AZIM in degrees, e.g. 22,-35") \
            from None
    if not (math.isfinite(elev) and math.isfinite(azim)) or not -90 <= elev <= 90:
        raise ConfigError(f"--view = {text!r}: the elevation must be within [-90, 90] degrees "
                          "and both numbers finite")
    return Camera(azimuth=azim, elevation=elev)


# Candidate views for the automatic camera: every 15° of azimuth at three elevations.
VIEW_AZIMUTHS = tuple(range(-180, 180, 15))


VIEW_ELEVATIONS = (22.0, 40.0, 10.0)


def hidden(points: np.ndarray, vertices: np.ndarray, towards: np.ndarray) -> np.ndarray:
    """Which points the object hides from a camera looking along −`towards`: those whose ray
    to the camera, p + s·towards (s > 0), enters the convex hull of `vertices`."""
    hull = ConvexHull(vertices)
    n, c = hull.equations[:, :3], hull.equations[:, 3]     # inside: n·x + c ≤ 0
    a = points @ n.T + c                                     # (points × faces)
    b = n @ towards                                          # the ray's rate per face
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -a / b
    # faces the ray leaves through bound s from above, faces it enters through from below
    upper = np.where(b > 0, s, np.where((b == 0) & (a > 0), -np.inf, np.inf)).min(axis=1)
    lower = np.maximum(np.where(b < 0, s, -np.inf).max(axis=1), 0.0)
    return lower < upper


def auto_camera(ps: list[Any]) -> Camera:
    """A view that shows every finger: the candidate view hiding the fewest fingertip centres,
    then the fewest joints, over the given poses (the first and last of a run), the nearest to
    the classic view (Camera()) among equals. The object's convex hull is the occluder, so a
    finger is seen beside or in front of the object, never through it. Each pose (scene.Pose)
    gives `.links` (per finger, its joint points, the fingertip centre last) and `.corners`."""
    base = Camera()
    best: tuple | None = None
    for el in VIEW_ELEVATIONS:
        for az in VIEW_AZIMUTHS:
            cam = Camera(azimuth=float(az), elevation=el)
            towards = cam.basis()[2]
            tips = joints = 0
            for pose in ps:
                for pts in pose.links.values():
                    h = hidden(pts, pose.corners, towards)
                    tips += int(h[-1])
                    joints += int(h[:-1].sum())
            turn = abs((az - base.azimuth + 180) % 360 - 180) + abs(el - base.elevation)
            score = (tips, joints, turn)
            if best is None or score < best[0]:
                best = (score, cam)
    return best[1]
