"""How a run ends, in one place: every status with its hint for the user and its exit code
(success 0, interrupted 130, any other ending 1), and the compiled integrator's return codes
(tripfinger.compiled.integrator_abi.C_STATUSES, the mirror of csrc/tf_integrator.h)."""
from __future__ import annotations

from enum import Enum

from ..base.errors import EXIT_FAILED_RUN, EXIT_INTERRUPTED, EXIT_SUCCESS, CallerError
from ..compiled.integrator_abi import C_STATUSES


class Status(str, Enum):
    """How a run ended; each member carries its hint for the user (compares equal to its
    string value, e.g. Status.SUCCESS == "success")."""

    hint: str

    def __new__(cls, value: str, hint: str) -> "Status":
        member = str.__new__(cls, value)
        member._value_ = value
        member.hint = hint
        return member

    def __str__(self) -> str:
        return self.value

    @property
    def exit_code(self) -> int:
        """The command line's exit code for a run that ended so (docs/README-cli.md)."""
        return {"success": EXIT_SUCCESS, "interrupted": EXIT_INTERRUPTED}.get(self.value,
                                                                                EXIT_FAILED_RUN)

    __format__ = str.__format__

    SUCCESS = "success", "the run reached t_end"
    CONTACT_LOST = ("contact_lost",
                    "a fingertip separated from the object (Δr ≤ 0): the grasp was released; "
                    "try a larger f_d, a deeper initial penetration or a smaller disturbance")
    LEFT_FACE = ("left_face",
                 "a contact centre reached its face's edge; move the initial contacts inward")
    PENETRATION_LIMIT = ("penetration_limit",
                         "a penetration reached the fingertip radius (Δr ≥ r): the soft-contact "
                         "model no longer holds; reduce f_d or k")
    NONFINITE = "nonfinite", "the state became NaN/inf; check the parameters (very small inertias?)"
    INTEGRATOR_FAILED = ("integrator_failed",
                         "the step size underflowed or integrator.max_steps was reached (the "
                         "dynamics became very stiff)")
    CERTIFICATE_FAILED = "certificate_failed", "the energy balance (45) broke: tighten rtol/atol"
    PAST_RIM = ("past_rim",
                "a contact passed its fingertip hemisphere's rim (checks.rim = \"stop\"; "
                "docs/model.md §12): the whole-sphere contact model no longer fits the hand")
    FRICTION_LIMIT = ("friction_limit",
                      "the rolling needed more friction than checks.mu_max (checks.friction = "
                      "\"stop\"; docs/model.md §12): the fingertip would slip")
    CHATTERING = ("chattering",
                  "the contact modes switched without end (Zeno-like accumulation of stick, "
                  "slip and separation switches; docs/model.md §15)")
    INTERRUPTED = "interrupted", "stopped by the user"


STATUSES = tuple(s.value for s in Status)


HINTS = {s.value: s.hint for s in Status}


def c_status(rc: int) -> str:
    """The integrator's return code as "event" or a Status value (integrator_abi.C_STATUSES).

    A code only a caller's bug produces (output buffer too small, work memory) raises
    CallerError: it says nothing about the dynamics and is never reported as stiffness."""
    for entry in C_STATUSES:
        if entry["code"] == rc:
            if entry["status"] == "caller_error":
                raise CallerError(f"tf_integrate returned {entry['name']} ({entry['doc']}): a "
                                  "bug in tripfinger, not a property of the run; please report it")
            return entry["status"]
    raise CallerError(f"tf_integrate returned the unknown code {rc}")


def exit_code(status: str | Status) -> int:
    """The exit code of a run's status, given as a Status or its string value."""
    return Status(str(getattr(status, "value", status))).exit_code
