from __future__ import annotations

from pathlib import Path

import pytest

from rollpipe.config import as_dict, load_config
from rollpipe.errors import ConfigError
from rollpipe.stages import CANONICAL_ORDER, REGISTRY

ROOT = Path(__file__).resolve().parents[1]


def test_example_config_loads_with_defaults():
    cfg = load_config(ROOT / "configs" / "example.yaml")
    assert cfg.pipeline.free_to_roll[0] == "ingest"
    ingest = cfg.stage_config("ingest")
    assert as_dict(ingest)["differentiator"] == "savgol"


def test_config_is_frozen(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("jobs: 2\n")
    cfg = load_config(path)
    with pytest.raises(AttributeError):
        cfg.jobs = 3


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_stage_has_defaults_that_work(name):
    spec = REGISTRY[name]
    cfg = spec.config_cls()
    assert as_dict(cfg) is not None
    for test_type in spec.test_types:
        assert name in CANONICAL_ORDER[test_type]


def test_order_is_checked(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("pipeline:\n  forced_oscillation: [ingest, ingest]\n")
    with pytest.raises(
        ConfigError, match=r"forced_oscillation\[1\]: stage 'ingest' is listed twice"
    ):
        load_config(path)


def test_example_config_documents_every_key_with_its_default():
    # configs/example.yaml is the reference: every key of every listed stage, at its default
    import dataclasses

    import yaml

    raw = yaml.safe_load((ROOT / "configs" / "example.yaml").read_text())
    listed = set(raw["pipeline"]["free_to_roll"]) | set(raw["pipeline"]["forced_oscillation"])
    for name in sorted(listed):
        section = raw["stages"].get(name) or {}
        for f in dataclasses.fields(REGISTRY[name].config_cls):
            assert f.name in section, f"example.yaml: stages.{name}.{f.name} not documented"
            default = getattr(REGISTRY[name].config_cls(), f.name)
            value = section[f.name]
            if isinstance(default, tuple):
                value = tuple(value)
            assert value == default, f"stages.{name}.{f.name}: {value!r} != default {default!r}"
