"""The compiled integrator's return codes, declared once: the manifest lists them and codegen
writes them as tf_status.h, which tripfinger/compiled/csrc/integrator.c includes.

`status` is the run status (tripfinger.run.statuses.Status) a code stands for; "caller_error"
marks a code that only a bug in the caller can produce (never a property of the dynamics).
"""
from __future__ import annotations

C_STATUSES = [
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
]


def status_header() -> str:
    """tf_status.h: one #define per code."""
    lines = ["/* Return codes of tf_integrate (derive/statuses.py). */", "#ifndef TF_STATUS_H",
             "#define TF_STATUS_H"]
    width = max(len(s["name"]) for s in C_STATUSES)
    for s in C_STATUSES:
        lines.append(f"#define {s['name']:<{width}} {s['code']}  /* {s['doc']} */")
    lines += ["#endif", ""]
    return "\n".join(lines)
