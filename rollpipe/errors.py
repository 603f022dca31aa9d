"""Error hierarchy: every bad-input error is a ``ValueError`` with a one-line message."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class RollpipeError(ValueError):
    """Base class of rollpipe's bad-input errors (CLI exit code 2)."""


class ConfigError(RollpipeError):
    """A configuration file or spec is malformed: names the key path."""


class RunDataError(RollpipeError):
    """A run file (data or metadata) is malformed: names the file and column or key."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def one_line(exc: BaseException) -> str:
    """Collapse an exception message onto one line."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


class NotFittedError(ValueError, AttributeError):
    """An estimator was used before ``fit`` (scikit-learn's convention: a programming
    error, not bad input, so it is not a :class:`RollpipeError`)."""


def yaml_syntax_error(exc: BaseException) -> str:
    """``YAML syntax error at line L, column C: <problem>`` of a ``yaml.YAMLError``
    (the position where the parser gives one)."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return f"YAML syntax error{where}: {getattr(exc, 'problem', None) or 'invalid YAML'}"
