"""YAML configuration into frozen dataclasses, with key-path errors.

The option schema (``option``, coercion, ``build``, ``as_dict``) lives in
:mod:`rollpipe.options`; this module sits above the stages and checks a config
against their registry.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rollpipe.errors import ConfigError, did_you_mean, yaml_syntax_error
from rollpipe.io.source import RunSource, build_source
from rollpipe.options import as_dict, build, option
from rollpipe.stages import REGISTRY, check_contracts, unknown_stage_message, validate_order

__all__ = [
    "Config",
    "PipelineConfig",
    "ReportConfig",
    "as_dict",
    "build",
    "config_from_dict",
    "load_config",
    "option",
]


#: top-level keys about a campaign's own files (docs/RUN_FORMAT.md, "A campaign's own files")
OWN_DATA = ("columns", "run_log", "meta_defaults")
#: fields of :class:`Config` set by the loader, not by the file
INTERNAL = ("base_dir", "source")


@dataclass(frozen=True)
class PipelineConfig:
    """Stage order per test type (validated against the stage registry)."""

    free_to_roll: tuple[str, ...] = ("ingest",)
    forced_oscillation: tuple[str, ...] = ("ingest",)


@dataclass(frozen=True)
class ReportConfig:
    """The readable report: ``<out>/report.md``, the HTML pages and per-run plots."""

    plots: bool = True
    dpi: int = option(72, lo=50, hi=400)


@dataclass(frozen=True)
class Config:
    """A whole run configuration."""

    runs: tuple[str, ...] = ("sample_runs/*",)
    out: str = "out"
    jobs: int = option(1, lo=1, hi=64)
    #: a run's wall-clock limit [s] in a worker process (hung: killed, retried once,
    #: then an error row); None: no limit. Set, even ``--jobs 1`` runs in a worker.
    run_timeout_s: float | None = option(None, lo=0.0, lo_open=True)
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    stages: dict[str, Any] = field(default_factory=dict)
    base_dir: Path = field(default=Path("."), compare=False)
    #: the top-level ``columns:``, ``run_log:`` and ``meta_defaults:`` (docs/RUN_FORMAT.md)
    source: RunSource = field(default_factory=RunSource, compare=False)

    def stage_config(self, name: str) -> Any:
        """The resolved config of stage ``name`` (defaults when not configured)."""
        return self.stages.get(name) or REGISTRY[name].config_cls()

    def run_patterns(self) -> list[str]:
        """Run globs resolved against the config file's folder."""
        return [p if Path(p).is_absolute() else str(self.base_dir / p) for p in self.runs]


def load_config(path: str | Path) -> Config:
    """Load and validate a YAML config file. Raises :class:`ConfigError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file: expected a readable file, found none") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: config file: expected a file, found a directory") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: {yaml_syntax_error(exc)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return config_from_dict(data, path.resolve().parent, origin=str(path))


def config_from_dict(
    data: dict[str, Any], base_dir: str | Path = ".", origin: str | None = None
) -> Config:
    """Validate a config given as a mapping (the YAML file's content); paths in it are
    relative to ``base_dir``. Errors name ``origin`` (the file) when given."""
    prefix = f"{origin}: " if origin else ""
    base = Path(base_dir)
    data = dict(data)
    stages_raw = data.pop("stages", None) or {}
    known = [f.name for f in dataclasses.fields(Config) if f.name not in INTERNAL] + list(OWN_DATA)
    for key in data:
        if key not in known:
            raise ConfigError(
                f"{prefix}config.{key}: unknown key{did_you_mean(str(key), known)}; "
                f"known keys: {', '.join(known)}"
            )
    own = {k: data.pop(k, None) for k in OWN_DATA}
    try:
        run_source = build_source(own["columns"], own["run_log"], own["meta_defaults"], base)
        top = build(Config, data, "config")
        if not isinstance(stages_raw, dict):
            raise ConfigError(
                f"stages: expected a mapping of stage name to settings, got {stages_raw!r}"
            )
        stages = {}
        for name, settings in stages_raw.items():
            if name not in REGISTRY:
                raise ConfigError(f"stages.{name}: {unknown_stage_message(name)}")
            stages[name] = build(REGISTRY[name].config_cls, settings, f"stages.{name}")
        for test_type in ("free_to_roll", "forced_oscillation"):
            names = getattr(top.pipeline, test_type)
            validate_order(names, f"pipeline.{test_type}", test_type)
            check_contracts(
                names,
                f"pipeline.{test_type}",
                test_type,
                lambda n: stages.get(n) or REGISTRY[n].config_cls(),
            )
    except ConfigError as exc:
        raise ConfigError(f"{origin}: {exc}" if origin else str(exc)) from None
    return dataclasses.replace(top, stages=stages, base_dir=base.resolve(), source=run_source)
