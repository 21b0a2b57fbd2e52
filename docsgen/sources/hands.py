"""What a fourth finger changes (docs/hands.md): examples/hands/compare_four_finger.py's
measurements, Table I's 10 s on the paper's hand and on the derived four-finger hand."""
from __future__ import annotations

from pathlib import Path

from ..output import Output, load_script
from docsgen import tolerance as tol
from docsgen.tables import Table

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "hands" / "compare_four_finger.py"
COMMAND = ".venv/bin/python examples/hands/compare_four_finger.py"



# How far a re-run may move each number (tests/test_four_finger.py reads it from hands.json):
# deterministic runs (same C, same steps); rel 1e-6 leaves room for another compiler's
# rounding carried through the adaptive steps, far below the digits shown.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "another compiler's rounding through the adaptive steps (1e-10 "
                      "absolute over 5 s in the box check): 100·rtol"),
    overrides={
        "*_settle": tol.close(0.0, "a sample time (dt_out 1 ms): one sample either way",
                              abs=1e-3 * (1 + 1e-9)),
    })
def produce(out: Output) -> None:
    cf = load_script(SCRIPT)
    four = cf.derive(out.work / "four_finger")
    m = {"three": cf.measure("three_finger"), "four": cf.measure(str(four))}
    for hand, r in m.items():
        assert r["settle"] is not None, (hand, r)
        out.set(f"{hand}_status", r["status"])
        out.set(f"{hand}_certificate", "passed" if r["certificate"] else "FAILED")
        out.set(f"{hand}_settle", r["settle"])
        out.set(f"{hand}_speed_5s", r["speed_5s"])
        for f, v in r["forces"].items():
            out.set(f"{hand}_f_{f}", v)
        out.set(f"{hand}_f_sum", sum(r["forces"].values()))
    t, f = m["three"], m["four"]
    out.set("settle_ratio", t["settle"] / f["settle"])
    out.set("speed_5s_ratio", t["speed_5s"] / f["speed_5s"])
    drop = {k: 100 * (1 - f["forces"][k] / t["forces"][k]) for k in ("middle", "thumb")}
    out.set("middle_drop_pct", drop["middle"])
    out.set("thumb_drop_pct", drop["thumb"])
    out.set("index_rise_pct", 100 * (f["forces"]["index"] / t["forces"]["index"] - 1))
    out.set("f_sum_rise_pct", 100 * (sum(f["forces"].values()) / sum(t["forces"].values()) - 1))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "comparison": Table(
        ["hand", "status", "settling (\\|v\\| < 1e-3)", "\\|v\\| at 5 s", "final f [N]",
         "Σf [N]", "certificate"],
        [["three fingers (Table I)",
              "{three_status}",
              "{three_settle:.2f} s",
              "{three_speed_5s:.2g}",
              "index {three_f_index:.3f}, middle {three_f_middle:.3f}, thumb {three_f_thumb:.3f}",
              "{three_f_sum:.3f}",
              "{three_certificate}"]]
        + [["four fingers (+ ring on −X)",
              "{four_status}",
              "{four_settle:.2f} s",
              "{four_speed_5s:.2g}",
              "index {four_f_index:.3f}, middle {four_f_middle:.3f}, thumb {four_f_thumb:.3f}, ring {four_f_ring:.3f}",
              "{four_f_sum:.3f}",
              "{four_certificate}"]]),
}
