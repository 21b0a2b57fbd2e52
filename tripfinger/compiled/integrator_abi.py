"""The compiled integrator's call interface in Python: ctypes mirrors of the structs of
csrc/tf_integrator.h (tf_options, tf_cursor, tf_stats, tf_samples, tf_run), field by field and
in the same order, its return codes with the run status each stands for
(tests/test_integrator_abi.py checks both against the header), and the declarations of the
library's entries tf_integrate and tf_integrate_batch."""
from __future__ import annotations

import ctypes

import numpy as np

HEADER = "tf_integrator.h"
# integrator.method → tf_options.method
METHODS = {"dopri5": 0, "dop853": 1}
# tf_integrator.h's return codes. `status` is the run status (tripfinger.run.statuses.Status)
# a code stands for; "caller_error" marks a code only a bug in the caller can produce (never a
# property of the dynamics).
C_STATUSES = (
    {"code": 0, "name": "TF_OK", "status": "success", "doc": "reached t_stop"},
    {"code": 1, "name": "TF_EVENT", "status": "event",
     "doc": "a validity function crossed zero; *t is its located time"},
    {"code": 2, "name": "TF_NONFINITE", "status": "nonfinite",
     "doc": "the state or its derivative became non-finite"},
    {"code": 3, "name": "TF_STEP_FAILED", "status": "integrator_failed",
     "doc": "step size underflow or too many steps"},
    {"code": 4, "name": "TF_EVAL_FAILED", "status": "caller_error",
     "doc": "a generated function returned an error (work memory could not be allocated)"},
    {"code": 5, "name": "TF_OUT_FULL", "status": "caller_error",
     "doc": "output buffer full before t_stop (caller passes a larger one)"},
)
CODES = {e["name"]: e["code"] for e in C_STATUSES}
# A batch run stopped by the caller's cancel flag (tf_integrator.h TF_CANCELLED).
TF_CANCELLED = -1

_d, _l, _i = ctypes.c_double, ctypes.c_long, ctypes.c_int
_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)


class Options(ctypes.Structure):
    """tf_options: the method, its tolerances, the output grid, the step limits."""
    _fields_ = [("method", _i), ("rtol", _d), ("atol", _d), ("dt_out", _d), ("h_max", _d),
                ("max_steps", _l)]


class Cursor(ctypes.Structure):
    """tf_cursor: time, next step size, next sample index, event index."""
    _fields_ = [("t", _d), ("h", _d), ("k_next", _l), ("event_index", _i)]


class Stats(ctypes.Structure):
    """tf_stats: the integrator's counters."""
    _fields_ = [("steps", _l), ("rejected", _l), ("rhs_evaluations", _l),
                ("validity_evaluations", _l)]

    def as_dict(self) -> dict[str, int]:
        return {name: int(getattr(self, name)) for name, _ in self._fields_}


class Samples(ctypes.Structure):
    """tf_samples: where output samples go (t, x, y rows) and how many were written."""
    _fields_ = [("t", _dp), ("x", _dp), ("y", _dp), ("capacity", _i), ("n", _i)]


class Run(ctypes.Structure):
    """tf_run: one run of a batch, its inputs, its per-chunk records and its results."""
    _fields_ = [("options", Options), ("p", _dp), ("x", _dp), ("t_end", _d), ("k_last", _l),
                ("n_chunk", _i), ("max_steps", _l), ("samples", Samples),
                ("chunk_n", _ip), ("chunk_code", _ip), ("chunk_cursor", ctypes.POINTER(Cursor)),
                ("chunk_stats", ctypes.POINTER(Stats)), ("max_chunks", _i), ("n_chunks", _i),
                ("code", _i), ("cursor", Cursor), ("stats", Stats), ("seconds", _d)]


STRUCTS = {"tf_options": Options, "tf_cursor": Cursor, "tf_stats": Stats,
           "tf_samples": Samples, "tf_run": Run}


def ptr(a: np.ndarray):
    """A float64 array's data as double*."""
    return a.ctypes.data_as(_dp)


def samples(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> Samples:
    """A tf_samples over three C-contiguous float64 buffers of the same number of rows."""
    return Samples(ptr(t), ptr(x), ptr(y), len(t), 0)


def declare(lib: ctypes.CDLL) -> None:
    """Argument and return types of the library's integrator entries."""
    P = ctypes.POINTER
    lib.tf_integrate.restype = ctypes.c_int
    lib.tf_integrate.argtypes = [P(Options), _dp, _dp, ctypes.c_double, P(Cursor), P(Samples),
                                 P(Stats)]
    lib.tf_integrate_batch.restype = ctypes.c_int
    lib.tf_integrate_batch.argtypes = [P(Run), ctypes.c_int, ctypes.c_int, P(ctypes.c_int),
                                       P(ctypes.c_int)]
