"""Coulomb contact on the sphere (docs/model.md §16, "Coulomb contact"):
examples/objects/sphere_coulomb.toml for 3 s, and the sphere example with μ_s above the
rolling run's need against that rolling run."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from tripfinger.config import params as tp
from tripfinger.run.simulate import simulate

from ..output import Output
from docsgen import tolerance as tol

ROOT = Path(__file__).resolve().parents[2]
T_EXAMPLE = 3.0
T_SHORT = 0.3
COMMAND = ("tripfinger simulate --config examples/objects/sphere_coulomb.toml --t-end 3; "
           "tripfinger simulate --config examples/objects/sphere.toml --t-end 0.3 "
           "[--set contact.model=coulomb --set contact.mu_static=2·need]")



# How far a re-run may move each number (docs/numbers/surface_coulomb.json; no freshness test re-runs
# this source today, so this is the rule `make docs` output is held to when one does).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "runs at rtol 1e-8: another machine's rounding grows to 100·rtol"))
def config(name: str) -> tp.Params:
    return tp.from_dict(tomllib.loads((ROOT / "examples/objects" / f"{name}.toml").read_text()))


def produce(out: Output) -> None:
    res = simulate(config("sphere_coulomb"), t_end=T_EXAMPLE)
    out.set("example_status", str(res.status))
    out.set("example_certificate", "passed" if res.certificate.passed else "FAILED")
    out.set("example_balance", float(res.certificate.balance_residual))
    out.set("example_transitions", len(res.contact["transitions"]))
    out.set("example_mu", float(res.params.contact.mu_static))
    last = max(t["t"] for t in res.contact["transitions"])
    out.set("example_last_transition_ms", 1e3 * last)
    for f in res.model.fingers:
        out.set(f"example_slip_ms_{f}", 1e3 * res.contact["mode_time"][f]["slip"])
        out.set(f"example_final_mode_{f}", res.contact["final_modes"][f])
    out.set("example_friction_work", float(res.state("friction_work")[-1].sum()))
    P = config("sphere")
    roll = simulate(P, T_SHORT)
    need = max(float(roll.output(f"mu_{f}").max()) for f in roll.model.fingers)
    stick = simulate(tp.replace(P, contact=tp.from_dict(overrides={
        "contact.model": "coulomb", "contact.mu_static": 2 * need}).contact), T_SHORT)
    out.set("need", need)
    out.set("stick_transitions", len(stick.contact["transitions"]))
    dev = max(float(np.abs(stick.state(k) - roll.state(k)).max()
                    / np.abs(roll.state(k) - roll.state(k)[0]).max())
              for k in ("object.x", "object.quat", "index.q", "middle.q", "thumb.q",
                        "index.sigma", "middle.sigma", "thumb.sigma"))
    out.set("stick_deviation", dev)
    out.set("rtol", float(P.integrator.rtol))
