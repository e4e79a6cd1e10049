"""Shared fixtures of the core test suite: the paper's numbers, small trial configs, a CLI."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
import yaml

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def reference_values() -> dict[str, Any]:
    """The paper's printed numbers, as packaged (scararepro/data/reference-values.yaml)."""
    from scararepro.report.reference import packaged_path

    return yaml.safe_load(packaged_path().read_text(encoding="utf-8"))


def deep_update(base: dict, over: dict) -> dict:
    """``base`` deep-merged with ``over`` (new dict)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = (
            deep_update(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        )
    return out


def trial_dict(**over: Any) -> dict:
    """A short (T = 2 s) trial as a plain dict, deep-updated with ``over``."""
    base = {"name": "t", "timing": {"T": 2.0, "Ts": 0.001}}
    return deep_update(base, over)


def make_trial(**over: Any):
    """A validated :class:`TrialConfig` of :func:`trial_dict`."""
    from scararepro.config import TrialConfig

    return TrialConfig.model_validate(trial_dict(**over))


def write_experiment(
    path: Path, trials: list[dict], defaults: dict | None = None, name: str = "exp"
) -> Path:
    """Write an experiment YAML with ``trials`` (each a partial trial dict)."""
    doc = {"experiment": name, "defaults": defaults or {}, "trials": trials}
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture
def cli():
    """``cli(*args)`` runs ``scararepro`` in-process (typer's CliRunner, stderr apart)."""
    from typer.testing import CliRunner

    from scararepro.cli.app import app

    try:
        runner = CliRunner(mix_stderr=False)  # click < 8.2
    except TypeError:
        runner = CliRunner()

    def invoke(*args: str):
        return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)

    return invoke
