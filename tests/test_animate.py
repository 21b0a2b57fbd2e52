"""`tripfinger animate`: Fig. 5 from a result folder — frame count, and the box and the
fingertips drawn where the trajectory puts them (the geometry is rebuilt here from the
stored state and outputs, not from the animation's own code)."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from scipy.integrate import trapezoid

from tripfinger.plotting import camera as tf_camera
from tripfinger.plotting import scene as tf_scene
from tripfinger.plotting import solids as tf_solids
from tripfinger.plotting import animate, figures
from tripfinger.commands import cli
from tripfinger import from_dict, table1
from tripfinger.storage import results
from tripfinger import simulate
from tripfinger.base.errors import ConfigError

T_END = 1.0
EVERY = 50


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A 1 s Table I run with the far (−X) face moved out to d = 25 mm: the drawn box must
    follow the parameters stored in the folder, not Table I's."""
    out = tmp_path_factory.mktemp("anim") / "run"
    rc = cli.main(["simulate", "--t-end", str(T_END), "--set", "object.d=0.025", "--out",
                   str(out), "-q"])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def animated(run_dir):
    rc = cli.main(["animate", str(run_dir), "--every", str(EVERY), "-q"])
    assert rc == 0
    return run_dir


def _R(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _expected(res, k: int) -> dict:
    """Box corners and fingertip centres at sample k from the state and the contact outputs:
    x_0j = x + R·(offset in the object frame), with (docs/model.md §3)
    index (D_i + r − Δr_i, Y_i, Z_i), middle (X_m, W_m + r − Δr_m, Z_m),
    thumb (X_t, −(W_t + r − Δr_t), Z_t)."""
    o = res.params.object.shape
    x = res.state("object.x")[k]
    R = _R(res.state("object.quat")[k])
    out = {"corners": {}, "tips": {}}
    for sx, X in ((-1, -o.d), (1, o.D_i)):
        for sy, Y in ((-1, -o.W_t), (1, o.W_m)):
            for sz, Z in ((-1, -o.h / 2), (1, o.h / 2)):
                out["corners"][(sx, sy, sz)] = x + R @ np.array([X, Y, Z])
    r = {f.name: f.r for f in res.params.hand}
    g = lambda n: float(res.output(n)[k])  # noqa: E731
    local = {
        "index": [o.D_i + r["index"] - g("delta_r_index"), g("Y_index"), g("Z_index")],
        "middle": [g("X_middle"), o.W_m + r["middle"] - g("delta_r_middle"), g("Z_middle")],
        "thumb": [g("X_thumb"), -(o.W_t + r["thumb"] - g("delta_r_thumb")), g("Z_thumb")],
    }
    out["tips"] = {f: x + R @ np.array(v) for f, v in local.items()}
    out["normals"] = {"index": R[:, 0], "middle": R[:, 1], "thumb": -R[:, 1]}
    return out


def test_writes_the_animation_and_the_still(animated):
    res = results.load(animated)
    n = len(res.t)
    assert n == round(T_END / 1e-3) + 1
    expected_frames = len(range(0, n, EVERY)) + (0 if (n - 1) % EVERY == 0 else 1)
    with Image.open(animated / animate.GIF) as gif:
        assert gif.n_frames == expected_frames == 21
        assert gif.info["duration"] == 50  # 20 fps
        size = gif.size
    with Image.open(animated / animate.STILL) as still:
        assert still.format == "PNG"
        # two poses, one scale: twice the frame's width at the still's resolution
        scale = figures.DEFAULT_DPI / tf_scene.DPI
        assert still.size == (round(2 * size[0] * scale), round(size[1] * scale))
    assert not list(animated.glob(".*"))


def test_default_frame_count_is_bounded(run_dir, tmp_path):
    folder = tmp_path / "copy"
    folder.mkdir()
    shutil.copy(run_dir / "trajectory.h5", folder)  # animate needs the trajectory only
    assert cli.main(["animate", str(folder), "-q"]) == 0
    with Image.open(folder / animate.GIF) as gif:
        assert 50 <= gif.n_frames <= 100


@pytest.mark.parametrize("k", [0, 500, 1000])
def test_box_and_tips_are_drawn_where_the_trajectory_puts_them(run_dir, k):
    res = results.load(run_dir)
    exp = _expected(res, k)
    frames, scene, ps = animate.render_frames(res, [k])
    cam = scene.camera
    pose = ps[0]
    # the box: every corner, d = 25 mm from the stored parameters (Table I has 17.5 mm)
    assert res.params.object.shape.d == 0.025
    for i, c in enumerate(pose.corners):
        key = (1 if i & 1 else -1, 1 if i & 2 else -1, 1 if i & 4 else -1)
        np.testing.assert_allclose(c, exp["corners"][key], rtol=0, atol=1e-12)
    drawn = [p for p in scene.faces if p.get_visible()]
    assert len(drawn) == 3  # a box seen from a general direction shows three faces
    corner_xy, _ = cam.project(np.array(list(exp["corners"].values())))
    for patch in drawn:
        for v in patch.get_xy()[:4]:
            assert np.min(np.linalg.norm(corner_xy - v, axis=1)) < 1e-12
    # the fingertips: each link chain ends at the tip centre; the tip outline is a
    # hemisphere of radius r around it (its silhouette reaches r from the centre)
    for f, tip in exp["tips"].items():
        (txy,), _ = cam.project(tip)
        line = scene.links[f].get_xydata()
        np.testing.assert_allclose(line[-1], txy, rtol=0, atol=1e-9)
        outline = scene.tips[f].get_xy()
        dist = np.linalg.norm(outline - txy, axis=1)
        r = res.params.finger(f).r
        assert dist.max() == pytest.approx(r, rel=1e-3) and dist.max() <= r * (1 + 1e-9)
        np.testing.assert_allclose(line[0], cam.project(res.params.finger(f).root)[0][0],
                                   atol=1e-12)


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])


def test_gif_pixels_show_the_box_and_the_tips(animated):
    """In the GIF's first and last frames, the projected top-face centre has the box's
    colour and the projected centre of every fingertip in front of the box has its tip
    colour (fingers on faces turned away from the camera are hidden by the box)."""
    res = results.load(animated)
    n = len(res.t)
    idx = animate.frame_indices(n, EVERY)
    _, scene, _ = animate.render_frames(res, idx)  # the GIF's frames, so the GIF's scale
    _, _, towards = scene.camera.basis()
    with Image.open(animated / animate.GIF) as gif:
        for frame_no in (0, len(idx) - 1):
            gif.seek(frame_no)
            img = np.asarray(gif.convert("RGB")).astype(int)
            exp = _expected(res, idx[frame_no])
            top = np.mean([c for key, c in exp["corners"].items() if key[2] == 1], axis=0)
            row, col = scene.pixel(top, img.shape[0])
            assert np.abs(img[row, col] - _rgb(tf_scene.BOX_COLOR)).max() <= 24
            shown = [f for f in exp["tips"] if exp["normals"][f] @ towards > 0]
            assert set(shown) == {"index", "thumb"}
            for f in shown:
                row, col = scene.pixel(exp["tips"][f], img.shape[0])
                tip = figures.finger_colors(res.model, tips=True)[f]
                assert np.abs(img[row, col] - _rgb(tip)).max() <= 24, f
            # and a point well away from everything is background
            assert (img[2, img.shape[1] - 3] >= 245).all()


def test_bad_animate_input(tmp_path, capsys):
    assert cli.main(["animate", str(tmp_path / "missing")]) == 2
    assert cli.main(["animate", str(tmp_path)]) == 2  # a folder with no trajectory.h5
    assert cli.main(["animate", str(tmp_path), "--fps", "0"]) == 2
    assert cli.main(["animate", str(tmp_path), "--every", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(e.startswith("tripfinger: error:") for e in err)
    assert "no such result folder" in err[0] and "trajectory.h5" in err[1]
    assert "--fps" in err[2] and "--every" in err[3]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not installed")
def test_mp4_where_ffmpeg_exists(animated):
    assert (animated / animate.MP4).stat().st_size > 1000


def _fake_ffmpeg(folder, body: str) -> None:
    exe = folder / "ffmpeg"
    exe.write_text("#!/bin/sh\n" + body)
    exe.chmod(0o755)


def test_mp4_frames_are_piped_to_ffmpeg(run_dir, tmp_path, monkeypatch, capsys):
    """A stand-in ffmpeg that counts the bytes it is sent and writes the count to its last
    argument: every frame arrives, raw RGB at the GIF's size."""
    _fake_ffmpeg(tmp_path, 'for a; do out="$a"; done\nwc -c | tr -d " \\n" > "$out"\n')
    monkeypatch.setenv("PATH", f"{tmp_path}:/usr/bin:/bin")
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(run_dir / "trajectory.h5", folder)
    assert cli.main(["animate", str(folder), "--every", "250", "-q"]) == 0
    with Image.open(folder / animate.GIF) as gif:
        w, h = gif.size
        n = gif.n_frames
    assert n == 5  # samples 0, 250, 500, 750, 1000
    assert (folder / animate.MP4).read_text() == str(n * w * h * 3)


def test_broken_ffmpeg_leaves_the_gif(run_dir, tmp_path, monkeypatch, capsys):
    _fake_ffmpeg(tmp_path, "cat > /dev/null\necho 'Unknown encoder libx264' >&2\nexit 1\n")
    monkeypatch.setenv("PATH", f"{tmp_path}:/usr/bin:/bin")
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(run_dir / "trajectory.h5", folder)
    assert cli.main(["animate", str(folder), "--every", "500", "-q"]) == 0
    err = capsys.readouterr().err
    assert "no MP4" in err and "libx264" in err
    assert (folder / animate.GIF).is_file() and not (folder / animate.MP4).exists()
    assert sorted(p.name for p in folder.iterdir()) == [animate.GIF, animate.STILL,
                                                        "trajectory.h5"]


# --- polyhedral objects ----------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wedge_dir(tmp_path_factory):
    """examples/objects/wedge.toml through the CLI: simulate (with its plots) and animate."""
    out = tmp_path_factory.mktemp("wedge") / "run"
    cfg = ROOT / "examples" / "objects" / "wedge.toml"
    assert cli.main(["simulate", "--config", str(cfg), "--t-end", "0.3", "--out", str(out),
                     "-q", "--set", "checks.rim=off"]) == 0
    assert cli.main(["animate", str(out), "--every", "100", "-q"]) == 0
    return out


def _wedge_corners(angle_deg: float, D_i: float, d: float, W: float, h: float) -> np.ndarray:
    """The wedge's 8 corners about its centre of mass, from its definition: Table I's box
    with the ±Y faces turned by angle/2 each about their mid-lines (X = 0), closing in
    towards −X; the centre of mass is the trapezoid's centroid (shoelace formula), at z = 0."""
    t = math.tan(math.radians(angle_deg) / 2)
    sec = np.array([[D_i, -(W + D_i * t)], [D_i, W + D_i * t], [-d, W - d * t],
                    [-d, -(W - d * t)]])
    x, y = sec[:, 0], sec[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    com = np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]
                   ) / (6 * area)
    return np.array([[*(p - com), z] for p in sec for z in (-h / 2, h / 2)])


def _same_points(a: np.ndarray, b: np.ndarray, atol: float = 1e-12) -> None:
    a, b = np.unique(np.round(a, 14), axis=0), np.unique(np.round(b, 14), axis=0)
    assert len(a) == len(b), (len(a), len(b))
    for p in a:
        assert np.linalg.norm(b - p, axis=1).min() < atol, p


def test_a_wedge_is_drawn_from_its_configuration(wedge_dir):
    """Every vertex drawn is a corner of the wedge the configuration defines (computed here
    from its definition), at the pose of the trajectory; the visible faces face the camera."""
    for name in ("fig6_delta_D.png", "fig7_velocity.png", "energy.png", "contact_forces.png",
                 animate.GIF, animate.STILL):
        assert (wedge_dir / name).is_file(), name
    res = results.load(wedge_dir)
    n = len(res.t)
    _, scene, ps = animate.render_frames(res, [0, n - 1])
    local = _wedge_corners(20.0, 0.0175, 0.0175, 0.01, 0.035)
    _, _, towards = scene.camera.basis()
    for pose, k in zip(ps, (0, n - 1)):
        R = res.rotation()[k]
        _same_points(pose.corners, res.state("object.x")[k] + local @ R.T)
        assert len(pose.faces) == 6
        centre = pose.corners.mean(axis=0)
        for idx, normal in pose.faces:  # outward unit normals, planar faces
            pts = pose.corners[list(idx)]
            assert abs(np.linalg.norm(normal) - 1) < 1e-12
            assert np.ptp(pts @ normal) < 1e-12 and (pts.mean(axis=0) - centre) @ normal > 0
            _ordered_round(pts, normal)
    scene.draw(ps[-1])
    shown = [p for p, (_, n_) in zip(scene.faces, ps[-1].faces) if p.get_visible()]
    assert 1 <= len(shown) <= 3
    assert all((n_ @ towards > 0) == p.get_visible() for p, (_, n_) in zip(scene.faces, ps[-1].faces))


def _ordered_round(pts: np.ndarray, normal: np.ndarray) -> None:
    """The vertices go once round a convex polygon (every turn the same way about `normal`;
    which way depends on the face's tangents, and either draws the same polygon)."""
    e = np.roll(pts, -1, axis=0) - pts
    turns = np.cross(e, np.roll(e, -1, axis=0)) @ normal
    assert (turns > 0).all() or (turns < 0).all(), turns


def test_default_polyhedral_faces_are_the_touched_faces_of_table1s_box():
    """With no shape in the configuration, the polyhedral model runs on its default faces
    (Table I's box); animate then draws just those three faces: their corners are the box's
    +X, +Y and −Y faces (from Table I's face distances, here), at the trajectory's pose."""
    res = simulate(from_dict({"model": {"name": "three_finger_polyhedron"}}), t_end=0.01)
    assert res.status == "success"
    o = table1().object.shape
    X, Y, Z = (-o.d, o.D_i), (-o.W_t, o.W_m), (-o.h / 2, o.h / 2)
    box = {"+X": [(X[1], y, z) for y in Y for z in Z], "+Y": [(x, Y[1], z) for x in X for z in Z],
           "-Y": [(x, Y[0], z) for x in X for z in Z]}
    assert tf_solids.partial(res.params)
    (pose,) = tf_scene.poses(res, [len(res.t) - 1])
    R, x = res.rotation()[-1], res.state("object.x")[-1]
    assert len(pose.faces) == 3
    for (idx, normal), key in zip(pose.faces, ("+X", "+Y", "-Y")):  # index, middle, thumb
        _same_points(pose.corners[list(idx)], x + np.array(box[key]) @ R.T)
        _ordered_round(pose.corners[list(idx)], normal)


def test_hidden_points_of_a_unit_cube():
    """Occlusion by a convex hull against the geometry of a cube [-1, 1]³ seen from +X: a point
    behind it (x = −2) on the axis is hidden, one beside it (y = 1.5) or in front (x = 2) is
    not, and seen from +Z the same point behind is not hidden."""
    cube = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    pts = np.array([[-2.0, 0.0, 0.0], [-2.0, 1.5, 0.0], [2.0, 0.0, 0.0], [-2.0, 0.9, 0.9]])
    assert tf_camera.hidden(pts, cube, np.array([1.0, 0.0, 0.0])).tolist() == [True, False,
                                                                              False, True]
    assert not tf_camera.hidden(pts[:1], cube, np.array([0.0, 0.0, 1.0]))[0]


def test_the_default_view_shows_every_fingertip(run_dir):
    """The classic view (azimuth −35°, elevation 22°) hides the middle fingertip behind the box
    (it touches the far +Y face); the automatic view hides no fingertip centre at the first or
    the last sample, and `--view` overrides it."""
    res = results.load(run_dir)
    ps = tf_scene.poses(res, [0, len(res.t) - 1])

    def hidden_tips(cam):
        towards = cam.basis()[2]
        return {f for p in ps for f, pts in p.links.items()
                if tf_camera.hidden(pts[-1:], p.corners, towards)[0]}
    assert hidden_tips(tf_camera.Camera()) == {"middle"}
    assert hidden_tips(tf_camera.auto_camera(ps)) == set()
    assert tf_camera.parse_view("30,-60") == tf_camera.Camera(azimuth=-60.0, elevation=30.0)
    for bad in ("30", "a,b", "95,0", "nan,0"):
        with pytest.raises(ConfigError, match="--view"):
            tf_camera.parse_view(bad)


def test_frames_follow_the_motion_as_well_as_the_clock(run_dir):
    """Default spacing: half by time, half by ∫|v|dt. Table I moves most early, so the first
    0.3 s of the 1 s run, 30 % of the time, gets more than 30 % of the frames: at least
    100·(0.5·0.3 + 0.5·m) − 2 of them, m the share of ∫|v|dt before 0.3 s computed here by the
    trapezoid rule (the −2 allows for samples shared by two targets)."""
    res = results.load(run_dir)
    t, v = res.t, np.asarray(res.speed, float)
    idx = animate.frame_indices(len(t), t=t, speed=v)
    assert idx[0] == 0 and idx[-1] == len(t) - 1 and len(idx) <= animate.MAX_FRAMES
    assert all(a < b for a, b in zip(idx, idx[1:]))
    early = t <= 0.3
    m = trapezoid(v[early], t[early]) / trapezoid(v, t)
    assert m > 0.5
    n_early = sum(1 for i in idx if t[i] <= 0.3)
    assert n_early >= animate.MAX_FRAMES * (0.5 * 0.3 + 0.5 * m) - 2
    assert animate.frame_indices(len(t), 50, t=t, speed=v) == list(range(0, len(t), 50))
