"""The Allegro hand grasping a box: settling, forces, rim and friction needs (docs/hands.md).

Derives examples/hands/allegro/allegro.toml into a temporary model folder (SymPy, the
`derive` extra, and MuJoCo, the `mjcf` extra), runs the grasp for 20 s with the hand file's
defaults (the tahara controller for four fingers, no gravity), and prints what the docs
report: the settling time (|v| below 1e-3 from then on, as `tripfinger sweep` classifies),
the final normal forces (the thumb's against the three fingers' sum, which the object at rest
without gravity balances), the largest angle between a fingertip's dome axis and its contact
(past 90° the contact leaves the hemisphere), and the friction each contact needs: the
largest ratio |λ|/f of the tangential to the normal force over the run, the coefficient
below which the rolling contact would slip.

    .venv/bin/python examples/hands/allegro/study.py
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from tripfinger.commands import cli
from tripfinger.config import params as tp
from tripfinger.run.settling import settling_time
from tripfinger.run.simulate import simulate

HAND = Path(__file__).resolve().parent / "allegro.toml"
T_END = 20.0
THRESHOLD = 1e-3


def derive(out: Path) -> Path:
    """allegro.toml derived into the folder `out`."""
    if cli.main(["derive", "--hand", str(HAND), "--out", str(out), "-q"]) != 0:
        raise RuntimeError(f"tripfinger derive --hand {HAND} failed")
    return out


def rim_angles(res, n: int = 200) -> dict[str, float]:
    """Each finger's largest dome-to-contact angle [deg] over n samples of the run."""
    from tripfinger.plotting.scene import poses
    idx = sorted(set(np.linspace(0, len(res.t) - 1, n).astype(int).tolist()))
    ps = poses(res, idx)
    return {f: max(p.rim_angle(f) for p in ps) for f in res.model.fingers}


def friction_needs(res) -> dict[str, tuple[float, float]]:
    """Each finger's ratio |λ|/f of the tangential force its rolling contact transmits to
    the normal force: (its largest over the run, its value at the end)."""
    out = {}
    for f in res.model.fingers:
        lam = np.column_stack([np.ravel(res[k]) for k in res.model.outputs
                               if k.startswith("lambda_") and k.endswith(f"_{f}")])
        ratio = np.linalg.norm(lam, axis=1) / np.ravel(res[f"f_{f}"])
        out[f] = (float(ratio.max()), float(ratio[-1]))
    return out


def run(model: Path):
    """The grasp: a T_END run of the derived `model` with its defaults."""
    return simulate(tp.from_dict({"model": {"name": str(model)}}), t_end=T_END)


def measure(model: Path) -> dict:
    """The grasp's numbers (module docstring) from a T_END run of the derived `model`."""
    return numbers(run(model))


def numbers(res) -> dict:
    """measure()'s numbers from a finished run."""
    from tripfinger.config.state import R_from_quat
    last = {f: {k: float(np.ravel(res[f"{k}_{f}"])[-1]) for k in ("f", "delta_r")}
            for f in res.model.fingers}
    R = R_from_quat(res.state("object.quat")[-1])
    return {"status": str(res.status), "certificate": bool(res.certificate.passed),
            "settle": settling_time(res.t, res.speed, THRESHOLD),
            "speed_end": float(res.speed[-1]),
            "forces": {f: v["f"] for f, v in last.items()},
            "delta_r_mm": {f: 1e3 * v["delta_r"] for f, v in last.items()},
            "rim_deg": rim_angles(res), "mu_needed": friction_needs(res),
            "tilt_deg": float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))}


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            model = derive(Path(tmp) / "allegro")
        except RuntimeError:
            return 1
        print(json.dumps(measure(model), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
