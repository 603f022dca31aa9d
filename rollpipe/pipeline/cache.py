"""Up-to-date logic: stage keys, fresh artifacts, fitted objects saved beside them.

An artifact whose stored ``stage_key`` (input hash, package version and code hash, the
configs of the stage and all before it; for a group, its members' keys and the group
stages' configs) equals the key of the work about to be done is up to date and is not
recomputed; :func:`stale_reason` says which part changed when it is not.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from rollpipe._version import __version__, code_hash
from rollpipe.io.artifacts import artifact_name, read_artifact_info, stage_key, to_json
from rollpipe.io.runfile import RunRef

__all__ = [
    "artifact_info",
    "base_info",
    "is_fresh",
    "known_test_type",
    "SavedModels",
    "save_objects",
    "stage_key",
    "stale_reason",
]


def artifact_info(path: Path) -> dict[str, Any] | None:
    """The metadata of the artifact at ``path``, or ``None`` if there is none (readable)."""
    return read_artifact_info(path) if path.exists() else None


def is_fresh(info: dict[str, Any] | None, key: str) -> bool:
    """Whether an artifact's metadata says it was made by exactly this work."""
    return info is not None and info.get("stage_key") == key


def code_changed(info: dict[str, Any]) -> bool:
    """The artifact was written by another version or code (its ``version``/``code_hash``)."""
    return info.get("version") != __version__ or info.get("code_hash") != code_hash()


def stale_reason(
    info: dict[str, Any] | None, key: str, input_hash: str, config: dict[str, Any]
) -> str:
    """Why a run-level artifact (metadata ``info``) is or is not up to date for ``key``:
    ``up to date``, ``missing artifact``, ``input changed``, ``code changed`` (version
    or code hash), ``config changed`` (this stage's) or ``config changed (earlier
    stage)``."""
    if info is None:
        return "missing artifact"
    if is_fresh(info, key):
        return "up to date"
    if info.get("input_hash") != input_hash:
        return "input changed"
    if code_changed(info):
        return "code changed"
    if info.get("config") != json.loads(to_json(config)):
        return "config changed"
    return "config changed (earlier stage)"


def base_info(key: str, scalars: dict[str, Any], notes: list[str], config: Any) -> dict:
    """The metadata fields every artifact carries (run or group)."""
    return {
        "version": __version__,
        "code_hash": code_hash(),
        "stage_key": key,
        "scalars": scalars,
        "notes": notes,
        "config": config,
    }


def known_test_type(
    ref: RunRef, out_dir: Path, digest: str | None
) -> tuple[str | None, dict | None]:
    """The test type and metadata recorded by a previous ingest of the same input."""
    if digest is None:
        return None, None
    info = read_artifact_info(out_dir / ref.stem / artifact_name(1, "ingest"))
    if info and info.get("input_hash") == digest:
        run_meta = info.get("run") or {}
        return run_meta.get("test_type"), run_meta
    return None, None


def save_objects(objects: dict[str, Any], stem: Path) -> dict[str, dict[str, str]]:
    """Save fitted objects (``.save(path)``) beside an artifact; return where and what."""
    saved = {}
    for key, obj in objects.items():
        if obj is None or not hasattr(obj, "save"):
            continue
        path = stem.with_name(f"{stem.stem}.{key}.npz")
        obj.save(path)
        cls = type(obj)
        saved[key] = {"path": path.name, "class": f"{cls.__module__}:{cls.__qualname__}"}
    return saved


class SavedModels(Mapping[str, Any]):
    """The objects :func:`save_objects` recorded in an artifact's metadata, each loaded
    from its file when first read (a model nobody asks for is never loaded)."""

    def __init__(self, saved: dict[str, dict[str, str]] | None, run_dir: Path) -> None:
        self._saved = dict(saved or {})
        self._dir = run_dir
        self._loaded: dict[str, Any] = {}

    def __getitem__(self, key: str) -> Any:
        if key not in self._loaded:
            entry = self._saved[key]
            module, _, qualname = entry["class"].partition(":")
            cls = getattr(importlib.import_module(module), qualname)
            self._loaded[key] = cls.load(self._dir / entry["path"])
        return self._loaded[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._saved)

    def __len__(self) -> int:
        return len(self._saved)
