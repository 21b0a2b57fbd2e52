"""`tripfinger sweep`: maps of the stable region of blind grasping, run on Dask.

A sweep file (TOML) names a base configuration (Table I by default) and the axes to vary;
every combination is one closed-loop run, classified by how it ends (docs/model.md §9):

    converged     |v| fell below `threshold` (1e-3) and stayed below until t_end (10 s);
                  its settling time is the first sample after which it stays below
    not_settled   the run succeeded but |v| was still above the threshold at t_end
    contact_lost, left_face, penetration_limit, nonfinite, integrator_failed,
    certificate_failed, past_rim, friction_limit
                                the simulator's statuses (finger and time recorded; the last
                                two only under checks.rim / checks.friction = "stop")
    invalid_initial, unreachable  the initial grasp is outside the model / out of reach
    invalid_config              a combination of axis values that params refuses
    error                       an unexpected exception inside the run (a bug; reported)

Runs are batched into Dask tasks (each worker process loads the compiled library once).
Each finished batch is written at once as a small Parquet part file (atomically), so an
interrupted sweep continues with `--resume`; the final table `runs.parquet` is assembled from
the parts, one row per run, ordered by run number. The sweep file format is documented in
docs/README-sweep.md.

The package, one job per module, each importing only modules before it in this list:
design (axes, grid/zip/Latin-hypercube points), spec (a parsed `Sweep`, its folder's file
names), overrides (per-run overrides, derived and grasp axes), sweepfile (reading and checking
the sweep file), runs (one run and its class, the table's columns), stats (counts, paired
comparisons), maps (class maps over two axes), orchestrate (Dask, Parquet parts, resume).
The command `tripfinger sweep` is tripfinger/commands/sweep_command.py.
"""
from __future__ import annotations

from .design import (CLASSES, HARD_MAX_RUNS, MAX_RUNS, STEPS_PER_SECOND, THRESHOLD, T_END, Axis,
                     Target, expand)
from .maps import write_maps
from .orchestrate import _client, _done_ids, assemble, check_out, check_scheduler, run
from .runs import RESULT_COLUMNS, frame, run_batch, run_one, run_serial, settling_time
from .spec import MANIFEST, PARTS, SUMMARY, TABLE, Sweep
from .stats import summarise, summary_text
from .sweepfile import load_sweep, parse_sweep

__all__ = ["CLASSES", "HARD_MAX_RUNS", "MANIFEST", "MAX_RUNS", "PARTS", "RESULT_COLUMNS",
           "STEPS_PER_SECOND", "SUMMARY", "TABLE", "THRESHOLD", "T_END", "Axis", "Sweep", "Target",
           "_client", "_done_ids", "assemble", "check_out", "check_scheduler",
           "expand", "frame", "load_sweep", "parse_sweep", "run", "run_batch",
           "run_one", "run_serial", "settling_time", "summarise", "summary_text", "write_maps"]
