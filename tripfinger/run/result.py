"""The result of one closed-loop run: its samples (t, x, y in the manifest's layouts), status,
certificate (45), counters and contact record, with access to the state and output blocks by
name; what `simulate` returns and `tripfinger.storage.results.load` reads back."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import certificate as cert
from .statuses import Status
from ..compiled.model import Model, load
from ..config.params import Params, pack
from ..config.state import R_from_quat, velocity_indices


@dataclass
class Result:
    """One closed-loop run, fresh or loaded from a result folder (`results.load` sets
    `folder`, `summary` and `attrs`). Arrays are per output sample (rows) in the manifest's
    layouts."""

    model_name: str
    params: Params
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    status: Status
    message: str
    certificate: cert.Certificate
    wall_time: float
    stats: dict
    initial: str
    event: dict | None = None
    manifest_hash: str = ""
    # First crossings of output checks in "warn" mode (tripfinger.run.limits), in time order.
    warnings: list[dict] = field(default_factory=list)
    # Coulomb contact (docs/model.md §15): transitions, mode_time, final_modes; None: rolling.
    contact: dict | None = None
    _model: Model | None = field(default=None, repr=False, compare=False)
    # The run's parameter vector (config.paramtypes.pack of params for its model): packed
    # once by simulate; packed on first use for a run read back from a folder.
    _p: np.ndarray | None = field(default=None, repr=False, compare=False)
    folder: Path | None = None
    summary: dict | None = field(default=None, repr=False)
    attrs: dict = field(default_factory=dict, repr=False)

    @property
    def model(self) -> Model:
        if self._model is None:
            self._model = load(self.params.model, self.params.contact.model)
        return self._model

    @property
    def p(self) -> np.ndarray:
        """The parameter vector the compiled functions take (the manifest's layout)."""
        if self._p is None:
            self._p = pack(self.params, self.model.manifest)
        return self._p

    @property
    def times(self) -> np.ndarray:
        return self.t

    @property
    def ok(self) -> bool:
        return self.status == Status.SUCCESS

    def state(self, name: str) -> np.ndarray:
        """A state block by name, e.g. "object.x", "thumb.q", "index.N_hat" (samples × size)."""
        s = self.model.state[name]
        return self.x[:, s.slice]

    def output(self, name: str) -> np.ndarray:
        """An output block by name (manifest "outputs"), e.g. "E", "f_index", "lambda_Y_index"."""
        s = self.model.outputs[name]
        out = self.y[:, s.slice]
        return out[:, 0] if s.size == 1 else out

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.model.outputs:
            return self.output(name)
        return self.state(name)

    def names(self) -> list[str]:
        """Every state and output block's name (the manifest's layouts)."""
        return list(self.model.state) + list(self.model.outputs)

    @property
    def velocity(self) -> np.ndarray:
        return self.x[:, velocity_indices(self.model)]

    @property
    def speed(self) -> np.ndarray:
        return self.output("speed")

    def rotation(self) -> np.ndarray:
        """The object's rotation matrix R (object → world) at every sample (samples × 3 × 3)."""
        return np.array([R_from_quat(q) for q in self.state("object.quat")])
