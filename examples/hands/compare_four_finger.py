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

from tripfinger.commands import cli
from tripfinger.config import params as tp
from tripfinger.run.simulate import simulate
from tripfinger.run.settling import settling_time

HAND = Path(__file__).resolve().parent / "four_finger.toml"
T_END = 10.0
THRESHOLD = 1e-3


def measure(model: str) -> dict:
    """Table I's run for T_END on `model` (a name or a derived folder): status, settling
    time (None if not settled), |v| at 5 s, the final normal forces, the certificate."""
    return measured(simulate(tp.from_dict({"model": {"name": model}}), t_end=T_END))


def measured(r) -> dict:
    """measure()'s numbers from a finished run r (a tripfinger.run.simulate.Result)."""
    return {"status": str(r.status), "settle": settling_time(r.t, r.speed, THRESHOLD),
            "speed_5s": float(r.speed[np.searchsorted(r.t, 5.0 - 1e-9)]),
            "forces": {f: float(np.ravel(r[f"f_{f}"])[-1]) for f in r.model.fingers},
            "certificate": bool(r.certificate.passed)}


def row(label: str, model: str) -> str:
    m = measure(model)
    f_text = ", ".join(f"{f} {v:.3f}" for f, v in m["forces"].items())
    settle = "not settled" if m["settle"] is None else f"{m['settle']:.2f} s"
    return (f"| {label} | {m['status']} | {settle} | {m['speed_5s']:.2g} | {f_text} | "
            f"{sum(m['forces'].values()):.3f} | {m['certificate']} |")


def derive(out: Path) -> Path:
    """examples/hands/four_finger.toml derived into the folder `out` (needs SymPy)."""
    if cli.main(["derive", "--hand", str(HAND), "--out", str(out), "-q"]) != 0:
        raise RuntimeError(f"tripfinger derive --hand {HAND} failed")
    return out


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            model = derive(Path(tmp) / "four_finger")
        except RuntimeError:
            return 1
        print(r"| hand | status | settling (\|v\| < 1e-3) | \|v\| at 5 s | final f [N] | Σf [N] "
              "| certificate |")
        print("|---|---|---|---|---|---|---|")
        print(row("three fingers (Table I)", "three_finger"))
        print(row("four fingers (+ ring on −X)", str(model)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
