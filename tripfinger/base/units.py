"""The units of what a result folder holds (docs/model.md §13: SI throughout).

trajectory.h5: every dataset carries `unit` and `description` attributes, from the model's
manifest for the state and output blocks (`dataset_attrs`). summary.json: its "units" map
(`SUMMARY_UNITS`) gives the unit of every number, keyed by the number's path with dots
("final.f" covers final.f.index, final.f.middle, ...; "warnings.t" each warning's t).
"1" marks a pure number (a count, a ratio, a rotation matrix entry). |v| ("speed") has
mixed units: it is the Euclidean norm over rad/s and m/s entries alike (the manifest says
exactly how it is formed), used only to scale tolerances.
"""
from __future__ import annotations

TIME_ATTRS = {"unit": "s", "description": "time of each output sample"}

SPEED_UNIT = "mixed: rad/s and m/s entries in one norm (see the manifest's speed)"
RECORD_LIMIT = "the record's own unit (its `unit` field)"

SUMMARY_UNITS = {
    "format": "1",
    "fingers": "1",
    "t_end": "s",
    "t_reached": "s",
    "samples": "1",
    "wall_time_s": "s",
    "stats": "1",
    "certificate.max_dE_dt": "W",
    "certificate.balance_residual": "1 (relative to |E0|)",
    "certificate.max_energy_increase": "1 (relative to |E0|)",
    "certificate.max_constraint_residual": "m/s",
    "certificate.balance_tolerance": "1 (relative to |E0|)",
    "certificate.drift_tolerance": "m/s",
    "certificate.E0": "J",
    "final.t": "s",
    "final.x": "m",
    "final.R": "1",
    "final.f": "N",
    "final.lambda": "N",
    "final.delta_r": "m",
    "final.contact_coords": "m",
    "final.speed": SPEED_UNIT,
    "event.t": "s",
    "event.limit": RECORD_LIMIT,
    "warnings.t": "s",
    "warnings.limit": RECORD_LIMIT,
}


def unit_of(path: str, units: dict[str, str] = SUMMARY_UNITS) -> str | None:
    """The unit of the number at dotted `path` (list indices left out): the entry of the path
    itself or of its nearest ancestor; None if there is none."""
    parts = path.split(".")
    for k in range(len(parts), 0, -1):
        hit = units.get(".".join(parts[:k]))
        if hit is not None:
            return hit
    return None


def dataset_attrs(manifest: dict) -> dict[str, dict[str, str]]:
    """unit and description of each state and output block of a model, by block name."""
    return {e["name"]: {"unit": e["unit"] or "1", "description": e["doc"]}
            for e in manifest["state"]["layout"] + manifest["outputs"]["layout"]}


# The configuration's initial-state keys and the state block each one starts (docs/model.md §9).
INITIAL_STATE = {"q0": "q", "qd0": "qd", "x0": "x", "xd0": "xd", "w0": "w"}
GRASP_UNITS = {"grasp.x": "m", "grasp.rotvec": "rad", "grasp.delta_r": "m", "grasp.R": "1",
               "object.R0": "1"}


def key_unit(manifest: dict, key: str) -> str | None:
    """The unit of a configuration key (a sweep axis, `--set`): a parameter block's unit from
    the manifest, an initial value's from the state block it starts, the grasp keys' own;
    component indices ("[0]") are ignored. None when the key has no unit to state."""
    key = key.split("[", 1)[0]
    if key in GRASP_UNITS:
        return GRASP_UNITS[key]
    blocks = {e["name"]: e["unit"] for e in manifest["parameters"]["layout"]}
    owner, _, leaf = key.rpartition(".")
    if leaf in INITIAL_STATE:
        blocks = {e["name"]: e["unit"] for e in manifest["state"]["layout"]}
        key = f"{owner}.{INITIAL_STATE[leaf]}"
    return blocks.get(key) or None
