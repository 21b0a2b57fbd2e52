"""Integrate the closed loop — controller (34), adaptive law (33) — inside compiled code.

The compiled integrator (csrc/integrator.c: DOP853 by default, or Dormand–Prince 5(4))
advances the state, writes output samples on a fixed grid and locates validity events;
Python calls it once per chunk of samples to check the certificate (45), update progress
and honour Ctrl-C.
"""
from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import certificate as cert
from . import limits, modes
from ..base.errors import ConfigError
from .statuses import STATUSES, Status, c_status  # noqa: F401 (STATUSES re-exported)
from ..compiled.model import Model, load
from ..config.params import MAX_C_LONG, STEPS_PER_SECOND, Params, pack, table1
from ..config.state import InitialState, R_from_quat, check_validity, initial_state, velocity_indices


# Output samples per run, bounded before anything is allocated: a sample is 1 + nx + ny
# doubles (122 for three fingers, about 1 kB), so 10⁶ samples hold about 1 GB (README).
MAX_SAMPLES = 1_000_000


def check_sample_count(t_end: float, dt_out: float) -> int:
    """The number of output samples of a run, refused (ConfigError) above MAX_SAMPLES."""
    n = t_end / dt_out
    if not math.isfinite(n) or n + 1 > MAX_SAMPLES:
        raise ConfigError(f"t_end / integrator.dt_out = {t_end:g} / {dt_out:g}: "
                          f"{n:.3g} output samples, more than the limit of {MAX_SAMPLES} "
                          "(about 1 kB each in memory); raise dt_out or shorten t_end")
    return int(n) + 1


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


def simulate(params: Params | None = None, t_end: float | None = None, *,
             rtol: float | None = None, atol: float | None = None,
             dt_out: float | None = None, x0: np.ndarray | None = None,
             progress: Callable[[float, float], None] | None = None,
             check_certificate: bool = True, chunk: float = 0.05,
             initial: InitialState | None = None) -> Result:
    """Run the closed loop from `params` (Table I by default) for t_end seconds.

    rtol, atol, dt_out override params.integrator; x0 (a full state vector, velocities
    already consistent) overrides the initial state built from params; `initial` is that
    state when the caller built it already (state.initial_state of the same params and model:
    a command checks it before any file is written and the run does not build it twice).
    progress(t, t_end)
    is called after each chunk. The run stops at the first validity event or certificate
    violation; its status says which (see STATUSES) and the samples so far are kept.
    """
    params = params or table1()
    opts = params.integrator
    opts = replace(opts, **{k: v for k, v in (("rtol", rtol), ("atol", atol),
                                               ("dt_out", dt_out)) if v is not None})
    t_end = params.t_end if t_end is None else t_end
    params = replace(params, integrator=opts, t_end=float(t_end))
    n_samples = check_sample_count(params.t_end, opts.dt_out)
    model = load(params.model_name, params.contact.model)
    p = pack(params, model.manifest)
    if x0 is None:
        ini = initial if initial is not None else initial_state(model, params, p)
        x = ini.x.copy()
        initial_report = ini.report()
    else:
        x = np.array(x0, dtype=float)
        check_validity(model, x, p)
        initial_report = "initial state given directly"

    switcher = modes.Switcher(model, params, p, opts.rtol, opts.atol) if params.contact.coulomb \
        else None
    if switcher is not None:
        switcher.start(x)
    nx, ny = model.nx, model.ny
    n_chunk = max(1, min(int(round(chunk / opts.dt_out)), n_samples))  # buffers bounded too
    k_last = int(np.floor(t_end / opts.dt_out * (1 + 1e-12)))
    ts, xs, ys = [], [], []
    t = ctypes.c_double(0.0)
    k_next = ctypes.c_long(0)
    h = ctypes.c_double(min(1e-5, opts.dt_out))
    n_out = ctypes.c_int(0)
    ev = ctypes.c_int(-1)
    stats = np.zeros(4, dtype=np.int64)
    out_t = np.empty(n_chunk + 2)
    out_x = np.empty((n_chunk + 2, nx))
    out_y = np.empty((n_chunk + 2, ny))
    dp = ctypes.POINTER(ctypes.c_double)
    status, message, event = Status.SUCCESS, "", None
    monitor = cert.Monitor(opts.rtol, opts.atol)
    limit_monitor = limits.Monitor(model, params.checks)
    max_steps = opts.max_steps or min(MAX_C_LONG, max(100_000, int(STEPS_PER_SECOND * t_end)))
    integrate = model.integrators[opts.method]
    slot_E = model.outputs["E"].slice
    slot_Av = slice(model.outputs[f"Av_{model.manifest['constraints'][0]}"].offset,
                    model.outputs[f"Av_{model.manifest['constraints'][-1]}"].offset + 1)
    slot_speed = model.outputs["speed"].slice
    i_diss = model.state["dissipated"].offset
    wall0 = time.perf_counter()
    xbuf = np.ascontiguousarray(x)
    try:
        while True:
            t_stop = min((k_next.value + n_chunk - 1) * opts.dt_out, k_last * opts.dt_out)
            if k_next.value > k_last:
                t_stop = t_end
            rc = integrate(
                p.ctypes.data_as(dp), xbuf.ctypes.data_as(dp), ctypes.byref(t), t_stop,
                opts.dt_out, ctypes.byref(k_next), opts.rtol, opts.atol, ctypes.byref(h),
                opts.h_max, max(1, max_steps - int(stats[0])), out_t.ctypes.data_as(dp),
                out_x.ctypes.data_as(dp),
                out_y.ctypes.data_as(dp), len(out_t), ctypes.byref(n_out), ctypes.byref(ev),
                stats.ctypes.data_as(ctypes.POINTER(ctypes.c_long)))
            n = n_out.value
            if n:
                ts.append(out_t[:n].copy())
                xs.append(out_x[:n].copy())
                ys.append(out_y[:n].copy())
            status_c = c_status(model, rc)
            if check_certificate and n:
                yy = ys[-1]
                bad = monitor.update(yy[:, slot_E][:, 0], xs[-1][:, i_diss], yy[:, slot_Av],
                                     yy[:, slot_speed][:, 0])
                if bad is not None:
                    i_bad, what = bad
                    _truncate(ts, xs, ys, sum(len(c) for c in ts) - n + i_bad + 1)
                    status = Status.CERTIFICATE_FAILED
                    message = f"certificate failed at t = {ts[-1][-1]:.6g} s: {what}"
                    break
            if n:
                stop = limit_monitor.update(ts[-1], ys[-1])
                if stop is not None:
                    i_stop, event = stop
                    _truncate(ts, xs, ys, sum(len(c) for c in ts) - n + i_stop + 1)
                    status = Status(event["status"])
                    message = f"{limits.describe(event)} ({status.hint})"
                    break
            if progress is not None:
                progress(float(t.value), t_end)
            if status_c == "event" and model.checks[ev.value]["status"] == "transition":
                chatter = switcher.on_event(float(t.value), xbuf, model.checks[ev.value])
                if chatter is not None:
                    status, message = Status.CHATTERING, f"{chatter} ({Status.CHATTERING.hint})"
                    event = {"t": float(t.value), "finger": model.checks[ev.value]["finger"],
                             "quantity": "contact modes chattering"}
                    _append(ts, xs, ys, model, float(t.value), xbuf, p)
                    break
                h.value = min(h.value, 1e-5)   # the dynamics changed: restart cautiously
                continue
            if status_c == "event":
                status, event = _event_status(model.checks[ev.value])
                event["t"] = float(t.value)
                message = (f"{event['finger']}: {event['quantity']} at t = {t.value:.6g} s "
                           f"({status.hint})")
                _append(ts, xs, ys, model, float(t.value), xbuf, p)
                limit_monitor.update(ts[-1], ys[-1])
                break
            if status_c != Status.SUCCESS:
                status = Status(status_c)
                message = f"{status} at t = {t.value:.6g} s: {status.hint}"
                if status == Status.NONFINITE:
                    event = {"t": float(t.value)}
                break
            if t.value >= t_end:
                if not ts or ts[-1][-1] < t_end - 1e-12 * max(1.0, t_end):
                    _append(ts, xs, ys, model, float(t.value), xbuf, p)
                    limit_monitor.update(ts[-1], ys[-1])
                break
    except KeyboardInterrupt:
        status, message = Status.INTERRUPTED, f"interrupted by the user at t = {t.value:.6g} s"
    wall = time.perf_counter() - wall0
    T = np.concatenate(ts) if ts else np.empty(0)
    X = np.concatenate(xs) if xs else np.empty((0, nx))
    Y = np.concatenate(ys) if ys else np.empty((0, ny))
    # the after-the-fact check of the kept samples: the same rules as the monitor's
    certificate = cert.certify(Y[:, slot_E][:, 0], Y[:, model.outputs["dE_dt"].offset],
                               X[:, i_diss], Y[:, slot_Av], Y[:, slot_speed][:, 0],
                               opts.rtol, opts.atol)
    if status == Status.SUCCESS and check_certificate and not certificate.passed:
        status, message = Status.CERTIFICATE_FAILED, "certificate failed at the end of the run"
    if status == Status.SUCCESS:
        message = f"success: {t_end:g} s simulated"
    return Result(model_name=model.name, params=params, t=T, x=X, y=Y, status=status,
                  message=message, certificate=certificate, wall_time=wall,
                  stats={"steps": int(stats[0]), "rejected": int(stats[1]),
                         "rhs_evaluations": int(stats[2]), "validity_evaluations": int(stats[3])},
                  initial=initial_report, event=event, manifest_hash=model.hash,
                  warnings=limit_monitor.warnings(),
                  contact=None if switcher is None else switcher.summary(
                      float(T[-1]) if len(T) else 0.0),
                  _model=model, _p=p)


def _event_status(check: dict) -> tuple[Status, dict]:
    """The status and event record of a crossed validity check (a manifest record)."""
    status = Status(check["status"])
    quantity = {Status.CONTACT_LOST: "contact lost (delta_r = 0)",
                Status.PENETRATION_LIMIT: "delta_r reached r"}.get(
        status, f"contact coordinate {check['quantity']} reached the face's {check['bound']} "
                "edge")
    return status, {"finger": check["finger"], "quantity": quantity, "check": check["name"]}


def _append(ts, xs, ys, model: Model, t: float, x: np.ndarray, p: np.ndarray) -> None:
    ts.append(np.array([t]))
    xs.append(x.copy()[None, :])
    ys.append(model.outputs_of(x, p)[None, :])


def _truncate(ts, xs, ys, n_keep: int) -> None:
    T = np.concatenate(ts)[:n_keep]
    X = np.concatenate(xs)[:n_keep]
    Y = np.concatenate(ys)[:n_keep]
    ts[:], xs[:], ys[:] = [T], [X], [Y]
