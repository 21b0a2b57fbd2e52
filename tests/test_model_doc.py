"""docs/model.md §12 against the run it describes: the rim angle and the friction rolling needs.

The tables of §12 (and README, "The rim and the friction") show numbers that `make docs`
takes from the run's outputs `rim_angle_<finger>` and `mu_<finger>` into
docs/numbers/table1.json (docsgen/sources/table1.py). Here they are recomputed from the
session's Table I run by an independent formula (the dome axis from the link frames, the
face normal from R, λ and f from the outputs) and compared with that file.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from docsgen.compare import assert_matches, stored
from tripfinger.config import params as tp
from tripfinger.config.state import R_from_quat

ROOT = Path(__file__).resolve().parents[1]
MODEL_MD = ROOT / "docs" / "model.md"
FINGERS = ("index", "middle", "thumb")
TIMES = ((0.0, "0"), (1.0, "1s"), (10.0, "10s"))


def rim_and_friction(run, model, params, i: int) -> tuple[list[float], list[float]]:
    """Angle (deg) between each dome axis (link 3's direction) and the direction from the
    tip centre to the contact (−outward face normal); μ_j = |λ_j| / f_j."""
    x = run.x[i]
    kin = model.kinematics(x, tp.pack(params, model.manifest))
    R = R_from_quat(x[model.state["object.quat"].slice])
    angles, mus = [], []
    for f, fm in zip(model.fingers, model.manifest["fingers"]):
        face = fm["face"]
        n_out = face["sign"] * R[:, "XYZ".index(face["normal"])]
        dome = kin[f"frames_{f}"][:, 6:9][:, "xyz".index(fm["link_axis"])]
        angles.append(float(np.degrees(np.arccos(np.clip(dome @ -n_out, -1.0, 1.0)))))
        lam = np.hypot(*(float(np.ravel(run[f"lambda_{a}_{f}"][i])[0]) for a in face["tangents"]))
        mus.append(lam / float(np.ravel(run[f"f_{f}"][i])[0]))
    return angles, mus


def test_rim_angle_and_friction_as_documented(table1_run, model3, table1):
    """Tolerance: the JSON comes from a run at the same defaults (rtol 1e-8), bit-identical on
    one machine; elsewhere the runs differ by at most their global error, which at these
    samples is below 1e-9 relative (measured against rtol 1e-11). 1e-6 = 100·rtol relative
    bounds that with room, far below the printed digits (0.1°, 0.01). The arccos formula
    here and the run's atan2 output agree to rounding at these angles (20°–105°). These are
    table1.json's stored tolerances (docsgen/sources/table1.py TOLERANCE)."""
    want = stored("table1")
    fresh = {}
    for t, tag in TIMES:
        i = int(np.searchsorted(table1_run.t, t - 1e-9))
        assert abs(table1_run.t[i] - t) < 1e-12
        angles, mus = rim_and_friction(table1_run, model3, table1, i)
        for f, a, mu in zip(FINGERS, angles, mus):
            fresh[f"rim_{f}_{tag}"], fresh[f"mu_{f}_{tag}"] = a, mu
    assert_matches("table1", fresh)
    # what §12 says in words: the middle tip is past the rim from 1 s on, the others are not
    for tag in ("1s", "10s"):
        assert want[f"rim_middle_{tag}"] > 90
        assert want[f"rim_index_{tag}"] < 90 and want[f"rim_thumb_{tag}"] < 90
    assert want["rim_middle_0"] < 90


def test_readme_cites_the_paper_as_model_md_does():
    """Authors and title as the paper's front matter gives them (it names no venue or year),
    the same in the README and docs/model.md."""
    def flat(text: str) -> str:
        return " ".join(text.replace("> ", " ").split())

    cite = ("Kenji Tahara, Suguru Arimoto and Morio Yoshida, *Dynamic Force/Torque Equilibrium "
            "for Stable Grasping by a Triple Robotic Fingers System* (the paper's own text "
            "names no venue or year)")
    readme = ROOT / "README.md"
    assert cite in flat(MODEL_MD.read_text(encoding="utf-8"))
    assert cite in flat(readme.read_text(encoding="utf-8"))
