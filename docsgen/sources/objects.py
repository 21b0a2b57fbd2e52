"""Polyhedral objects (docs/README-objects.md, README "Polyhedral objects"): the box check,
the three examples, the wedge-angle map and the 30° wedge's slow final phase, all measured by
examples/objects/wedge_sweep.py's functions (the script prints the same tables)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..output import Output, load_script
from docsgen import tolerance as tol
from docsgen.tables import Table, grid

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "objects" / "wedge_sweep.py"
COMMAND = (".venv/bin/python examples/objects/wedge_sweep.py && "
           ".venv/bin/python examples/objects/wedge_sweep.py --slow-mode")

# How far a re-run may move each number (tests/test_objects.py reads it from objects.json):
# same code, same steps, equal bit for bit on the machine that wrote the JSON; rel 1e-6 for
# another compiler's rounding carried through the adaptive steps (1.8e-10 absolute over 5 s).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "another compiler's rounding through the adaptive steps: 100·rtol"),
    overrides={
        "*_settle": tol.close(0.0, "a sample time (dt_out 1 ms): one sample either way",
                              abs=1e-3 * (1 + 1e-9)),
        "*_wrench box_rhs_rel box_state_abs examples_wrench_max": tol.decade(
            "rounding-level (a net force ratio, the box's difference from its copy): another "
            "build rounds each operation differently, only the decade reproduces"),
        "box_steps box_steps_table1": tol.close(
            0.02, "a step count: a near-threshold accept/reject flips with the last bits (the "
            "portable build took 0.6 % fewer); 2 % is a factor 1.2 in tolerance"),
    })
EXAMPLES = {"box": "box", "wedge": "ex_wedge", "hexagonal_prism": "prism"}
SLOW_ANGLE, SLOW_T_END = 30.0, 1500.0
SLOW_SHOWN = (10.0, 100.0, 400.0, 700.0, 1500.0)   # s: the times the text quotes |v| at


def angle_key(angle: float) -> str:
    """−20 → 'm20', 15 → '15'."""
    return f"m{-angle:g}" if angle < 0 else f"{angle:g}"


def class_text(c: str) -> str:
    return c.replace("_", " ")


def set_row(out: Output, prefix: str, r: dict) -> None:
    """One example or wedge angle: class, settling, |v|, forces, max ΔD∞ parts, net force."""
    out.set(f"{prefix}_class", class_text(r["class"]))
    if "status" not in r:
        return
    out.set(f"{prefix}_certificate", "passed" if r["certificate"] else "FAILED")
    if r["settle"] is not None:
        out.set(f"{prefix}_settle", r["settle"])
    out.set(f"{prefix}_speed", r["speed"])
    for f, v in zip(("index", "middle", "thumb"), r["forces"]):
        out.set(f"{prefix}_f_{f}", v)
    out.set(f"{prefix}_dF", r["dF"])
    out.set(f"{prefix}_wrench", r["wrench"])


def produce(out: Output) -> None:
    ws = load_script(SCRIPT)

    # the box is a special case
    b = ws.box_check()
    assert b["status"] == ("success", "success"), b
    out.set("box_rhs_rel", b["rhs_rel"])
    out.set("box_state_abs", b["state_abs"])
    out.set("box_steps", b["steps_box"])
    out.set("box_steps_table1", b["steps_table1"])

    # the three examples for the sweep's 10 s
    rows = [ws.row(n, ws.config(n), ws.T_END) for n in EXAMPLES]
    for (name, prefix), r in zip(EXAMPLES.items(), rows):
        set_row(out, prefix, r)
        out.set(f"{prefix}_dN", r["dN"])
    out.set("examples_wrench_max", max(r["wrench"] for r in rows))
    out.set("examples_all_passed", "passed" if all(r["certificate"] for r in rows) and all(
        r["status"] == "success" for r in rows) else "NOT all passed")
    ws.plot_examples(rows, out.figure("objects_examples.png"))

    # the wedge-angle map
    angles = ws.sweep_angles()
    ws.plot_sweep(angles, out.figure("objects_wedge_sweep.png"))
    ran = [r for r in angles if "status" in r]
    invalid = [r for r in angles if "status" not in r]
    for r in ran:
        set_row(out, f"wedge_{angle_key(r['angle'])}", r)
    out.set("wedge_angle_step", float(np.diff([r["angle"] for r in angles]).min()))
    out.set("wedge_first_angle", angles[0]["angle"])
    out.set("wedge_last_angle", angles[-1]["angle"])
    out.set("wedge_runs", len(angles))
    low, high = ws.angle_limits()
    out.set("wedge_limit_high", high)
    out.set("wedge_lowest_valid", min(r["angle"] for r in ran))
    out.set("wedge_invalid_first", min(r["angle"] for r in invalid))
    out.set("wedge_invalid_last", max(r["angle"] for r in invalid))
    out.set("wedge_invalid_count", len(invalid))
    assert all(r["class"] == "invalid_initial" and "edge3_index" in r["why"] for r in invalid)
    assert [r["angle"] for r in invalid] == [r["angle"] for r in angles[:len(invalid)]]
    out.set("wedge_invalid_class", class_text(invalid[0]["class"]))
    margins = ws.off_face_margins([r["angle"] for r in invalid])
    out.set("wedge_offface_mm_least", 1e3 * min(margins.values()))
    out.set("wedge_offface_mm_most", 1e3 * max(margins.values()))
    out.set("wedge_index_u_mm", 1e3 * ws.config("wedge")["grasp"]["index"][0])
    out.set("wedge_success", sum(r["status"] == "success" and r["certificate"] for r in ran))
    out.set("wedge_ran", len(ran))
    out.set("wedge_wrench_max", max(r["wrench"] for r in ran))
    forces = [f for r in ran for f in r["forces"]]
    out.set("wedge_f_min", min(forces))
    out.set("wedge_f_max", max(forces))
    conv = [r["angle"] for r in ran if r["class"] == "converged"]
    out.set("wedge_highest_converged", max(conv))
    index_f = [r["forces"][0] for r in sorted(ran, key=lambda r: r["angle"])]
    out.set("wedge_index_force_grows", "grows" if all(np.diff(index_f) > 0) else "does not grow")
    spd = {r["angle"]: r["speed"] for r in ran}
    grows = all(spd[a] < spd[b] for a, b in zip(sorted(a for a in spd if a >= 0),
                                                   sorted(a for a in spd if a >= 0)[1:])) and \
        all(spd[a] > spd[b] for a, b in zip(sorted(a for a in spd if a <= 0),
                                             sorted(a for a in spd if a <= 0)[1:]))
    out.set("wedge_speed_grows", "grows" if grows else "does not grow monotonically")

    # the slow final phase of the 30° wedge
    P, r = ws.slow_run(SLOW_ANGLE, SLOW_T_END)
    s = ws.slow_phase(P, r)
    assert s["status"] == "success" and s["certificate"], s
    for row in s["rows"]:
        if row["t_asked"] in SLOW_SHOWN:
            assert abs(row["t"] - row["t_asked"]) < 0.1, row
            out.set(f"slow_speed_{row['t_asked']:.0f}", row["speed"])
    out.set("slow_settle", s["settle"])
    out.set("slow_coord_change_um", 1e6 * s["coord_change"])
    out.set("slow_E_drop", s["E_drop"])
    out.set("slow_dissipation", s["dissipation"])
    vz = [s["object_v"][2]] + [g["v"][2] for g in s["fingers"].values()]
    out.set("slow_vz", float(np.mean(vz)))
    # "an almost rigid translation along Z": every centre's velocity within 5 % of the mean,
    # and its Z part carries nearly all of it
    rigid = all(abs(v - np.mean(vz)) <= 0.05 * abs(np.mean(vz)) for v in vz) and all(
        abs(v[2]) >= 0.9 * np.linalg.norm(v)
        for v in [s["object_v"]] + [g["v"] for g in s["fingers"].values()])
    out.set("slow_rigid", "an almost rigid translation" if rigid else "NOT a rigid translation")
    damping = sum(g["damping"] for g in s["fingers"].values())
    out.set("slow_damping_share_pct", 100 * damping / s["dissipation"])
    out.set("slow_Omega_max", max(g["Omega"] for g in s["fingers"].values()))
    assert math.isfinite(s["settle"])


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "examples": Table(
        ["case", "class", "settling [s]", "\\|v\\| at 10 s",
         "f at 10 s (index, middle, thumb) [N]", "max \\|Δf\\|, \\|Δλ\\| [N]",
         "max \\|ΔN\\| [m]", "net force / peak", "certificate"],
        [["box",
              "{box_class}",
              "{box_settle:.2f}",
              "{box_speed:.1e}",
              "{box_f_index:.3f}, {box_f_middle:.3f}, {box_f_thumb:.3f}",
              "{box_dF:.3g}",
              "{box_dN:.3g}",
              "{box_wrench:.1e}",
              "{box_certificate}"]]
        + [["wedge 20°",
              "{ex_wedge_class}",
              "– (≈ {slow_settle:.0f} s at 30°, below)",
              "{ex_wedge_speed:.1e}",
              "{ex_wedge_f_index:.3f}, {ex_wedge_f_middle:.3f}, {ex_wedge_f_thumb:.3f}",
              "{ex_wedge_dF:.3g}",
              "{ex_wedge_dN:.3g}",
              "{ex_wedge_wrench:.1e}",
              "{ex_wedge_certificate}"]]
        + [["hexagonal prism",
              "{prism_class}",
              "{prism_settle:.2f}",
              "{prism_speed:.1e}",
              "{prism_f_index:.3f}, {prism_f_middle:.3f}, {prism_f_thumb:.3f}",
              "{prism_dF:.3g}",
              "{prism_dN:.3g}",
              "{prism_wrench:.1e}",
              "{prism_certificate}"]]),
    "wedge_angles": Table(
        ["angle", "class", "settling [s]", "\\|v\\| at 10 s",
         "f at 10 s (index, middle, thumb) [N]", "max \\|Δf\\|, \\|Δλ\\| [N]",
         "net force / peak", "certificate"],
        [["{wedge_invalid_first:g}° … {wedge_invalid_last:g}° ({wedge_invalid_count:d} angles)",
              "{wedge_invalid_class}",
              "–",
              "–",
              "–",
              "–",
              "–",
              "–"]]
        + grid(["{%_class}",
              "{%_settle:.2f}",
              "{%_speed:.1e}",
              "{%_f_index:.3f}, {%_f_middle:.3f}, {%_f_thumb:.3f}",
              "{%_dF:.3g}",
              "{%_wrench:.1e}",
              "{%_certificate}"],
             [("−20°", "wedge_m20"),
              ("−15°", "wedge_m15"),
              ("−10°", "wedge_m10"),
              ("−5°", "wedge_m5"),
              ("0° (box, uniform inertia)", "wedge_0"),
              ("5°", "wedge_5"),
              ("10°", "wedge_10"),
              ("15°", "wedge_15")])
        + grid(["{%_class}",
              "–",
              "{%_speed:.1e}",
              "{%_f_index:.3f}, {%_f_middle:.3f}, {%_f_thumb:.3f}",
              "{%_dF:.3g}",
              "{%_wrench:.1e}",
              "{%_certificate}"],
             [("20°", "wedge_20"),
              ("25°", "wedge_25"),
              ("30°", "wedge_30"),
              ("35°", "wedge_35"),
              ("40°", "wedge_40"),
              ("45°", "wedge_45"),
              ("50°", "wedge_50"),
              ("55°", "wedge_55")])),
}
