"""Smooth objects (docs/README-objects.md "Smooth convex objects"): the three examples of
examples/objects/ (sphere, ellipsoid, superellipsoid) for 10 s on three_finger_surface —
status, certificate, settling, final forces, the holonomic residual — and the polyhedral
box (examples/objects/box.toml) for comparison."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from tripfinger.config import params as tp
from tripfinger.run.settling import settling_time
from tripfinger.run.simulate import simulate

from ..output import Output
from docsgen import tolerance as tol
from docsgen.tables import Table

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ("sphere", "ellipsoid", "superellipsoid", "box")
T_END = 10.0
COMMAND = ("tripfinger simulate --config examples/objects/{sphere,ellipsoid,superellipsoid,box}"
           ".toml --t-end 10")



# How far a re-run may move each number (docs/numbers/surface.json; no freshness test re-runs
# this source today, so this is the rule `make docs` output is held to when one does).
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-6, "runs at rtol 1e-8: another machine's rounding grows to 100·rtol"))
def run_numbers(res) -> dict:
    """The numbers the docs show of one 10 s run."""
    fingers = res.model.fingers
    out = {"status": str(res.status),
           "certificate": "passed" if res.certificate.passed else "FAILED",
           "balance": float(res.certificate.balance_residual),
           "speed": float(res.speed[-1]),
           "settle": settling_time(res.t, res.speed)}
    for f in fingers:
        out[f"f_{f}"] = float(np.ravel(res.output(f"f_{f}"))[-1])
        out[f"mu_{f}"] = float(np.ravel(res.output(f"mu_{f}"))[-1])
    if f"chart_residual_{fingers[0]}" in res.model.outputs:
        out["residual"] = max(float(np.abs(res.output(f"chart_residual_{f}")).max())
                              for f in fingers)
    return out


def produce(out: Output) -> None:
    for name in EXAMPLES:
        data = tomllib.loads((ROOT / "examples" / "objects" / f"{name}.toml").read_text())
        res = simulate(tp.from_dict(data), t_end=T_END)
        for k, v in run_numbers(res).items():
            if v is not None:
                out.set(f"{name}_{k}", v)


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "examples": Table(
        ["case", "status", "certificate", "balance residual", "settling [s]",
         "\\|v\\| at 10 s", "f at 10 s (index, middle, thumb) [N]", "μ needed at 10 s",
         "max \\|g\\| [m²]"],
        [["sphere, R = 12.9 mm",
              "{sphere_status}",
              "{sphere_certificate}",
              "{sphere_balance:.1e}",
              "{sphere_settle:.2f}",
              "{sphere_speed:.1e}",
              "{sphere_f_index:.3f}, {sphere_f_middle:.3f}, {sphere_f_thumb:.3f}",
              "{sphere_mu_index:.2f}, {sphere_mu_middle:.2f}, {sphere_mu_thumb:.2f}",
              "{sphere_residual:.1e}"]]
        + [["ellipsoid 1 : 1 : 1.5",
              "{ellipsoid_status}",
              "{ellipsoid_certificate}",
              "{ellipsoid_balance:.1e}",
              "{ellipsoid_settle:.2f}",
              "{ellipsoid_speed:.1e}",
              "{ellipsoid_f_index:.3f}, {ellipsoid_f_middle:.3f}, {ellipsoid_f_thumb:.3f}",
              "{ellipsoid_mu_index:.2f}, {ellipsoid_mu_middle:.2f}, {ellipsoid_mu_thumb:.2f}",
              "{ellipsoid_residual:.1e}"]]
        + [["superellipsoid, exponents 0.5",
              "{superellipsoid_status}",
              "{superellipsoid_certificate}",
              "{superellipsoid_balance:.1e}",
              "{superellipsoid_settle:.2f}",
              "{superellipsoid_speed:.1e}",
              "{superellipsoid_f_index:.3f}, {superellipsoid_f_middle:.3f}, {superellipsoid_f_thumb:.3f}",
              "{superellipsoid_mu_index:.2f}, {superellipsoid_mu_middle:.2f}, {superellipsoid_mu_thumb:.2f}",
              "{superellipsoid_residual:.1e}"]]
        + [["box (polyhedral model)",
              "{box_status}",
              "{box_certificate}",
              "{box_balance:.1e}",
              "{box_settle:.2f}",
              "{box_speed:.1e}",
              "{box_f_index:.3f}, {box_f_middle:.3f}, {box_f_thumb:.3f}",
              "{box_mu_index:.2f}, {box_mu_middle:.2f}, {box_mu_thumb:.2f}",
              "–"]]),
}
