"""rollpipe's Python API: the pipeline from a notebook or a script.

The same code as the command line: :func:`analyze` runs the run-level stages through
the pipeline's one stage loop (:func:`rollpipe.pipeline.runs.analyze_frame`) in
memory, writing nothing; :func:`run` is ``rollpipe run`` and returns its verdict table;
:func:`plan` is ``rollpipe run --dry-run``. Re-exported lazily by ``rollpipe``
(``import rollpipe`` stays cheap: pandas and the stages load on first use).

Examples
--------
From the repository's root (the sample runs in ``sample_runs/``):

>>> import rollpipe
>>> cfg = rollpipe.load_config(
...     {"pipeline": {"free_to_roll": ["ingest", "friction", "filter", "fuzzy_fit",
...                                    "derivatives", "classify"]},
...      "report": {"plots": False}}
... )
>>> frame, meta = rollpipe.read_run("sample_runs/ftr_wingrock_a4p85.csv", cfg)
>>> meta["test_type"]
'free_to_roll'
>>> result = rollpipe.analyze(frame, meta, cfg)
>>> result.verdict["verdict"]
'wing_rock'
>>> sorted(result.frames) == sorted(cfg.pipeline.free_to_roll)
True
>>> "clp" in result.frames["derivatives"].columns     # the roll-damping derivative
True
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rollpipe.config import Config, config_from_dict
from rollpipe.config import load_config as _load_yaml_config
from rollpipe.errors import RollpipeError, one_line
from rollpipe.io.runfile import read_run as _read_run_file
from rollpipe.pipeline.batch import find_runs, output_dir, run_pipeline
from rollpipe.pipeline.groups import plan_groups
from rollpipe.pipeline.runs import analyze_frame, nan_policy, plan_run
from rollpipe.stages import REGISTRY

__all__ = ["PlanEntry", "Result", "analyze", "load_config", "plan", "read_run", "run"]

#: where :func:`read_run` keeps what reading found (``frame.attrs``), for :func:`analyze`
READ_ATTRS = "rollpipe.read"

ConfigLike = Config | Mapping[str, Any] | str | os.PathLike


def load_config(path_or_dict: ConfigLike, base_dir: str | os.PathLike | None = None) -> Config:
    """A validated config from a YAML file or a mapping of the same keys.

    Parameters
    ----------
    path_or_dict : path, mapping or Config
        A YAML file (see ``configs/example.yaml``), or its content as a dict; a
        :class:`~rollpipe.config.Config` is returned as is.
    base_dir : path, optional
        For a mapping: the folder its relative paths (``runs``, ``out``) start from
        (default: the current folder). A file's paths start from its own folder.

    Raises
    ------
    rollpipe.errors.ConfigError
        A misspelt key, a wrong type or value, an impossible stage order (the message
        names the key path).

    Examples
    --------
    >>> import rollpipe
    >>> cfg = rollpipe.load_config({"pipeline": {"free_to_roll": ["ingest", "friction"]}})
    >>> cfg.pipeline.free_to_roll
    ('ingest', 'friction')
    >>> rollpipe.load_config({"jobz": 2})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rollpipe.errors.ConfigError: config.jobz: unknown key (did you mean 'jobs'?)...
    """
    if isinstance(path_or_dict, Config):
        return path_or_dict
    if isinstance(path_or_dict, Mapping):
        return config_from_dict(dict(path_or_dict), Path(base_dir or os.getcwd()))
    return _load_yaml_config(path_or_dict)


def read_run(
    path: str | os.PathLike, config: ConfigLike | None = None
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read and validate one run: its frame (raw units, uniform time grid) and metadata.

    What ``rollpipe run`` reads before the ingest stage, with the config's
    missing-value policy (``stages.ingest``); ``path`` is the data file or sidecar.
    What reading found (sampling, notes) rides along in ``frame.attrs`` for
    :func:`analyze`.

    Examples
    --------
    >>> import rollpipe
    >>> frame, meta = rollpipe.read_run("sample_runs/ftr_wingrock_a4p85.csv")
    >>> meta["run_id"], list(frame.columns[:3])
    ('ftr_wingrock_a4p85', ['time_s', 'phi_deg', 'cl'])
    """
    policy = nan_policy(load_config(config)) if config is not None else None
    found = _read_run_file(path, policy)
    frame = found.frame
    frame.attrs[READ_ATTRS] = {"sampling": found.sampling, "notes": list(found.notes)}
    return frame, found.meta


@dataclass
class Result:
    """A run's results from :func:`analyze`, by stage (run-level stages only).

    Attributes
    ----------
    frames : dict of str to DataFrame
        Each stage's output frame (what ``rollpipe run`` writes as
        ``<out>/<run_id>/NN_<stage>.parquet``).
    scalars : dict of str to dict
        Each stage's scalars (the artifact metadata's ``scalars``; ingest's include
        ``sampling``).
    models : dict of str to dict
        Each stage's fitted objects (e.g. ``models["fuzzy_fit"]``), as later stages get
        them.
    verdict : dict
        The run's row of the verdict table (OUTPUT_FORMAT; group-level columns empty).
    notes : list of str
        What reading and the stages noted.
    meta : dict
        The run's metadata.
    """

    frames: dict[str, pd.DataFrame] = field(default_factory=dict)
    scalars: dict[str, dict[str, Any]] = field(default_factory=dict)
    models: dict[str, dict[str, Any]] = field(default_factory=dict)
    verdict: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        v = self.verdict
        return (
            f"Result(run_id={v.get('run_id')!r}, stages={list(self.frames)}, "
            f"status={v.get('status')!r}, verdict={v.get('verdict')!r})"
        )


def analyze(
    frame: pd.DataFrame,
    meta: Mapping[str, Any],
    config: ConfigLike,
    to_stage: str | None = None,
) -> Result:
    """Run the configured run-level stages of the run's test type over one run, in
    memory: the pipeline's own stage loop, nothing written to disk.

    Parameters
    ----------
    frame, meta
        The run as :func:`read_run` gives them.
    config : Config, mapping or path
        The stage lists and stage settings (:func:`load_config`).
    to_stage : str, optional
        The last stage to run (``--to``).

    Returns
    -------
    Result
        Frames, scalars and fitted objects by stage, and the verdict row.

    Raises
    ------
    rollpipe.errors.RollpipeError
        Bad input (what ``rollpipe run`` would report in the run's error row); other
        exceptions are internal failures.

    Examples
    --------
    >>> import rollpipe
    >>> cfg = rollpipe.load_config({"pipeline": {"free_to_roll": ["ingest", "friction"]}})
    >>> result = rollpipe.analyze(*rollpipe.read_run("sample_runs/ftr_wingrock_a4p85.csv"), cfg)
    >>> result
    Result(run_id='ftr_wingrock_a4p85', stages=['ingest', 'friction'], status='ok', verdict=None)
    >>> result.verdict["run_id"], result.verdict["status"]
    ('ftr_wingrock_a4p85', 'ok')
    """
    cfg = load_config(config)
    found = frame.attrs.get(READ_ATTRS, {})
    work = analyze_frame(
        frame,
        dict(meta),
        cfg,
        to_stage=to_stage,
        sampling=found.get("sampling"),
        notes=found.get("notes"),
    )
    outcome = work.outcome
    return Result(
        frames=dict(work.frames),
        scalars=dict(outcome.stage_scalars),
        models=dict(work.models),
        verdict=dict(outcome.row),
        notes=list(outcome.notes),
        meta=dict(outcome.meta),
    )


def run(
    config: ConfigLike,
    runs: list[str] | str | None = None,
    out: str | os.PathLike | None = None,
    *,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
    jobs: int | None = None,
) -> pd.DataFrame:
    """``rollpipe run``: every run's stages, the group stages, the artifacts, the report;
    returns the verdict table (``<out>/verdicts.parquet``, one row per run).

    ``runs`` (globs) and ``out`` override the config's, as ``--runs`` / ``--out`` do;
    a run that fails is a row with ``status = error``, as in the CLI.

    Examples
    --------
    >>> import rollpipe, tempfile
    >>> cfg = rollpipe.load_config({"pipeline": {"free_to_roll": ["ingest", "friction"]},
    ...                             "report": {"plots": False}})
    >>> table = rollpipe.run(cfg, runs=["sample_runs/ftr_wingrock_a4p85.*"],
    ...                      out=tempfile.mkdtemp())
    >>> table[["run_id", "status"]].to_dict("records")
    [{'run_id': 'ftr_wingrock_a4p85', 'status': 'ok'}]
    """
    cfg = load_config(config)
    patterns = [runs] if isinstance(runs, str) else runs
    report = run_pipeline(
        cfg,
        runs=patterns,
        out_dir=out,
        from_stage=from_stage,
        to_stage=to_stage,
        force=force,
        jobs=jobs,
    )
    return pd.read_parquet(report.verdict_paths[0])


@dataclass(frozen=True)
class PlanEntry:
    """One line of a dry run: what would happen to one stage of one run, and why.

    ``action``: ``run``, ``skip`` (up to date), ``reuse`` (before ``--from``) or
    ``error`` (the run could not be read); ``reason``: ``up to date``, ``missing
    artifact``, ``input changed``, ``code changed``, ``config changed``, ``config
    changed (earlier stage)``, ``forced``, ``before --from`` or the error."""

    run_id: str
    stage: str
    action: str
    reason: str


def plan(
    config: ConfigLike,
    runs: list[str] | str | None = None,
    out: str | os.PathLike | None = None,
    *,
    from_stage: str | None = None,
    to_stage: str | None = None,
    force: bool = False,
) -> list[PlanEntry]:
    """``rollpipe run --dry-run``: per run and run-level stage, then per group (a
    forced-oscillation series, a campaign) and group stage, what :func:`run` would do and
    why, writing nothing. A group's entry is named ``<group folder>/<group id>``."""
    cfg = load_config(config)
    refs = find_runs(cfg, [runs] if isinstance(runs, str) else runs)
    out_dir = output_dir(cfg, out)
    entries = []
    outcomes, changed = [], set()
    for ref in refs:
        try:
            steps, outcome = plan_run(ref, cfg, out_dir, from_stage, to_stage, force)
        except RollpipeError as exc:
            entries.append(PlanEntry(ref.stem, "", "error", one_line(exc)))
            continue
        entries += [PlanEntry(ref.stem, *step) for step in steps]
        outcomes.append(outcome)
        if any(action == "run" for _, action, _ in steps):
            changed.add(outcome.run_id)
    for gid, stage, action, why in plan_groups(
        cfg, outcomes, changed, out_dir, from_stage, to_stage, force
    ):
        entries.append(PlanEntry(f"{REGISTRY[stage].group_dir}/{gid}", stage, action, why))
    return entries
