"""The stage registry: which stages exist, for which test types, in which order."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rollpipe.errors import ConfigError, did_you_mean
from rollpipe.stages import (
    atf_fit,
    campaign_fit,
    classify,
    compare,
    derivatives,
    discrepancy,
    frequency_response,
    friction,
    fuzzy_fit,
    ingest,
)
from rollpipe.stages import filter as filter_stage
from rollpipe.stages.base import Contract, StageResult, StageSpec

__all__ = [
    "REGISTRY",
    "CANONICAL_ORDER",
    "Contract",
    "StageResult",
    "StageSpec",
    "check_contracts",
    "validate_order",
]

REGISTRY: dict[str, StageSpec] = {
    spec.name: spec
    for spec in [
        ingest.SPEC,
        friction.SPEC,
        filter_stage.SPEC,
        fuzzy_fit.SPEC,
        derivatives.SPEC,
        classify.SPEC,
        discrepancy.SPEC,
        frequency_response.SPEC,
        atf_fit.SPEC,
        compare.SPEC,
        campaign_fit.SPEC,
    ]
}

#: The design card's order per test type; registered stages must follow it.
CANONICAL_ORDER: dict[str, tuple[str, ...]] = {
    "free_to_roll": (
        "ingest",
        "friction",
        "filter",
        "fuzzy_fit",
        "derivatives",
        "classify",
        "discrepancy",
        "campaign_fit",
    ),
    "forced_oscillation": ("ingest", "frequency_response", "atf_fit", "compare"),
}

#: Stages of the design card not built yet, with where they are planned.
PLANNED: dict[str, str] = {}


def unknown_stage_message(name: str) -> str:
    """One-line explanation for a stage name the registry does not have."""
    if name in PLANNED:
        return f"stage '{name}' is not implemented yet in this version (planned: {PLANNED[name]})"
    known = sorted(set(REGISTRY) | set(PLANNED))
    return (
        f"unknown stage '{name}'"
        + did_you_mean(name, known)
        + f"; known stages: {', '.join(sorted(REGISTRY))}"
    )


def validate_order(names: tuple[str, ...], path: str, test_type: str) -> None:
    """Check a configured stage list: known stages, right test type, canonical order."""
    if not names:
        raise ConfigError(f"{path}: expected at least one stage, got an empty list")
    order = CANONICAL_ORDER[test_type]
    seen: set[str] = set()
    last = -1
    for i, name in enumerate(names):
        where = f"{path}[{i}]"
        if name not in REGISTRY:
            raise ConfigError(f"{where}: {unknown_stage_message(name)}")
        if test_type not in REGISTRY[name].test_types:
            raise ConfigError(f"{where}: stage '{name}' does not apply to {test_type} runs")
        if name in seen:
            raise ConfigError(f"{where}: stage '{name}' is listed twice")
        seen.add(name)
        if REGISTRY[name].level == "run" and any(REGISTRY[n].level == "group" for n in names[:i]):
            raise ConfigError(
                f"{where}: run-level stage '{name}' must come before the group-level stages"
            )
        pos = order.index(name)
        if pos < last:
            raise ConfigError(
                f"{where}: stage '{name}' must come before '{names[i - 1]}' "
                f"(order: {' -> '.join(order)})"
            )
        last = pos
    if names[0] != order[0]:
        raise ConfigError(f"{path}[0]: expected '{order[0]}' first, got '{names[0]}'")


def _describe(lack: Contract, test_type: str, before: tuple[str, ...]) -> str:
    """``column 'cl_corr' (from friction), the fitted model 'x' (from y)``."""

    def source(kind: str, item: str) -> str:
        givers = [
            n
            for n in CANONICAL_ORDER[test_type]
            if item in getattr(REGISTRY[n].gives(REGISTRY[n].config_cls(), test_type), kind)
        ]
        if not givers:
            return ""
        listed = [g for g in givers if g in before]
        if listed:
            return f" (from {listed[0]}, whose configuration here does not give it)"
        return f" (from {' or '.join(givers)})"

    parts = [f"column '{c}'{source('columns', c)}" for c in lack.columns]
    parts += [f"scalar '{c}'{source('scalars', c)}" for c in lack.scalars]
    parts += [f"the fitted model '{c}'{source('models', c)}" for c in lack.models]
    return ", ".join(parts)


def check_contracts(
    names: tuple[str, ...], path: str, test_type: str, stage_config: Callable[[str], Any]
) -> None:
    """Refuse a stage list in which a stage lacks what it needs from the stages before it.

    Each stage's ``requires`` (under its configuration ``stage_config(name)``) must be
    given by the ``columns`` / ``provides`` of the stages listed before it; the error
    names the stage, what it lacks and which stage would give it.
    """
    available = Contract()
    for i, name in enumerate(names):
        spec = REGISTRY[name]
        cfg = stage_config(name)
        lack = spec.needs(cfg, test_type).missing(available)
        if lack:
            raise ConfigError(
                f"{path}[{i}]: stage '{name}' needs {_describe(lack, test_type, names[:i])}, "
                "which no stage before it gives"
            )
        available = available | spec.gives(cfg, test_type)


def check_stage_name(name: str, cfg, flag: str) -> None:
    """A ``--from``/``--to`` stage must be in one of the configured stage lists."""
    listed = set(cfg.pipeline.free_to_roll) | set(cfg.pipeline.forced_oscillation)
    if name not in listed:
        reason = (
            unknown_stage_message(name)
            if name not in REGISTRY
            else f"stage '{name}' is not in the config's pipeline"
        )
        raise ConfigError(f"{flag} {name}: {reason}")
