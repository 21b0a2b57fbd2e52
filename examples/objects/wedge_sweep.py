"""The wedge-angle map of docs/README-objects.md: examples/objects/wedge.toml run for 10 s at
every angle from 0° (the box) in steps of 5° up to where the -X face vanishes, plus the
box, wedge and hexagonal prism examples for 5 s side by side.

    .venv/bin/python examples/objects/wedge_sweep.py              # ~1 min on one core
    .venv/bin/python examples/objects/wedge_sweep.py --slow-mode  # the 30° wedge for 1,500 s

Prints the table of docs/README-objects.md and writes docs/img/objects_*.png. A small API loop
rather than `tripfinger sweep`: the angle is a key of the [object.wedge] table, not a
parameter block the sweep machinery can set; the classification is the sweep's (|v| below
sweep.THRESHOLD until the end: converged, with its settling time).
"""
from __future__ import annotations

import copy
import math
import sys
import tomllib
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from tripfinger import params as tp
from tripfinger.errors import InitialStateError
from tripfinger.simulate import simulate
from tripfinger.sweep import T_END, THRESHOLD, settling_time

HERE = Path(__file__).resolve().parent
IMG = HERE.parents[1] / "docs" / "img"
FINGERS = ("index", "middle", "thumb")
LONG = 30.0   # s: how long a run not settled at T_END is continued


def config(name: str) -> dict:
    return tomllib.loads((HERE / f"{name}.toml").read_text())


def delta_D_max(r, i: int = -1, kinds: tuple[str, ...] = ("f", "lambda", "N")) -> float:
    """The largest |ΔD∞| component of the given kinds (Δf, Δλ [N]; ΔN [m]) at sample i."""
    names = [n for n in r.model.outputs if n.split("_")[0] == "Delta" and n.split("_")[1] in kinds]
    return float(max(np.abs(r[n][i]).max() for n in names))


def row(label: str, data: dict, t_end: float) -> dict:
    out: dict = {"case": label}
    try:
        P = tp.from_dict(data)
    except InitialStateError as exc:
        return {**out, "class": "unreachable" if "unreachable" in str(exc) else "invalid_initial",
                "why": str(exc)}
    r = simulate(P, t_end=t_end)
    ts = settling_time(r.t, r["speed"], THRESHOLD) if r.status == "success" else None
    out.update(status=str(r.status), certificate=bool(r.certificate.passed),
               settle=ts, speed=float(r["speed"][-1]), dF=delta_D_max(r, -1, ("f", "lambda")),
               dN=delta_D_max(r, -1, ("N",)),
               wrench=float(np.abs(r["object_force"][-1]).max()
                            / max(float(np.abs(r["object_force"]).max()), 1e-300)),
               forces=[float(r[f"f_{f}"][-1]) for f in FINGERS], t_stop=float(r.t[-1]),
               why=r.message if r.status != "success" else "", result=r)
    out["class"] = ("converged" if ts is not None else "not_settled") \
        if r.status == "success" else str(r.status)
    return out


def sweep_angles(step: float = 5.0) -> list[dict]:
    base = config("wedge")
    w = base["object"]["wedge"]
    low = -2 * math.degrees(math.atan(w["W"] / w["D_i"]))
    high = 2 * math.degrees(math.atan(w["W"] / w["d"]))
    rows = []
    for angle in np.arange(math.ceil(low / step) * step, high, step):
        data = copy.deepcopy(base)
        data["object"]["wedge"]["angle"] = float(angle)
        rows.append({**row(f"{angle:g}°", data, T_END), "angle": float(angle)})
    return rows


def fmt(r: dict) -> str:
    if "status" not in r:
        return f"| {r['case']} | {r['class']} | – | – | – | – | – | – | – | {r['why']} |"
    f = ", ".join(f"{x:.3f}" for x in r["forces"])
    settle = f"{r['settle']:.2f}" if r["settle"] is not None else "–"
    return (f"| {r['case']} | {r['class']} | {settle} | {r['speed']:.2e} | {f} | "
            f"{r['dF']:.3g} | {r['dN']:.3g} | {r['wrench']:.1e} | "
            f"{'passed' if r['certificate'] else 'FAILED'} | {r['why'] or ''} |")


HEADER = ("| case | class | settling [s] | final \\|v\\| | final f (index, middle, thumb) [N] | "
          "max \\|Δf\\|, \\|Δλ\\| [N] | max \\|ΔN\\| [m] | net force / peak | certificate | stop |"
          "\n|---|---|---|---|---|---|---|---|---|---|")


def plot_examples(rows: list[dict]) -> Path:
    fig = Figure(figsize=(10, 3.6))
    ax1, ax2 = fig.subplots(1, 2)
    for r in rows:
        res = r["result"]
        ax1.semilogy(res.t, res["speed"], label=r["case"])
        dd = [delta_D_max(res, i) for i in range(0, len(res.t), 20)]
        ax2.semilogy(res.t[::20], dd, label=r["case"])
    ax1.axhline(THRESHOLD, color="grey", lw=0.8, ls=":")
    ax1.set(xlabel="t [s]", ylabel="|v|", title="speed")
    ax2.set(xlabel="t [s]", ylabel="max |ΔD∞ component|", title="ΔD∞ (N and m mixed)")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    path = IMG / "objects_examples.png"
    fig.savefig(path, dpi=110)
    return path


def plot_sweep(rows: list[dict]) -> Path:
    fig = Figure(figsize=(12, 3.6))
    ax0, ax1, ax2 = fig.subplots(1, 3)
    ran = [r for r in rows if "status" in r]
    ang = [r["angle"] for r in ran]
    colour = {"converged": "tab:green", "not_settled": "tab:orange"}
    ax0.scatter(ang, [r["speed"] for r in ran], c=[colour.get(r["class"], "tab:red")
                                                   for r in ran], zorder=3)
    ax0.set_yscale("log")
    ax0.axhline(THRESHOLD, color="grey", lw=0.8, ls=":")
    for r in rows:
        if "status" not in r:
            ax0.axvspan(r["angle"] - 2.5, r["angle"] + 2.5, color="tab:red", alpha=0.15, lw=0)
    ax0.set(xlabel="wedge angle [deg]", ylabel=f"|v| at {T_END:g} s",
            title="green converged, orange not settled,\nred band: initial grasp off the face")
    ax1.plot(ang, [r["settle"] if r["settle"] is not None else np.nan for r in ran], "o-")
    ax1.set(xlabel="wedge angle [deg]", ylabel="settling time [s]",
            title=f"|v| < {THRESHOLD:g} until {T_END:g} s")
    for k, f in enumerate(FINGERS):
        ax2.plot(ang, [r["forces"][k] for r in ran], "o-", label=f)
    ax2.set(xlabel="wedge angle [deg]", ylabel=f"f_j at {T_END:g} s [N]",
            title="final normal forces")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path = IMG / "objects_wedge_sweep.png"
    fig.savefig(path, dpi=110)
    return path


def slow_mode(angle: float = 30.0, t_end: float = 1500.0) -> None:
    """The slow final phase of a wedge that is not settled at T_END: |v|, contact coordinates
    and E along a long run, and at 60 s what moves and what dissipates."""
    from tripfinger.state import R_from_quat
    data = copy.deepcopy(config("wedge"))
    data["object"]["wedge"]["angle"] = angle
    data["integrator"] = {"dt_out": 0.1}
    P = tp.from_dict(data)
    r = simulate(P, t_end=t_end)
    print(f"{angle:g}° wedge for {t_end:g} s: {r.status}, certificate "
          f"{'passed' if r.certificate.passed else 'FAILED'}")
    coords = [f"{a}_{f}" for f in FINGERS for a in "uv"]
    print("| t [s] | \\|v\\| | E [J] | " + " | ".join(f"{c} [mm]" for c in coords) + " |")
    for t in (10, 60, 100, 200, 400, 700, 1000, 1500):
        i = min(int(np.searchsorted(r.t, t)), len(r.t) - 1)
        print(f"| {r.t[i]:g} | {r['speed'][i]:.3g} | {r['E'][i]:.10f} | "
              + " | ".join(f"{r[c][i] * 1e3:.3f}" for c in coords) + " |")
    m = r.model
    i = int(np.searchsorted(r.t, 60.0))
    x = r.x[i]
    p = tp.pack(P, m.manifest)
    kin = m.kinematics(x, p)
    R = R_from_quat(x[m.state["object.quat"].slice])
    print(f"at t = {r.t[i]:g} s: dissipation {r['dissipation'][i]:.3g} W; object velocity "
          f"{np.array2string(x[m.state['object.xd'].slice], precision=3)} m/s, angular "
          f"{np.array2string(R @ x[m.state['object.w'].slice], precision=3)} rad/s (world)")
    for f in FINGERS:
        qd = x[m.state[f"{f}.qd"].slice]
        print(f"  {f}: fingertip-centre velocity "
              f"{np.array2string(kin[f'J0_{f}'] @ qd, precision=3)} m/s, |Ω| "
              f"{np.linalg.norm(kin[f'JOmega_{f}'] @ qd):.2g} rad/s, joint damping "
              f"{qd @ np.array(P.finger(f).C) @ qd:.3g} W")


def main() -> int:
    if "--slow-mode" in sys.argv[1:]:
        slow_mode()
        return 0
    IMG.mkdir(parents=True, exist_ok=True)
    examples = [row(n, config(n), T_END) for n in ("box", "wedge", "hexagonal_prism")]
    print(f"Examples, {T_END:g} s:\n" + HEADER)
    for r in examples:
        print(fmt(r))
    print(f"wrote {plot_examples([r for r in examples if 'result' in r])}")
    rows = sweep_angles()
    print(f"\nWedge angle, {T_END:g} s:\n" + HEADER)
    for r in rows:
        print(fmt(r))
    print(f"wrote {plot_sweep(rows)}")
    slow = [r for r in rows if r["class"] == "not_settled"]
    if slow:
        print(f"\nNot settled at {T_END:g} s, run to {LONG:g} s:\n" + HEADER)
        for r in slow:
            data = copy.deepcopy(config("wedge"))
            data["object"]["wedge"]["angle"] = r["angle"]
            print(fmt(row(r["case"], data, LONG)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
