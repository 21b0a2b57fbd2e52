"""Figures: --fig-format and --dpi on every command that draws, a readable Fig. 6, and
Fig. 5's contact patches where the trajectory puts them."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from tripfinger.plotting import animate, figures, plots
from tripfinger.commands import cli
from tripfinger.storage import results

T_END = 0.3


@pytest.fixture(scope="module")
def svg_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig") / "svg"
    assert cli.main(["simulate", "--t-end", str(T_END), "--out", str(out), "-q",
                     "--fig-format", "svg"]) == 0
    return out


def test_simulate_writes_svg_figures(svg_run):
    names = {p.name for p in svg_run.iterdir()}
    expected = {f"{stem}.svg" for stem in plots.STEMS.values()}
    assert expected <= names and not {n for n in names if n.endswith(".png")}
    for n in expected:
        head = (svg_run / n).read_text(encoding="utf-8")[:400]
        assert "<svg" in head, n


def test_animate_writes_the_still_in_the_format_asked(svg_run):
    assert cli.main(["animate", str(svg_run), "--every", "100", "-q", "--fig-format", "pdf"]) == 0
    assert (svg_run / "fig5_poses.pdf").read_bytes()[:5] == b"%PDF-"
    assert (svg_run / animate.GIF).exists()


def _png_size(path) -> tuple[int, int]:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


def test_dpi_is_honoured(svg_run, tmp_path):
    """A PNG is figure size (inches) × dpi pixels: --dpi through the CLI, 150 by default."""
    res = results.load(svg_run)
    out = tmp_path / "png"
    assert cli.main(["simulate", "--t-end", "0.05", "--out", str(out), "-q", "--dpi", "60"]) == 0
    for stem, make in (("energy", plots.energy), ("fig7_velocity", plots.velocities)):
        w, h = make(res).get_size_inches()
        assert _png_size(out / f"{stem}.png") == (round(w * 60), round(h * 60)), stem
    fig = plots.energy(res)
    w, h = fig.get_size_inches()
    path = figures.FigureOutput().save(fig, tmp_path / "default.png")
    assert _png_size(path) == (round(w * 150), round(h * 150)) and figures.DEFAULT_DPI >= 150


@pytest.mark.parametrize("args", [["--dpi", "0"], ["--dpi", "5000"], ["--fig-format", "jpg"]])
def test_bad_figure_options(tmp_path, capsys, args):
    assert cli.main(["simulate", "--t-end", "0.05", "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tripfinger:")
    assert not (tmp_path / "x").exists()


def test_every_drawing_command_takes_the_options():
    parser = cli.build_parser()
    for argv in (["simulate"], ["animate", "d"], ["spin"], ["sweep", "--config", "s.toml"]):
        a = parser.parse_args([*argv, "--fig-format", "svg", "--dpi", "200"])
        assert figures.from_args(a) == figures.FigureOutput("svg", 200), argv


def test_fig6_draws_every_component_in_its_own_style(svg_run):
    """13 ΔN lines (4 + 4 + 5 joints) and 6 Δλ lines: no two share colour and line style;
    the colour says the finger."""
    res = results.load(svg_run)
    fig = plots.delta_D(res)
    for ax, n in zip(fig.axes[:3], (3, 6, 13)):
        lines = ax.get_lines()
        assert len(lines) == n
        keys = {(ln.get_color(), ln.get_linestyle(), ln.get_linewidth()) for ln in lines}
        assert len(keys) == n, ax.get_title()
        colors = figures.finger_colors(res.model)
        for ln in lines:
            finger = next(f for f in colors if f in ln.get_label())
            assert ln.get_color() == colors[finger]


@pytest.mark.parametrize("k", [0, -1])
def test_fig5_contact_patches_are_where_the_contacts_are(svg_run, k):
    """Each patch outline is the projected circle of radius √(2rΔr − Δr²) around the contact
    centre x + R·(its object-frame coordinates): (D_i, Y_i, Z_i), (X_m, W_m, Z_m),
    (X_t, −W_t, Z_t) — from the stored outputs, not the drawing code."""
    res = results.load(svg_run)
    k = k % len(res.t)
    frames, scene, ps = animate.render_frames(res, [k])
    o = res.params.object.shape
    x = res.state("object.x")[k]
    R = res.rotation()[k]
    g = lambda n: float(np.ravel(res.output(n))[k])  # noqa: E731
    local = {"index": (o.D_i, g("Y_index"), g("Z_index")),
             "middle": (g("X_middle"), o.W_m, g("Z_middle")),
             "thumb": (g("X_thumb"), -o.W_t, g("Z_thumb"))}
    for f, c in local.items():
        centre = x + R @ np.array(c)
        (cxy,), _ = scene.camera.project(centre)
        outline = scene.patches[f].get_xy()[:-1]   # a closed Polygon repeats its first vertex
        np.testing.assert_allclose(outline.mean(axis=0), cxy, atol=1e-12)
        r, dr = res.params.finger(f).r, g(f"delta_r_{f}")
        # the projected circle's semi-major axis is the radius; n samples of the circle
        # reach it to within a factor cos(π/n)
        a, reach = np.sqrt(2 * r * dr - dr * dr), np.linalg.norm(outline - cxy, axis=1).max()
        assert a * np.cos(np.pi / len(outline)) <= reach <= a * (1 + 1e-12)
