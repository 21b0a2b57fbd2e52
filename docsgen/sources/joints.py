"""The joint convention of a format-2 finger, drawn (docs/hands.md): a three-joint chain read by
derive/chain.py's parser, its frames placed by the convention the derivation uses, the drawn
tip checked against derive/chain.py's own tip_pose before anything is drawn."""
from __future__ import annotations

import math
import tomllib

import numpy as np

from derive.chain import _axis_np, _rpy_np, parse_chain, tip_pose

from ..output import Output
from docsgen import tolerance as tol

COMMAND = ".venv/bin/python -m docsgen --only joints"

# How far a re-run may move each number (docs/numbers/joints.json; no freshness test re-runs
# this source today, so this is the rule `make docs` output is held to when one does).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "runs at rtol 1e-8: another machine's rounding grows to 100·rtol"))
# A finger with a turned root, a turned joint origin and an axis off the frame axes: every
# part of the convention shows. Lengths in metres, as in a hand file.
FINGER = """
root = [0.0, 0.0, 0.0]
root_rpy = [0.0, 0.0, 0.5]
tip = [0.0, 0.0, -0.035]
dome = [0.0, 1.0, -1.0]
[[joint]]
xyz = [0.0, 0.0, 0.02]
axis = [0.0, 0.0, 1.0]
mass = 0.02
com = [0.0, 0.0, 0.01]
inertia = [1e-6, 1e-6, 1e-6]
[[joint]]
xyz = [0.045, 0.0, 0.03]
rpy = [0.0, 1.5707963267948966, 0.0]
axis = [0.0, 1.0, 0.0]
mass = 0.03
com = [0.0, 0.0, -0.03]
inertia = [1e-6, 1e-6, 1e-6]
[[joint]]
xyz = [0.0, 0.0, -0.055]
axis = [0.0, 0.6, 0.8]
mass = 0.02
com = [0.0, 0.0, -0.012]
inertia = [1e-6, 1e-6, 1e-6]
"""
Q = (0.2, 0.8, -1.2)   # joint angles [rad]: the origins and the tip well apart, in a bent finger


def frames(chain, q) -> list[dict]:
    """Per joint k: the origin p_k = p_{k−1} + R_{k−1} xyz_k, the frame after the origin
    F_k = R_{k−1} Rpy(rpy_k), its axis in the world F_k axis_k, the link frame
    R_k = F_k Rot(axis_k, q_k) and the link's centre of mass p_k + R_k com_k."""
    R, p = _rpy_np(chain.root_rpy), np.asarray(chain.root, float)
    out = []
    for j, qj in zip(chain.joints, q):
        p_prev, R_prev = p, R
        p = p + R @ np.asarray(j.xyz, float)
        F = R @ _rpy_np(j.rpy)
        R = F @ _axis_np(j.axis, qj)
        out.append({"p_prev": p_prev, "R_prev": R_prev, "p": p, "F": F, "R": R,
                    "axis": F @ np.asarray(j.axis, float) / np.linalg.norm(j.axis),
                    "com": p + R @ np.asarray(j.link.com, float)})
    return out


def produce(out: Output) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    chain = parse_chain("figure finger", tomllib.loads(FINGER))
    fr = frames(chain, Q)
    last = fr[-1]
    tip = last["p"] + last["R"] @ np.asarray(chain.tip, float)
    tip_ref, R_ref = tip_pose(chain, Q)
    assert np.allclose(tip, tip_ref, rtol=0, atol=1e-15), (tip, tip_ref)
    assert np.allclose(last["R"], R_ref, rtol=0, atol=1e-15)
    dome = last["R"] @ (np.asarray(chain.dome, float) / np.linalg.norm(chain.dome))

    fig = Figure(figsize=(7.6, 6.6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    mm = 1e3
    L = 0.01                                    # triad arrow length [m]

    def arrow(p, d, color, lw=1.2, label=None, **kw):
        p, d = np.asarray(p) * mm, np.asarray(d) * mm
        ax.quiver(*p, *d, color=color, lw=lw, arrow_length_ratio=0.18, **kw)
        if label:
            e = p + 1.08 * d
            ax.text(*e, label, fontsize=8, color=color)

    def triad(p, R):
        for i, c in enumerate(("#c0392b", "#27ae60", "#2e6bd6")):
            arrow(p, L * R[:, i], c, lw=1.0)

    def label(p, text, offset=(0.0, 0.0, 0.0), **kw):
        ax.text(*(np.asarray(p) * mm + np.asarray(offset)), text, fontsize=8, **kw)

    triad(chain.root, _rpy_np(chain.root_rpy))
    label(chain.root, "root frame\n(root, root_rpy)", (2.0, 0.0, -9.0))
    pts = [f["p"] for f in fr] + [tip]
    ax.plot(*(np.array(pts) * mm).T, color="0.55", lw=4, solid_capstyle="round", zorder=1)
    for k, f in enumerate(fr, start=1):
        d = f["p"] - f["p_prev"]
        if np.linalg.norm(d) > 0:
            ax.plot(*(np.array([f["p_prev"], f["p"]]) * mm).T, ls="--", color="k", lw=0.9)
            label(f["p_prev"] + 0.5 * d, f"xyz$_{k}$", (1.5, 0.0, 2.5))
        arrow(f["p"], 1.3 * L * f["axis"], "k", lw=2.0, label=f"axis$_{k}$, q$_{k}$")
        triad(f["p"], f["R"])
        nxt = pts[k]
        label(0.5 * (f["p"] + nxt), f"link {k}", (0.0, 0.0, -5.0), color="0.35")
        ax.scatter(*(f["com"] * mm), s=22, color="#8e44ad", depthshade=False)
    u, v = np.meshgrid(np.linspace(0, 2 * math.pi, 24), np.linspace(0, math.pi, 12))
    r = 0.006
    sphere = [tip[i] + r * c for i, c in enumerate((np.cos(u) * np.sin(v),
                                                    np.sin(u) * np.sin(v), np.cos(v)))]
    ax.plot_wireframe(*(s * mm for s in sphere), color="#e0a040", lw=0.4)
    label(tip, "tip sphere (centre: tip,\nin the last link's frame)", (0.0, 0.0, 10.0))
    arrow(tip, 2.6 * L * dome, "#d35400", lw=1.8, label="dome")
    ax.scatter([], [], [], s=22, color="#8e44ad", label="centre of mass (com) of each link")
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    # look at the finger broadside: along the normal of the plane its joints and tip best fit
    P = np.array(pts[1:])
    n = np.linalg.svd(P - P.mean(axis=0))[2][2]
    n = n if n[2] >= 0 else -n
    ax.view_init(elev=math.degrees(math.asin(min(1.0, n[2]))) * 0.6 + 10,
                 azim=math.degrees(math.atan2(n[1], n[0])))
    lo = np.min([*pts, chain.root], axis=0) * mm - 12
    hi = np.max([*pts, chain.root], axis=0) * mm + 12
    c, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set(xlim=(c[0] - half, c[0] + half), ylim=(c[1] - half, c[1] + half),
           zlim=(c[2] - half, c[2] + half), xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]")
    ax.set_box_aspect((1, 1, 1))
    ax.set_title("Joint k: origin xyz$_k$, rpy$_k$ in link k−1's frame, then q$_k$ about "
                 "axis$_k$\n(frame axes: x red, y green, z blue)", fontsize=9)
    fig.savefig(out.figure("joint_convention.png"))
