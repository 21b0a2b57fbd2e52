"""Integrate the closed loop — controller (34), adaptive law (33) — inside compiled code.

The compiled integrator (csrc/integrator.c: DOP853 by default, or Dormand–Prince 5(4))
advances the state, writes output samples on a fixed grid and locates validity events;
Python calls it once per chunk of samples to check the certificate (45), update progress
and honour Ctrl-C.
"""
from __future__ import annotations

import copy
import ctypes
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from . import certificate as cert
from ..compiled import integrator_abi as abi
from . import limits, modes
from ..base.errors import ConfigError
from .result import Result
from .statuses import Status, c_status
from ..compiled.model import Model, load
from ..config.params import MAX_C_LONG, STEPS_PER_SECOND, Params, pack, table1
from ..config.state import InitialState, check_validity, initial_state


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
    run = prepare(params, t_end, rtol=rtol, atol=atol, dt_out=dt_out, x0=x0, chunk=chunk,
                  initial=initial)
    wall0 = time.perf_counter()
    return finish(run, LiveChunks(run), check_certificate, progress, wall0)


@dataclass
class Run:
    """One run set up: its parameters, compiled model, packed parameters, initial state and
    the chunking of its output grid (the same for simulate and simulate_batch)."""
    params: Params
    model: Model
    p: np.ndarray
    x: np.ndarray               # the state, advanced in place by the integrator
    initial_report: str
    switcher: modes.Switcher | None
    n_chunk: int                # output samples per call of the integrator
    k_last: int                 # grid index of the last sample at or before t_end
    max_steps: int              # accepted steps of the whole run

    @property
    def options(self) -> abi.Options:
        o = self.params.integrator
        return abi.Options(abi.METHODS[o.method], o.rtol, o.atol, o.dt_out, o.h_max,
                           self.max_steps)

    def t_stop(self, k_next: int) -> float:
        """The end of the chunk that starts at grid index k_next (what tf_integrate_batch's
        run_one computes the same way)."""
        dt, t_end = self.params.integrator.dt_out, self.params.t_end
        if k_next > self.k_last:
            return t_end
        return min((k_next + self.n_chunk - 1) * dt, self.k_last * dt)


def prepare(params: Params | None = None, t_end: float | None = None, *,
            rtol: float | None = None, atol: float | None = None,
            dt_out: float | None = None, x0: np.ndarray | None = None,
            chunk: float = 0.05, initial: InitialState | None = None) -> Run:
    """Set up one run as simulate() does (arguments as simulate's): the errors of a bad
    configuration or initial state are raised here."""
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
    n_chunk = max(1, min(int(round(chunk / opts.dt_out)), n_samples))  # buffers bounded too
    k_last = int(np.floor(t_end / opts.dt_out * (1 + 1e-12)))
    max_steps = opts.max_steps or min(MAX_C_LONG, max(100_000, int(STEPS_PER_SECOND * t_end)))
    return Run(params, model, p, np.ascontiguousarray(x), initial_report, switcher, n_chunk,
               k_last, max_steps)


def first_cursor(run: Run) -> abi.Cursor:
    """Where every run's integration starts: t = 0, the first step min(1e-5 s, dt_out)."""
    return abi.Cursor(0.0, min(1e-5, run.params.integrator.dt_out), 0, -1)


class LiveChunks:
    """The chunks of a run as tf_integrate computes them, one call per chunk."""

    def __init__(self, run: Run):
        self.run = run
        self.cursor = first_cursor(run)
        self.stats = abi.Stats()
        rows = run.n_chunk + 2
        self.buf = (np.empty(rows), np.empty((rows, run.model.nx)), np.empty((rows, run.model.ny)))
        self.samples = abi.samples(*self.buf)
        self._p, self._x = abi.ptr(run.p), abi.ptr(run.x)   # both change in place only

    def next(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """Integrate one more chunk: (code, t, x, y of its samples)."""
        run = self.run
        opt = run.options
        opt.max_steps = max(1, run.max_steps - self.stats.steps)
        rc = run.model.integrate(ctypes.byref(opt), self._p, self._x,
                                 run.t_stop(self.cursor.k_next), ctypes.byref(self.cursor),
                                 ctypes.byref(self.samples), ctypes.byref(self.stats))
        n = self.samples.n
        return rc, self.buf[0][:n].copy(), self.buf[1][:n].copy(), self.buf[2][:n].copy()

    def restart(self) -> None:
        """The dynamics changed (a contact mode switched): restart with a cautious step."""
        self.cursor.h = min(self.cursor.h, 1e-5)

    def wall(self, wall0: float) -> float:
        """The run's wall time, s: since wall0, when the chunks began."""
        return time.perf_counter() - wall0


# Chunks checked together: the certificate and the output checks run once per CHECK_EVERY
# chunks (fewer small NumPy calls); a group with a violation or a stop is re-checked chunk by
# chunk, so the result is the same as checking every chunk.
CHECK_EVERY = 10


class Checks:
    """The certificate (45) and the output checks of one run, fed chunk by chunk or a group of
    chunks at once (both monitors find the same first violation however the samples are
    split), with snapshots to re-check a group chunk by chunk."""

    def __init__(self, run: Run, check_certificate: bool):
        model, opts = run.model, run.params.integrator
        self.on = check_certificate
        self.monitor = cert.Monitor(opts.rtol, opts.atol)
        self.limits = limits.Monitor(model, run.params.checks)
        self.slot_E = model.outputs["E"].offset
        c = model.manifest["constraints"]
        self.slot_Av = slice(model.outputs[f"Av_{c[0]}"].offset,
                             model.outputs[f"Av_{c[-1]}"].offset + 1)
        self.slot_speed = model.outputs["speed"].offset
        self.i_diss = model.state["dissipated"].offset

    def certificate(self, x: np.ndarray, y: np.ndarray) -> tuple[int, str] | None:
        if not (self.on and len(y)):
            return None
        return self.monitor.update(y[:, self.slot_E], x[:, self.i_diss], y[:, self.slot_Av],
                                   y[:, self.slot_speed])

    def snapshot(self) -> tuple:
        lim = copy.copy(self.limits)
        lim.crossed = dict(self.limits.crossed)
        return copy.copy(self.monitor), lim

    def restore(self, snap: tuple) -> None:
        self.monitor, self.limits = snap


def finish(run: Run, chunks, check_certificate: bool,
           progress: Callable[[float, float], None] | None, wall0: float) -> Result:
    """Feed the chunks of a run (LiveChunks, or a batch's records) through the certificate
    (45), the output checks and the contact-mode switcher, in order, into its Result."""
    model, p, xbuf, params = run.model, run.p, run.x, run.params
    opts, t_end, switcher = params.integrator, params.t_end, run.switcher
    nx, ny = model.nx, model.ny
    ts, xs, ys = [], [], []
    out = {"status": Status.SUCCESS, "message": "", "event": None}
    checks = Checks(run, check_certificate)
    ok_code = abi.CODES["TF_OK"]
    pending: list[tuple] = []        # chunks integrated, not yet checked: (code, t, x, y, cursor, stats)
    last = [abi.Cursor.from_buffer_copy(chunks.cursor), abi.Stats()]   # of the chunk in hand

    def one(chunk, check: bool) -> bool:
        """simulate's handling of one chunk (checks unless `check` is False: the group already
        passed them); True: the run ends here."""
        rc, t_c, x_c, y_c, cur, st = chunk
        last[:] = [cur, st]
        n = len(t_c)
        t, ev = cur.t, cur.event_index
        if n:
            ts.append(t_c)
            xs.append(x_c)
            ys.append(y_c)
        status_c = c_status(rc)
        bad = checks.certificate(x_c, y_c) if check else None
        if bad is not None:
            i_bad, what = bad
            _truncate(ts, xs, ys, sum(len(c) for c in ts) - n + i_bad + 1)
            out.update(status=Status.CERTIFICATE_FAILED,
                       message=f"certificate failed at t = {ts[-1][-1]:.6g} s: {what}")
            return True
        stop = checks.limits.update(t_c, y_c) if check and n else None
        if stop is not None:
            i_stop, event = stop
            _truncate(ts, xs, ys, sum(len(c) for c in ts) - n + i_stop + 1)
            status = Status(event["status"])
            out.update(status=status, event=event,
                       message=f"{limits.describe(event)} ({status.hint})")
            return True
        if status_c == "event" and model.checks[ev]["status"] == "transition":
            chatter = switcher.on_event(float(t), xbuf, model.checks[ev])
            if chatter is not None:
                out.update(status=Status.CHATTERING,
                           message=f"{chatter} ({Status.CHATTERING.hint})",
                           event={"t": float(t), "finger": model.checks[ev]["finger"],
                                  "quantity": "contact modes chattering"})
                _append(ts, xs, ys, model, float(t), xbuf, p)
                return True
            chunks.restart()
            return False
        if status_c == "event":
            status, event = _event_status(model.checks[ev])
            event["t"] = float(t)
            out.update(status=status, event=event,
                       message=f"{event['finger']}: {event['quantity']} at t = {t:.6g} s "
                               f"({status.hint})")
            _append(ts, xs, ys, model, float(t), xbuf, p)
            checks.limits.update(ts[-1], ys[-1])
            return True
        if status_c != Status.SUCCESS:
            status = Status(status_c)
            out.update(status=status, message=f"{status} at t = {t:.6g} s: {status.hint}",
                       event={"t": float(t)} if status == Status.NONFINITE else None)
            return True
        if t >= t_end:
            if not ts or ts[-1][-1] < t_end - 1e-12 * max(1.0, t_end):
                _append(ts, xs, ys, model, float(t), xbuf, p)
                checks.limits.update(ts[-1], ys[-1])
            return True
        return False

    def flush() -> bool:
        """Check the pending chunks as one group; if the group has a violation or a stop,
        re-check it chunk by chunk from the monitors' state before it."""
        group = pending[:]
        pending.clear()
        if not group:
            return False
        snap = checks.snapshot()
        x_g = np.concatenate([c[2] for c in group])
        y_g = np.concatenate([c[3] for c in group])
        t_g = np.concatenate([c[1] for c in group])
        passed = checks.certificate(x_g, y_g) is None and (
            not len(t_g) or checks.limits.update(t_g, y_g) is None)
        if not passed:
            checks.restore(snap)
        for chunk in group:
            if one(chunk, check=not passed):
                return True
        return False

    in_c = False   # Ctrl-C while integrating or in progress() (else: while checking a group)
    try:
        while True:
            try:
                rc, t_c, x_c, y_c = chunks.next()
                cur = abi.Cursor.from_buffer_copy(chunks.cursor)
                pending.append((rc, t_c, x_c, y_c, cur,
                                abi.Stats.from_buffer_copy(chunks.stats)))
                if progress is not None:
                    progress(float(cur.t), t_end)
            except KeyboardInterrupt:
                in_c = True
                if not flush():      # the chunks so far are handled as they would have been
                    raise
                break
            if rc == ok_code and cur.t < t_end and len(pending) < CHECK_EVERY:
                continue
            if flush():
                break
    except KeyboardInterrupt:
        pending.clear()
        out.update(status=Status.INTERRUPTED,
                   message=f"interrupted by the user at t = {chunks.cursor.t:.6g} s")
        if in_c:   # the counters of every chunk integrated
            last[1] = abi.Stats.from_buffer_copy(chunks.stats)
    status, message, event = out["status"], out["message"], out["event"]
    limit_monitor = checks.limits
    slot_E = model.outputs["E"].slice
    slot_Av, i_diss = checks.slot_Av, checks.i_diss
    slot_speed = model.outputs["speed"].slice
    wall = chunks.wall(wall0)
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
                  stats=last[1].as_dict(), initial=run.initial_report, event=event,
                  manifest_hash=model.hash, warnings=limit_monitor.warnings(),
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
