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

from tripfinger.config import params as tp
from tripfinger.base.errors import InitialStateError
from tripfinger.run.simulate import simulate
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
    low, high = angle_limits()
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


def plot_examples(rows: list[dict], path: Path | None = None) -> Path:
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
    path = path or IMG / "objects_examples.png"
    fig.savefig(path, dpi=110)
    return path


def plot_sweep(rows: list[dict], path: Path | None = None) -> Path:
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
    path = path or IMG / "objects_wedge_sweep.png"
    fig.savefig(path, dpi=110)
    return path


SLOW_TIMES = (10, 60, 100, 200, 400, 700, 1000, 1500)   # s: the rows slow_mode prints
SLOW_AT = 60.0   # s: where slow_mode looks at what moves and what dissipates


def slow_run(angle: float = 30.0, t_end: float = 1500.0):
    """The wedge of `angle` run for `t_end` s at dt_out 0.1 s: (Params, Result)."""
    data = copy.deepcopy(config("wedge"))
    data["object"]["wedge"]["angle"] = angle
    data["integrator"] = {"dt_out": 0.1}
    P = tp.from_dict(data)
    return P, simulate(P, t_end=t_end)


def slow_phase(P, r, t_from: float = T_END, at: float = SLOW_AT) -> dict:
    """What the slow final phase of run r does: |v| and E at SLOW_TIMES, when |v| falls below
    THRESHOLD for good, how far the contact coordinates move and how much E falls after
    t_from, and at t = `at` the object's and each fingertip centre's velocity, |Ω_j|, the
    dissipation and each finger's joint damping."""
    from tripfinger.config.state import R_from_quat
    coords = [f"{a}_{f}" for f in FINGERS for a in "uv"]
    i0 = int(np.searchsorted(r.t, t_from - 1e-9))
    out: dict = {"status": str(r.status), "certificate": bool(r.certificate.passed),
                 "settle": settling_time(r.t, r["speed"], THRESHOLD), "rows": [],
                 "coord_change": max(float(np.ptp(r[c][i0:])) for c in coords),
                 "E_drop": float(r["E"][i0] - r["E"][-1])}
    for t in SLOW_TIMES:
        i = min(int(np.searchsorted(r.t, t - 1e-9)), len(r.t) - 1)
        out["rows"].append({"t_asked": float(t), "t": float(r.t[i]),
                            "speed": float(r["speed"][i]),
                            "E": float(r["E"][i]),
                            **{c: float(r[c][i]) for c in coords}})
    m = r.model
    i = int(np.searchsorted(r.t, at - 1e-9))
    x = r.x[i]
    p = tp.pack(P, m.manifest)
    kin = m.kinematics(x, p)
    R = R_from_quat(x[m.state["object.quat"].slice])
    out.update(t_at=float(r.t[i]), dissipation=float(r["dissipation"][i]),
               object_v=x[m.state["object.xd"].slice].copy(),
               object_w=R @ x[m.state["object.w"].slice], fingers={})
    for f in FINGERS:
        qd = x[m.state[f"{f}.qd"].slice]
        out["fingers"][f] = {"v": kin[f"J0_{f}"] @ qd,
                             "Omega": float(np.linalg.norm(kin[f"JOmega_{f}"] @ qd)),
                             "damping": float(qd @ np.array(P.finger(f).C) @ qd)}
    return out


def slow_mode(angle: float = 30.0, t_end: float = 1500.0) -> None:
    """The slow final phase of a wedge that is not settled at T_END: |v|, contact coordinates
    and E along a long run, and at 60 s what moves and what dissipates."""
    P, r = slow_run(angle, t_end)
    s = slow_phase(P, r)
    print(f"{angle:g}° wedge for {t_end:g} s: {s['status']}, certificate "
          f"{'passed' if s['certificate'] else 'FAILED'}; |v| < {THRESHOLD:g} from "
          f"{s['settle']} s; after {T_END:g} s the contact coordinates move by at most "
          f"{s['coord_change'] * 1e6:.3g} µm and E falls by {s['E_drop']:.3g} J")
    coords = [f"{a}_{f}" for f in FINGERS for a in "uv"]
    print("| t [s] | \\|v\\| | E [J] | " + " | ".join(f"{c} [mm]" for c in coords) + " |")
    for row in s["rows"]:
        print(f"| {row['t']:g} | {row['speed']:.3g} | {row['E']:.10f} | "
              + " | ".join(f"{row[c] * 1e3:.3f}" for c in coords) + " |")
    print(f"at t = {s['t_at']:g} s: dissipation {s['dissipation']:.3g} W; object velocity "
          f"{np.array2string(s['object_v'], precision=3)} m/s, angular "
          f"{np.array2string(s['object_w'], precision=3)} rad/s (world)")
    for f, g in s["fingers"].items():
        print(f"  {f}: fingertip-centre velocity {np.array2string(g['v'], precision=3)} m/s, "
              f"|Ω| {g['Omega']:.2g} rad/s, joint damping {g['damping']:.3g} W")


def box_check(n_states: int = 20, seed: int = 15, t_end: float = 5.0) -> dict:
    """box.toml against Table I's box model: the largest relative difference of the
    right-hand side at `n_states` random states and parameters (the random states of
    tests/conftest.py, seed as tests/test_objects.py), and the largest absolute difference of
    the final state after `t_end` s, with both runs' step counts."""
    sys.path.insert(0, str(HERE.parents[1] / "tests"))
    from conftest import random_params, random_state
    from tripfinger.compiled.model import load
    model3, poly = load("three_finger"), load("three_finger_polyhedron")
    rng = np.random.default_rng(seed)
    rhs = 0.0
    for _ in range(n_states):
        P3 = random_params(rng)
        Pp = box_twin(P3)
        x, p3 = random_state(model3, P3, rng, consistent=False)
        a, b = model3.c_rhs(x, p3), poly.c_rhs(x, tp.pack(Pp, poly.manifest))
        rhs = max(rhs, float(np.abs(a - b).max() / np.abs(a).max()))
    a = simulate(tp.table1(), t_end=t_end)
    b = simulate(tp.from_dict(config("box")), t_end=t_end)
    return {"rhs_rel": rhs, "state_abs": float(np.abs(a.x[-1] - b.x[-1]).max()),
            "status": (str(a.status), str(b.status)),
            "steps_table1": int(a.stats["steps"]), "steps_box": int(b.stats["steps"])}


def box_twin(P3: tp.Params) -> tp.Params:
    """P3 (a three_finger configuration) on the polyhedral model with box.toml's faces."""
    box = config("box")["object"]
    return tp.on_model(P3, "three_finger_polyhedron",
                       {"faces": box["faces"], "contacts": box["contacts"]})


def off_face_margins(angles) -> dict[float, float]:
    """For wedge angles below the grasp's limit: how far [m] Table I's index contact (the
    wedge example's grasp.index u) lies beyond the narrowed index face's edge, whose
    half-width is W + D_i tan(angle/2)."""
    base = config("wedge")
    w, u = base["object"]["wedge"], base["grasp"]["index"][0]
    return {float(a): -u - (w["W"] + w["D_i"] * math.tan(math.radians(a) / 2)) for a in angles}


def angle_limits() -> tuple[float, float]:
    """The wedge angles [deg] at which the +X face (negative angles) or the −X face (positive)
    vanishes: −2 atan(W/D_i), 2 atan(W/d)."""
    w = config("wedge")["object"]["wedge"]
    return (-2 * math.degrees(math.atan(w["W"] / w["D_i"])),
            2 * math.degrees(math.atan(w["W"] / w["d"])))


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
