"""One classification of a failure, for runs and groups alike."""

from __future__ import annotations

import traceback
from dataclasses import dataclass

from rollpipe.errors import RollpipeError, one_line


@dataclass(frozen=True)
class Failure:
    """A failed run or group: the one-line message, its kind, the traceback if internal."""

    message: str
    kind: str  # "input" (bad input, exit 2) or "internal" (a bug, exit 1)
    detail: str = ""


def classify_failure(exc: BaseException, label: str, stage: str, *names: str) -> Failure:
    """Bad input (:class:`RollpipeError`) or an internal error, as one line naming ``label``.

    Parameters
    ----------
    exc : BaseException
        What was raised.
    label : str
        The run's file label or the group's name, put in front of a message that does
        not already name it (or one of ``names`` before its first colon).
    stage : str
        The stage that was running (internal errors name it).
    """
    msg = one_line(exc)
    if isinstance(exc, RollpipeError):
        head = msg.split(":")[0]
        if label not in msg and not any(n and n in head for n in names):
            msg = f"{label}: {msg}"
        return Failure(msg, "input")
    return Failure(
        f"{label}: internal error in stage '{stage}': {type(exc).__name__}: {msg}",
        "internal",
        traceback.format_exc(),
    )
