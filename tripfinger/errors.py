"""Typed exceptions. Every message is one line naming the key, the value and what is allowed."""


class TripfingerError(Exception):
    """Base of the package's errors."""


class ConfigError(TripfingerError, ValueError):
    """A bad configuration value, key or file (CLI exit code 2)."""


class InitialStateError(ConfigError):
    """The initial state is outside the model's validity (a Δr_j or a contact off its face)."""


class UnreachableGraspError(InitialStateError):
    """Inverse kinematics found no joint angles for a requested grasp."""


class CompileError(TripfingerError, RuntimeError):
    """The generated C could not be compiled or loaded."""


class CallerError(TripfingerError, RuntimeError):
    """Tripfinger called its compiled code wrongly (a bug, e.g. an output buffer too small)."""
