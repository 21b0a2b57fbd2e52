"""Typed exceptions and the exit-code contract. Every message is one line naming what is
wrong (the key, the value and what is allowed; or the file and the problem).

The command line maps them to exit codes in one place (`exit_code`):

  0    success
  1    the run ran and did not succeed (any status other than success); results written
  2    bad input, detected before anything is written; nothing written
  3    environment or I/O failure (compiler, dependency, cache, disk, cluster)
  130  interrupted; what was written is complete and says so
"""
from __future__ import annotations


EXIT_SUCCESS = 0
EXIT_FAILED_RUN = 1
EXIT_BAD_INPUT = 2
EXIT_ENVIRONMENT = 3
EXIT_INTERRUPTED = 130

CONTRACT = (
    (EXIT_SUCCESS, "success"),
    (EXIT_FAILED_RUN, "the run ran and did not succeed (contact lost, left face, penetration "
                      "limit, non-finite, integrator failed, certificate failed, past the rim or "
                      "over the friction limit under checks.* = stop, a spin that does not "
                      "settle, a sweep with failed runs); results written, with their status"),
    (EXIT_BAD_INPUT, "bad input, detected before anything is written; nothing written"),
    (EXIT_ENVIRONMENT, "environment or I/O failure (compiler, missing optional dependency, "
                       "cache, disk, cluster); the message says what, if anything, was written"),
    (EXIT_INTERRUPTED, "interrupted; what was written is complete and says so"),
)


class TripfingerError(Exception):
    """Base of the package's errors; `exit_code` is the command line's exit code for it."""

    exit_code = EXIT_ENVIRONMENT


class ConfigError(TripfingerError, ValueError):
    """A bad configuration value, key or file (CLI exit code 2)."""

    exit_code = EXIT_BAD_INPUT


class InitialStateError(ConfigError):
    """The initial state is outside the model's validity (a Δr_j or a contact off its face)."""


class UnreachableGraspError(InitialStateError):
    """Inverse kinematics found no joint angles for a requested grasp."""


class EnvironmentFailure(TripfingerError, RuntimeError):
    """The machine failed us: compiler, optional dependency, cache, disk or cluster (exit 3).
    The message says what, if anything, was written."""

    exit_code = EXIT_ENVIRONMENT


class CompileError(EnvironmentFailure):
    """The generated C could not be compiled or loaded."""


class CacheError(EnvironmentFailure):
    """The compile cache folder is unusable or not trusted (names the cache and the fix)."""


class CallerError(TripfingerError, RuntimeError):
    """Tripfinger called its compiled code wrongly (a bug, e.g. an output buffer too small)."""

    exit_code = EXIT_ENVIRONMENT


class RunFailed(TripfingerError):
    """The run ran and ended with a status other than success; its results are written (exit 1)."""

    exit_code = EXIT_FAILED_RUN


class Interrupted(TripfingerError):
    """Stopped by the user (Ctrl-C); the message says what was written (exit 130)."""

    exit_code = EXIT_INTERRUPTED


def exit_code(exc: BaseException) -> int:
    """The exit code for an exception reaching the command line."""
    if isinstance(exc, TripfingerError):
        return exc.exit_code
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    return EXIT_ENVIRONMENT  # OSError, MemoryError, an unexpected failure
