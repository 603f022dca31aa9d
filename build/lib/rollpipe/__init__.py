"""rollpipe: free-to-roll and forced-oscillation wind-tunnel runs -> models, verdicts.

The Python API (:mod:`rollpipe.api`) is re-exported here lazily, so ``import rollpipe``
loads neither pandas nor the stages until one of these is first used:
:func:`load_config`, :func:`read_run`, :func:`analyze` (one run in memory),
:func:`run` (``rollpipe run``: the verdict table), :func:`plan` (``--dry-run``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rollpipe._version import __version__

if TYPE_CHECKING:
    from rollpipe.api import PlanEntry, Result, analyze, load_config, plan, read_run, run

_API = ("PlanEntry", "Result", "analyze", "load_config", "plan", "read_run", "run")

__all__ = [
    "PlanEntry",
    "Result",
    "__version__",
    "analyze",
    "load_config",
    "plan",
    "read_run",
    "run",
]


def __getattr__(name: str) -> Any:
    if name in _API:
        from rollpipe import api

        return getattr(api, name)
    raise AttributeError(f"module 'rollpipe' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
