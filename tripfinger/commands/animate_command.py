"""`tripfinger animate DIR`: Fig. 5 for a result folder, written into it under its lock (the
pictures themselves: tripfinger/plotting/animate.py). Only the result folder is read:
trajectory.h5 holds the parameters of the run."""
from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path
from typing import Any

from ..base.errors import ConfigError
from ..plotting.animate import (GIF, MP4, STILL_STEM, frame_indices, render_frames, still,
                                write_gif, write_mp4)
from ..plotting.figures import FigureOutput, from_args
from ..plotting.camera import Camera, auto_camera, parse_view
from ..plotting.scene import poses
from ..run.result import Result
from ..storage.resultdir import add_file, locked
from ..storage.results import load
from .arguments import PROG, common_options, figure_options
from .arguments import positive_int as _positive_int


def animate(folder: str | Path, fps: float = 20.0, every: int | None = None,
            camera: Camera | None = None, mp4: bool | None = None,
            figures: FigureOutput | None = None) -> dict:
    """Write Fig. 5 for a result folder: GIF (+ MP4 if ffmpeg), and the still (in the format
    and resolution of `figures`; the animation's frames are SIZE_PX pixels), from `camera`
    or, by default, the automatic view (auto_camera). Returns {"gif", "mp4" (or None),
    "mp4_error" (or None), "still", "frames", "indices", "camera"}."""
    figures = figures or FigureOutput()
    if not fps > 0 or not math.isfinite(fps):
        raise ConfigError(f"--fps = {fps!r}: must be a positive number")
    if every is not None and every < 1:
        raise ConfigError(f"--every = {every!r}: must be >= 1")
    folder = Path(folder)
    with locked(folder):  # the folder cannot be replaced while its figures are drawn
        return _animate(load(folder), folder, fps, every, camera, mp4, figures)


def _animate(res: Result, folder: Path, fps: float, every: int | None, camera: Camera | None,
             mp4: bool | None, figures: FigureOutput) -> dict:
    if len(res.t) == 0:
        raise ConfigError(f"{str(folder)!r}: the trajectory has no samples to draw")
    idx = frame_indices(len(res.t), every, t=res.t, speed=res.speed)
    camera = camera or auto_camera(poses(res, [0, len(res.t) - 1]))
    frames, _, _ = render_frames(res, idx, camera)
    out = {"gif": write_gif(frames, folder / GIF, fps, save=add_file), "mp4": None, "frames": len(frames),
           "indices": idx, "camera": camera}
    ffmpeg = shutil.which("ffmpeg") if mp4 is None or mp4 else None
    out["mp4_error"] = None
    if ffmpeg:
        try:
            out["mp4"] = write_mp4(frames, folder / MP4, fps, ffmpeg, save=add_file)
        except (OSError, RuntimeError) as exc:  # the GIF stands; say why there is no MP4
            out["mp4_error"] = " ".join(str(exc).split())
    out["still"] = still(res, folder / figures.name(STILL_STEM), camera, figures, save=add_file)[0]
    return out


def cmd_animate(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if not folder.is_dir():
        raise ConfigError(f"{str(folder)!r}: no such result folder")
    camera = parse_view(args.view) if args.view is not None else None
    out = animate(folder, fps=args.fps, every=args.every, camera=camera,
                  figures=from_args(args))
    if out["mp4_error"]:
        print(f"{PROG}: warning: no MP4 ({out['mp4_error']}); the GIF is written",
              file=sys.stderr)
    if not args.quiet:
        names = [p.name for p in (out["gif"], out["mp4"], out["still"]) if p is not None]
        cam = out["camera"]
        print(f"{folder}/: {out['frames']} frames, view {cam.elevation:g},{cam.azimuth:g} "
              "(--view ELEV,AZIM); wrote " + " ".join(names))
    return 0


def register(sub: Any) -> None:
    """Add `tripfinger animate DIR`."""
    a = sub.add_parser(
        "animate", parents=[common_options(), figure_options()],
        help="draw Fig. 5 from a result folder",
        description="Fig. 5: an animation (GIF; MP4 too where ffmpeg is installed) of the "
        "fingers and the box, with a time stamp, and a still of the initial and final poses "
        "from the same viewpoint. Reads only the result folder.")
    a.add_argument("dir", metavar="DIR", help="a result folder written by `tripfinger simulate`")
    a.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    a.add_argument("--every", type=_positive_int, metavar="K",
                   help="draw every K-th sample (default: at most 100 frames, spaced half by "
                   "time and half by motion, so a fast transient gets its share)")
    a.add_argument("--view", metavar="ELEV,AZIM", help="camera elevation and azimuth in "
                   "degrees (azimuth from +X towards +Y; default: a view that hides no "
                   "fingertip behind the object)")
    a.set_defaults(func=cmd_animate)
