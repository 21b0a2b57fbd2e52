"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida).

Public API: `simulate(params, t_end=...) -> Result`, `Params` (Table I by `table1()`, or
`from_dict(data, overrides)`, `load_toml(path)`), `STATUSES`, and the typed errors.
"""
__version__ = "0.1.0"

from .errors import (CompileError, ConfigError, InitialStateError, TripfingerError,  # noqa: E402
                     UnreachableGraspError)
from .params import Params, from_dict, load_toml, table1  # noqa: E402
from .simulate import STATUSES, Result, Status, simulate  # noqa: E402

__all__ = ["simulate", "Result", "Status", "STATUSES", "Params", "from_dict", "load_toml", "table1",
           "TripfingerError", "ConfigError", "InitialStateError", "UnreachableGraspError",
           "CompileError"]
