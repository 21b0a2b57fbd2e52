"""Named phase boundaries where a test can stop the program (fault-injection tests).

With TRIPFINGER_TEST_PAUSE_AT=<phase> and TRIPFINGER_TEST_PAUSE_DIR=<dir> (holding two FIFOs,
`reached` and `go`), `pause_point(<phase>)` writes the phase's name into `reached` and then
blocks opening `go` until the test opens it (to let the program go on) or signals the process
(SIGINT, SIGKILL). It stops once per process. Nothing sleeps; without the variables
`pause_point` does nothing.

Phases: simulate.integrating (after the first chunk of samples), write.staged (trajectory.h5
written in the stage), write.plots (every file staged, before the renames), commit.between
(between the two renames of an overwrite; Ctrl-C is held back there), add.written (after
each file added to a result folder), sweep.part (after each part file).
"""
from __future__ import annotations

import os
from pathlib import Path

_fired: set[str] = set()
PHASES = ("simulate.integrating", "write.staged", "write.plots", "commit.between",
          "add.written", "sweep.part")


def pause_point(phase: str) -> None:
    """Stop here if a test asked for `phase` (see the module docstring)."""
    want = os.environ.get("TRIPFINGER_TEST_PAUSE_AT")
    if want != phase or phase in _fired:
        return
    _fired.add(phase)  # once per process
    folder = Path(os.environ["TRIPFINGER_TEST_PAUSE_DIR"])
    with open(folder / "reached", "w") as f:
        f.write(f"{phase} {os.getpid()}\n")
    with open(folder / "go") as f:
        f.read()
