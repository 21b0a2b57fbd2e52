"""The contact model of a run (docs/model.md §15): `contact.model`, the friction coefficients
and their per-finger overrides, checked, and packed as the Coulomb functions' mode inputs.

    contact.model      "rolling" (default: the rolling constraints of §4 never fail) or
                       "coulomb" (each contact sticks, slips or separates)
    contact.mu_static  μ_s ≥ 0, the static coefficient (required under "coulomb")
    contact.mu_kinetic μ_k, 0 ≤ μ_k ≤ μ_s (default μ_s)
    <finger>.mu_static, <finger>.mu_kinetic   the same for one finger
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..base.errors import ConfigError
from ..base.values import _fmt

CONTACT_MODELS = ("rolling", "coulomb")
CONTACT_KEYS = ["model", "mu_static", "mu_kinetic"]
FINGER_MU_KEYS = ["mu_static", "mu_kinetic"]


def _coefficient(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ConfigError(f"{key} = {_fmt(v)}: expected a friction coefficient, a finite "
                          "number >= 0")
    return float(v)


@dataclass(frozen=True)
class ContactOptions:
    """The contact model and friction coefficients; per_finger holds (finger, μ_s, μ_k)
    overrides (None: the contact.* value)."""

    model: str = "rolling"
    mu_static: float | None = None
    mu_kinetic: float | None = None
    per_finger: tuple[tuple[str, float | None, float | None], ...] = ()

    def __post_init__(self) -> None:
        if self.model not in CONTACT_MODELS:
            raise ConfigError(f"contact.model = {_fmt(self.model)}: must be one of "
                              f"{', '.join(CONTACT_MODELS)}")
        for key, v in (("contact.mu_static", self.mu_static),
                       ("contact.mu_kinetic", self.mu_kinetic)):
            if v is not None:
                _coefficient(key, v)
        for name, mu_s, mu_k in self.per_finger:
            for key, v in ((f"{name}.mu_static", mu_s), (f"{name}.mu_kinetic", mu_k)):
                if v is not None:
                    _coefficient(key, v)

    @property
    def coulomb(self) -> bool:
        return self.model == "coulomb"

    def mu(self, finger: str) -> tuple[float, float]:
        """(μ_s, μ_k) of one finger: its override, else contact.*; μ_k defaults to μ_s."""
        own = next((o for o in self.per_finger if o[0] == finger), (finger, None, None))
        mu_s = own[1] if own[1] is not None else self.mu_static
        if mu_s is None:
            raise ConfigError(f"contact.model = \"coulomb\" needs contact.mu_static (or "
                              f"{finger}.mu_static)")
        mu_k = own[2] if own[2] is not None else self.mu_kinetic
        mu_k = mu_s if mu_k is None else mu_k
        if mu_k > mu_s:
            where = f"{finger}.mu_kinetic" if own[2] is not None else "contact.mu_kinetic"
            raise ConfigError(f"{where} = {mu_k!r}: must not exceed the static coefficient "
                              f"{mu_s!r} of the {finger}")
        return mu_s, mu_k

    def check(self, fingers: list[str]) -> None:
        """Every finger's coefficients resolve (under "coulomb"); raises ConfigError."""
        if self.coulomb:
            for f in fingers:
                self.mu(f)

    def given(self) -> bool:
        """Whether any coefficient was given."""
        return (self.mu_static is not None or self.mu_kinetic is not None
                or any(o[1] is not None or o[2] is not None for o in self.per_finger))

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"model": self.model}
        for k in ("mu_static", "mu_kinetic"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        return out

    def finger_dict(self, finger: str) -> dict:
        own = next((o for o in self.per_finger if o[0] == finger), None)
        if own is None:
            return {}
        return {k: v for k, v in zip(FINGER_MU_KEYS, own[1:]) if v is not None}


def from_values(values: dict[str, Any], fingers: list[str]) -> ContactOptions:
    """ContactOptions from flat configuration values (contact.*, <finger>.mu_*)."""
    model = values.get("contact.model", "rolling")
    if not isinstance(model, str):
        raise ConfigError(f"contact.model = {_fmt(model)}: must be one of "
                          f"{', '.join(CONTACT_MODELS)}")
    per = []
    for f in fingers:
        mu_s, mu_k = (values.get(f"{f}.{k}") for k in FINGER_MU_KEYS)
        if mu_s is not None or mu_k is not None:
            per.append((f, None if mu_s is None else _coefficient(f"{f}.mu_static", mu_s),
                        None if mu_k is None else _coefficient(f"{f}.mu_kinetic", mu_k)))
    opts = ContactOptions(
        model=model,
        mu_static=None if values.get("contact.mu_static") is None
        else _coefficient("contact.mu_static", values["contact.mu_static"]),
        mu_kinetic=None if values.get("contact.mu_kinetic") is None
        else _coefficient("contact.mu_kinetic", values["contact.mu_kinetic"]),
        per_finger=tuple(per))
    opts.check(fingers)
    return opts


def pack_modes(opts: ContactOptions, manifest: dict) -> np.ndarray:
    """The mode inputs of a Coulomb model (manifest "mode_inputs"): every contact sticking,
    its coefficients and the slip direction (1, 0)."""
    block = manifest["mode_inputs"]
    out = np.zeros(block["size"])
    for e in block["layout"]:
        sec, key = e["name"].split(".", 1)
        i = e["offset"] - block["offset"]
        if key == "mu_static":
            out[i] = opts.mu(sec)[0]
        elif key == "mu_kinetic":
            out[i] = opts.mu(sec)[1]
        elif key == "slip_direction":
            out[i] = 1.0
    return out
