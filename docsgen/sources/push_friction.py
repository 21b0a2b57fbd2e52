"""The push map under Coulomb contact (docs/README-friction.md, "Pushes"): the pushes of
examples/push.toml on a coarser grid (object.xd0 x and z in {−1, −0.5, 0, 0.5, 1} m/s,
made consistent with the contacts as there), for three and two fingers, under rolling
contact and under Coulomb contact at μ = 0.5 and 1. A push "holds" when the run reaches 10 s
and settles (|v| < 1e-3 at the end, the sweep's "converged"). Counts per hand and model, and
how the runs that do not hold end.
"""
from __future__ import annotations

from collections import Counter

from tripfinger.config.params import from_dict
from tripfinger.run.settling import settling_time
from tripfinger.run.simulate import simulate
from docsgen import tolerance as tol
from docsgen.tables import Table

COMMAND = ("tripfinger simulate --set fingers=F --set object.xd0=[VX, 0, VZ] --t-end 10, "
           "VX, VZ in -1, -0.5, 0, 0.5, 1 m/s, F = 2, 3, rolling and --set "
           "contact.model=coulomb --set contact.mu_static=0.5 or 1")


# tests/test_coulomb.py reads it from push_friction.json: the same code gives the same outcomes.
TOLERANCE = tol.Tolerances(
    default=tol.exact("counts and outcomes of deterministic runs"))
SPEEDS = (-1.0, -0.5, 0.0, 0.5, 1.0)
T_END = 10.0
MODELS = {"rolling": {}, "mu05": {"contact.model": "coulomb", "contact.mu_static": 0.5},
          "mu1": {"contact.model": "coulomb", "contact.mu_static": 1.0}}


def outcome(res) -> str:
    if not res.ok:
        return str(res.status)
    return "holds" if settling_time(res.t, res.speed, 1e-3) is not None else "not_settled"


def runs() -> dict[tuple[int, str], list[str]]:
    out: dict[tuple[int, str], list[str]] = {}
    for fingers in (3, 2):
        for name, over in MODELS.items():
            out[(fingers, name)] = [
                outcome(simulate(from_dict(overrides={"fingers": fingers,
                                                      "object.xd0": [vx, 0.0, vz], **over}),
                                 T_END))
                for vx in SPEEDS for vz in SPEEDS]
    return out


def numbers(rs: dict) -> dict:
    out: dict = {"pushes": len(SPEEDS) ** 2}
    for (fingers, name), outcomes in rs.items():
        c = Counter(outcomes)
        out[f"f{fingers}_{name}_holds"] = c["holds"]
        out[f"f{fingers}_{name}_other"] = ", ".join(
            f"{n} {k}" for k, n in sorted(c.items()) if k != "holds") or "none"
    return out


def produce(out) -> None:
    out.update(numbers(runs()))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "pushes": Table(
        ["hand", "rolling", "Coulomb, μ = 0.5", "Coulomb, μ = 1"],
        [["three fingers, holds",
              "{f3_rolling_holds:d}",
              "{f3_mu05_holds:d}",
              "{f3_mu1_holds:d}"]]
        + [["three fingers, the others",
              "{f3_rolling_other:s}",
              "{f3_mu05_other:s}",
              "{f3_mu1_other:s}"]]
        + [["two fingers, holds",
              "{f2_rolling_holds:d}",
              "{f2_mu05_holds:d}",
              "{f2_mu1_holds:d}"]]
        + [["two fingers, the others",
              "{f2_rolling_other:s}",
              "{f2_mu05_other:s}",
              "{f2_mu1_other:s}"]]),
}
