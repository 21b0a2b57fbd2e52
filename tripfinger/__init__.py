"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida).

Public API: `simulate(params, t_end=...) -> Result`, `simulate_batch(runs, threads=...)`,
`Params` (Table I by `table1()`, or
`from_dict(data, overrides)`, `load_toml(path)`), `STATUSES`, and the typed errors.
"""

import os as _os  # noqa: E402
import signal as _signal  # noqa: E402
import sys as _sys  # noqa: E402


def _interrupted_while_starting(signum, frame):  # pragma: no cover - exercised by a subprocess
    _os.write(2, b"tripfinger: interrupted (while starting; nothing written)\n")
    _os._exit(130)


# The console script imports numpy, casadi and this package before `cli.main` runs: Ctrl-C
# meanwhile is one line and exit 130, not a traceback (cli.main restores Python's handler).
# Only for the `tripfinger` command itself; a program importing the package is left alone.
if (_os.path.basename(_sys.argv[0]) if _sys.argv else "") == "tripfinger" and \
        _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _interrupted_while_starting)

from .base.version import __version__  # noqa: E402,F401
from .base.errors import (CompileError, ConfigError, InitialStateError, TripfingerError,  # noqa: E402
                     UnreachableGraspError)
from .config.params import Params, from_dict, load_toml, table1  # noqa: E402
from .run.result import Result  # noqa: E402
from .run.simulate import simulate  # noqa: E402
from .run.statuses import STATUSES, Status  # noqa: E402
from .run.batch import simulate_batch  # noqa: E402

__all__ = ["simulate", "simulate_batch", "Result", "Status", "STATUSES", "Params", "from_dict", "load_toml", "table1",
           "TripfingerError", "ConfigError", "InitialStateError", "UnreachableGraspError",
           "CompileError"]
