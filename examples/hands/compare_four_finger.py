"""What a fourth finger changes in Table I: settling and final forces, three against four.

Derives examples/hands/four_finger.toml into a temporary model folder (needs SymPy, the
`derive` extra), runs Table I's 10 s on the paper's hand and on the four-finger hand (the
same defaults, plus the ring finger on the far −X face), and prints a Markdown table: the
settling time (|v| below 1e-3 from then on, as `tripfinger sweep` classifies), |v| at 5 s,
the final normal forces and their sum, and whether each certificate passed.

    .venv/bin/python examples/hands/compare_four_finger.py
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from tripfinger import cli
from tripfinger import params as tp
from tripfinger.simulate import simulate
from tripfinger.settling import settling_time

HAND = Path(__file__).resolve().parent / "four_finger.toml"
T_END = 10.0
THRESHOLD = 1e-3


def row(label: str, model: str) -> str:
    r = simulate(tp.from_dict({"model": {"name": model}}), t_end=T_END)
    ts = settling_time(r.t, r.speed, THRESHOLD)
    v5 = float(r.speed[np.searchsorted(r.t, 5.0 - 1e-9)])
    forces = {f: float(np.ravel(r[f"f_{f}"])[-1]) for f in r.model.fingers}
    f_text = ", ".join(f"{f} {v:.3f}" for f, v in forces.items())
    settle = "not settled" if ts is None else f"{ts:.2f} s"
    return (f"| {label} | {r.status} | {settle} | {v5:.2g} | {f_text} | "
            f"{sum(forces.values()):.3f} | {r.certificate.passed} |")


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "four_finger"
        if cli.main(["derive", "--hand", str(HAND), "--out", str(model), "-q"]) != 0:
            return 1
        print(r"| hand | status | settling (\|v\| < 1e-3) | \|v\| at 5 s | final f [N] | Σf [N] "
              "| certificate |")
        print("|---|---|---|---|---|---|---|")
        print(row("three fingers (Table I)", "three_finger"))
        print(row("four fingers (+ ring on −X)", str(model)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
