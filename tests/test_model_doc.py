"""docs/model.md §12 against the run it describes: the rim angle and the friction rolling needs.

The tables in §12 are parsed from the document, so the test fails when either the model or
the document changes without the other.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from tripfinger import params as tp
from tripfinger.state import R_from_quat

MODEL_MD = Path(__file__).resolve().parents[1] / "docs" / "model.md"
FINGERS = ("index", "middle", "thumb")


def section(n: int) -> str:
    text = MODEL_MD.read_text(encoding="utf-8")
    m = re.search(rf"^## {n}\. .*?(?=^## |\Z)", text, re.M | re.S)
    assert m, f"docs/model.md has no section {n}"
    return m.group(0)


def tables(text: str) -> list[list[tuple[float, list[str]]]]:
    """Each markdown table of `text` whose first column starts with a time: [(t, cells)]."""
    out, current = [], []
    for line in text.splitlines() + [""]:
        m = re.match(r"\|\s*(\d+(?:\.\d+)?)\s*(?:s\b|\(|\|)", line)
        if m:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            current.append((float(m.group(1)), cells[1:]))
        elif current:
            out.append(current)
            current = []
    return out


def printed(cell: str) -> tuple[float, float]:
    """The number in a cell and half a unit of its last printed digit."""
    s = re.search(r"-?\d+(?:\.\d+)?", cell).group(0)
    decimals = len(s.split(".")[1]) if "." in s else 0
    return float(s), 0.5 * 10.0 ** -decimals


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
    """The run is accurate far beyond the printed digits (rtol 1e-8), so each measured value
    must round to the printed one: within half a unit of its last digit."""
    angle_table, mu_table = tables(section(12))
    assert [t for t, _ in angle_table] == [0.0, 1.0, 10.0] == [t for t, _ in mu_table]
    for (t, angle_cells), (_, mu_cells) in zip(angle_table, mu_table):
        i = int(np.searchsorted(table1_run.t, t - 1e-9))
        angles, mus = rim_and_friction(table1_run, model3, table1, i)
        for f, a, cell in zip(FINGERS, angles, angle_cells):
            want, tol = printed(cell)
            assert abs(a - want) <= tol, (t, f, a, cell)
        for f, mu, cell in zip(FINGERS, mus, mu_cells):
            want, tol = printed(cell)
            assert abs(mu - want) <= tol, (t, f, mu, cell)
    # what §12 says in words: the middle tip is past the rim from 1 s on, the others are not
    _, end = angle_table[-1]
    assert printed(end[1])[0] > 90 and all(printed(c)[0] < 90 for c in (end[0], end[2]))


def test_readme_cites_the_paper_as_model_md_does():
    """Authors and title as the paper's front matter gives them (it names no venue or year),
    the same in the README and docs/model.md."""
    def flat(text: str) -> str:
        return " ".join(text.replace("> ", " ").split())

    cite = ("Kenji Tahara, Suguru Arimoto and Morio Yoshida, *Dynamic Force/Torque Equilibrium "
            "for Stable Grasping by a Triple Robotic Fingers System* (the paper's own text "
            "names no venue or year)")
    readme = MODEL_MD.parents[1] / "README.md"
    assert cite in flat(MODEL_MD.read_text(encoding="utf-8"))
    assert cite in flat(readme.read_text(encoding="utf-8"))
