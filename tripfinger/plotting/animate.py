"""Fig. 5 as pictures: the frames of an animation, the GIF and MP4 written from them, and the
still of the initial and final poses (the scene itself: tripfinger/plotting/scene.py).

The animation is a GIF (Pillow), and also an MP4 where ffmpeg is installed; the still shows
the initial and final poses side by side from the same viewpoint, with view-plane axes in mm,
a 10 mm scale bar, the world axes at O and each contact's angle from its dome axis, in the
format and resolution of a `figures.FigureOutput`. Each writer is a function of a temporary
path, so that whoever owns the folder (tripfinger/commands/animate_command.py) writes it
atomically.
"""
from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..base.atomic import atomic_write
from ..run.result import Result
from .figures import FigureOutput
from .camera import Camera, auto_camera
from .scene import Pose, Scene, _figure, limits, poses
from .solids import partial


GIF = "fig5_animation.gif"
MP4 = "fig5_animation.mp4"
STILL_STEM = "fig5_poses"
STILL = STILL_STEM + ".png"
MAX_FRAMES = 100
# How a file is written: save(path, writer) calls writer(tmp) and puts tmp at path.
Saver = Callable[[Path, Callable[[Path], Any]], Path]


def frame_indices(n: int, every: int | None = None, max_frames: int = MAX_FRAMES,
                  t: np.ndarray | None = None, speed: np.ndarray | None = None) -> list[int]:
    """The samples drawn, always the first and the last. With `every`, every `every`-th. Else
    at most `max_frames`, evenly spaced in s = ½·t/T + ½·∫|v|dt / ∫₀ᵀ|v|dt when `t` and
    `speed` are given — half the frames follow the clock, half the motion — so a fast
    transient (Table I moves most in its first 0.3 s) gets frames in proportion to how much
    happens in it, and the slow tail still advances; evenly in time without them."""
    if n <= 0:
        return []
    if every or t is None or speed is None or n <= max_frames:
        k = every if every else max(1, math.ceil((n - 1) / max(1, max_frames - 1)))
        idx = list(range(0, n, k))
        if idx[-1] != n - 1:
            idx.append(n - 1)
        return idx
    t = np.asarray(t, float)
    v = np.nan_to_num(np.asarray(speed, float).ravel())
    clock = (t - t[0]) / max(t[-1] - t[0], np.finfo(float).tiny)
    moved = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    s = 0.5 * clock + (0.5 * moved / moved[-1] if moved[-1] > 0 else 0.5 * clock)
    idx = np.searchsorted(s, np.linspace(0.0, s[-1], max_frames), side="left")
    return sorted(set(np.clip(idx, 0, n - 1).tolist()) | {0, n - 1})


def render_frames(res: Result, indices: list[int], camera: Camera | None = None
                  ) -> tuple[list[np.ndarray], "Scene", list[Pose]]:
    """RGB images (H × W × 3, uint8) of the given samples; also the scene and poses drawn."""
    ps = poses(res, indices)
    camera = camera or auto_camera([ps[0], ps[-1]])
    fig = _figure()
    scene = Scene(fig.add_subplot(1, 1, 1), camera, res.model, limits(ps, camera),
                  n_faces=len(ps[0].faces))
    frames = []
    for pose in ps:
        scene.draw(pose)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy())
    return frames, scene, ps


SCALE_BAR = 0.010   # m


def annotate(scene: Scene, pose: Pose) -> None:
    """Make a still readable on paper: view-plane axes in mm, a 10 mm scale bar, the world
    axes drawn at O, and each contact's angle from its dome axis."""
    from matplotlib.ticker import FuncFormatter
    ax, cam = scene.ax, scene.camera
    ax.set_axis_on()
    mm = FuncFormatter(lambda v, _: f"{1e3 * v:.0f}")
    ax.xaxis.set_major_formatter(mm)
    ax.yaxis.set_major_formatter(mm)
    ax.set_xlabel("view plane, horizontal [mm]", fontsize=8)
    ax.set_ylabel("view plane, vertical [mm]", fontsize=8)
    ax.tick_params(labelsize=7)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    bx, by = x0 + 0.06 * (x1 - x0), y0 + 0.05 * (y1 - y0)
    ax.plot([bx, bx + SCALE_BAR], [by, by], color="black", lw=3, solid_capstyle="butt",
            zorder=50)
    ax.text(bx + SCALE_BAR / 2, by + 0.012 * (y1 - y0), "10 mm", ha="center", va="bottom",
            fontsize=8, zorder=50)
    (o,), _ = cam.project(np.zeros(3))
    for k, name in enumerate("XYZ"):
        (tip,), _ = cam.project(0.012 * np.eye(3)[k])
        ax.annotate("", xy=tip, xytext=o, zorder=45,
                    arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 1})
        ax.text(*tip, name, fontsize=7, color="0.3", zorder=45)
    lines = [f"{f}: contact {pose.rim_angle(f):.0f}° from dome axis"
             + (" (past the rim)" if pose.rim_angle(f) > 90 else "") for f in scene.fingers]
    ax.set_title("\n".join(lines), fontsize=7, loc="left")


def still(res: Result, path: str | Path, camera: Camera | None = None,
          figures: FigureOutput | None = None, save: Saver = atomic_write) -> tuple[Path, list]:
    """The initial and final poses side by side, one camera and one scale, written by
    `save(path, writer)`."""
    figures = figures or FigureOutput()
    ps = poses(res, [0, len(res.t) - 1])
    camera = camera or auto_camera(ps)
    lim = limits(ps, camera)
    fig = _figure(2)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.07, top=0.92, wspace=0.12)
    scenes = []
    for i, (pose, label) in enumerate(zip(ps, ("initial  ", "final  "))):
        sc = Scene(fig.add_subplot(1, 2, i + 1), camera, res.model, lim, label,
                   n_faces=len(pose.faces))
        sc.draw(pose)
        annotate(sc, pose)
        scenes.append(sc)
    if partial(res.params):
        fig.text(0.5, 0.005, "object: only the faces the fingers touch (the configuration "
                 "gives no polyhedron, so the model's default faces were used)",
                 ha="center", va="bottom", fontsize=7, color="0.3")
    out = save(path, lambda tmp: fig.savefig(tmp, format=figures.format, dpi=figures.dpi))
    return out, scenes


def write_gif(frames: list[np.ndarray], path: str | Path, fps: float,
              save: Saver = atomic_write) -> Path:
    from PIL import Image
    # A 64-colour palette per frame keeps a 100-frame GIF to a few hundred kB.
    imgs = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
            for f in frames]
    duration = max(20, int(round(1000 / fps)))
    return save(path, lambda tmp: imgs[0].save(
        tmp, format="GIF", save_all=True, append_images=imgs[1:], duration=duration, loop=0))


def write_mp4(frames: list[np.ndarray], path: str | Path, fps: float, ffmpeg: str,
              save: Saver = atomic_write) -> Path:
    """H.264 MP4 by piping raw RGB frames to ffmpeg (frame sizes are even)."""
    h, w, _ = frames[0].shape

    def writer(tmp: Path) -> None:
        cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an", "-pix_fmt", "yuv420p",
               "-vcodec", "libx264", "-f", "mp4", str(tmp)]
        proc = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames),
                              capture_output=True)
        if proc.returncode != 0:
            raise RuntimeError(f"ffmpeg failed: {proc.stderr.decode(errors='replace')[:500]}")
    return save(path, writer)


