"""The Allegro hand grasping a box (docs/hands.md, "A real hand"): examples/hands/allegro/
study.py's measurements of the derived hand's 20 s grasp, and its initial and final poses
(docs/img/allegro-poses.png, `tripfinger animate`'s still)."""
from __future__ import annotations

from pathlib import Path

from ..output import Output, load_script
from docsgen import tolerance as tol

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "hands" / "allegro" / "study.py"
COMMAND = ".venv/bin/python examples/hands/allegro/study.py"

# How far a re-run may move each number (docs/numbers/allegro.json; no freshness test re-runs
# this source today, so this is the rule `make docs` output is held to when one does).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "runs at rtol 1e-8: another machine's rounding grows to 100·rtol"),
    overrides={
        "settle": tol.close(0.0, "a sample time (dt_out 1 ms): one sample either way",
                            abs=1e-3 * (1 + 1e-9)),
    })


def produce(out: Output) -> None:
    st = load_script(SCRIPT)
    from tripfinger.plotting.animate import still
    res = st.run(st.derive(out.work / "allegro"))
    m = st.numbers(res)
    still(res, out.figure("allegro-poses.png"))
    assert m["settle"] is not None and m["certificate"], m
    out.set("status", m["status"])
    out.set("certificate", "passed")
    out.set("t_end", st.T_END)
    out.set("settle", m["settle"])
    out.set("speed_end", m["speed_end"])
    out.set("tilt_deg", m["tilt_deg"])
    for f, v in m["forces"].items():
        out.set(f"f_{f}", v)
        out.set(f"delta_r_{f}_mm", m["delta_r_mm"][f])
        out.set(f"rim_{f}_deg", m["rim_deg"][f])
        out.set(f"mu_max_{f}", m["mu_needed"][f][0])
        out.set(f"mu_end_{f}", m["mu_needed"][f][1])
    fingers = sum(v for f, v in m["forces"].items() if f != "thumb")
    out.set("f_fingers_sum", fingers)
    out.set("balance_rel", abs(fingers - m["forces"]["thumb"]) / m["forces"]["thumb"])
    out.set("rim_max_deg", max(m["rim_deg"].values()))
    out.set("mu_max", max(v[0] for v in m["mu_needed"].values()))
