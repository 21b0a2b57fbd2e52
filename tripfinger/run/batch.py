"""Many closed-loop runs in one call: `simulate_batch`, integrated in compiled code on a
number of POSIX threads the caller chooses (tf_integrate_batch; ctypes releases the GIL for
the call), each run with its own status, certificate and outputs.

Each run is made of the same chunks, with the same tf_integrate calls, as `simulate` makes
them, and the C side records every chunk (its samples, code, cursor and counters); the
certificate (45), the output checks and the statuses are then applied to those records by
the same code as `simulate`'s (tripfinger.run.simulate.finish). So a run's result is
bit-identical to `simulate` of the same parameters, whatever the number of threads.

Runs under Coulomb contact (contact.model = "coulomb") switch contact modes in Python
between chunks: they are made one by one by `simulate`'s own path, after the batch.
"""
from __future__ import annotations

import ctypes
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from ..base.errors import CallerError, ConfigError
from ..compiled import integrator_abi as abi
from ..config.params import Params
from .result import Result
from .simulate import LiveChunks, Run, finish, first_cursor, prepare

# How often the waiting thread wakes to report progress and notice Ctrl-C, s.
POLL = 0.2


class ReplayChunks:
    """The chunks of one batch run as tf_integrate_batch recorded them, fed to `finish` in
    order (what LiveChunks computes call by call)."""

    def __init__(self, rec: abi.Run, buffers: tuple[np.ndarray, np.ndarray, np.ndarray],
                 chunk_n: np.ndarray, chunk_code: np.ndarray, cursors, stats):
        self.rec, self.buffers = rec, buffers
        self.chunk_n, self.chunk_code, self.cursors, self.chunk_stats = (chunk_n, chunk_code,
                                                                         cursors, stats)
        self.j, self.offset = 0, 0
        self.cursor = abi.Cursor.from_buffer_copy(rec.cursor)   # replaced by each chunk's
        self.stats = abi.Stats()

    def next(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        if self.j >= self.rec.n_chunks:
            # only a cancelled run ends before its last chunk was fed (Ctrl-C in the batch)
            raise KeyboardInterrupt
        j, o = self.j, self.offset
        n = int(self.chunk_n[j])
        self.cursor = abi.Cursor.from_buffer_copy(self.cursors[j])
        self.stats = abi.Stats.from_buffer_copy(self.chunk_stats[j])
        self.j, self.offset = j + 1, o + n
        t, x, y = self.buffers
        return int(self.chunk_code[j]), t[o:o + n].copy(), x[o:o + n].copy(), y[o:o + n].copy()

    def restart(self) -> None:
        raise CallerError("a contact-mode transition in a batch run: Coulomb runs are made by "
                          "simulate's own path (a bug in tripfinger; please report it)")

    def wall(self, wall0: float) -> float:
        """The run's own wall time inside the batch, s (measured in C)."""
        return float(self.rec.seconds)


class _Record:
    """The C-side record of one run (a tf_run) and the buffers it points into."""

    def __init__(self, run: Run):
        m = run.model
        rows = run.k_last + run.n_chunk + 3     # every sample, and one chunk's room beyond
        self.buffers = (np.empty(rows), np.empty((rows, m.nx)), np.empty((rows, m.ny)))
        chunks = (run.k_last + 1) // run.n_chunk + 4
        self.chunk_n = np.zeros(chunks, dtype=np.intc)
        self.chunk_code = np.zeros(chunks, dtype=np.intc)
        self.cursors = (abi.Cursor * chunks)()
        self.stats = (abi.Stats * chunks)()
        self.rec = abi.Run()
        r = self.rec
        r.options = run.options
        r.p, r.x = abi.ptr(run.p), abi.ptr(run.x)
        r.t_end, r.k_last, r.n_chunk, r.max_steps = run.params.t_end, run.k_last, run.n_chunk, \
            run.max_steps
        r.samples = abi.samples(*self.buffers)
        ip = ctypes.POINTER(ctypes.c_int)
        r.chunk_n, r.chunk_code = self.chunk_n.ctypes.data_as(ip), self.chunk_code.ctypes.data_as(ip)
        r.chunk_cursor, r.chunk_stats = self.cursors, self.stats
        r.max_chunks = chunks
        r.cursor = first_cursor(run)

    def chunks(self, rec: abi.Run) -> ReplayChunks:
        return ReplayChunks(rec, self.buffers, self.chunk_n, self.chunk_code, self.cursors,
                            self.stats)


def simulate_batch(runs: Sequence[Params], t_end: float | None = None, *, threads: int = 1,
                   rtol: float | None = None, atol: float | None = None,
                   dt_out: float | None = None, check_certificate: bool = True,
                   progress: Callable[[int, int], None] | None = None,
                   errors: str = "raise") -> list[Result | Exception]:
    """Run every parameter set of `runs` (as simulate() would, t_end and the tolerances
    applied to each) with the rolling-contact runs integrated in compiled code on `threads`
    threads; returns one Result per run, in order, each identical to simulate()'s.

    progress(done, total) is called while the batch runs (about every 0.2 s). Ctrl-C stops
    it between chunks: the runs not finished come back with status "interrupted".
    errors = "raise": a run whose configuration or initial state is refused raises (before
    anything is integrated); "return": that run's exception takes its place in the list.
    """
    if errors not in ("raise", "return"):
        raise ConfigError(f"simulate_batch: errors = {errors!r}; expected 'raise' or 'return'")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"simulate_batch: threads = {threads!r}; expected an integer ≥ 1")
    prepared: list[Run | Exception] = []
    for params in runs:
        try:
            prepared.append(prepare(params, t_end, rtol=rtol, atol=atol, dt_out=dt_out))
        except Exception as exc:  # noqa: BLE001 - returned in place of the run if asked
            if errors == "raise":
                raise
            prepared.append(exc)
    total, done = len(prepared), [0]
    out: list[Result | Exception | None] = [r if isinstance(r, Exception) else None
                                            for r in prepared]
    done[0] = sum(isinstance(r, Exception) for r in prepared)
    rolling = [i for i, r in enumerate(prepared) if isinstance(r, Run) and r.switcher is None]
    interrupted = False
    for model in {id(prepared[i].model): prepared[i].model for i in rolling}.values():
        group = [i for i in rolling if prepared[i].model is model]
        interrupted = _integrate(model, [prepared[i] for i in group], threads,
                                 check_certificate, progress, done, total, out, group) \
            or interrupted
    for i, r in enumerate(prepared):
        if out[i] is None:      # Coulomb contact: simulate's path, one by one
            if interrupted:
                out[i] = finish(r, _Cancelled(r), check_certificate, None, time.perf_counter())
                continue
            try:
                out[i] = finish(r, LiveChunks(r), check_certificate, None, time.perf_counter())
            except KeyboardInterrupt:
                interrupted = True
                out[i] = finish(r, _Cancelled(r), check_certificate, None, time.perf_counter())
            done[0] += 1
            if progress is not None:
                progress(done[0], total)
    return out  # type: ignore[return-value]


class _Cancelled(LiveChunks):
    """A run not started because the batch was interrupted."""

    def next(self):
        raise KeyboardInterrupt


def _integrate(model, runs: list[Run], threads: int, check_certificate: bool, progress,
               done: list[int], total: int, out: list, index: list[int]) -> bool:
    """One model's runs through tf_integrate_batch, then each through `finish`; True if the
    batch was interrupted."""
    records = [_Record(r) for r in runs]
    arr = (abi.Run * len(runs))(*[rec.rec for rec in records])
    cancel, finished = ctypes.c_int(0), ctypes.c_int(0)
    rc: list[int] = []
    worker = threading.Thread(target=lambda: rc.append(model.integrate_batch(
        arr, len(runs), threads, ctypes.byref(cancel), ctypes.byref(finished))), daemon=True)
    base = done[0]
    interrupted = False
    worker.start()
    try:
        while worker.is_alive():
            worker.join(POLL)
            if progress is not None:
                progress(base + finished.value, total)
    except KeyboardInterrupt:
        interrupted = True
        cancel.value = 1
        worker.join()
    if rc and rc[0] != 0:
        raise CallerError("tf_integrate_batch could not start its threads (out of memory)")
    wall0 = time.perf_counter()
    for k, (run, rec) in enumerate(zip(runs, records)):
        out[index[k]] = finish(run, rec.chunks(arr[k]), check_certificate, None, wall0)
    done[0] = base + len(runs)
    return interrupted
