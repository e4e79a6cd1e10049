"""What the claim rules read: the paper experiments' runs and the studies' tables.

:mod:`scararepro.report.build` fills a :class:`ClaimInputs` from a results folder; tests
build one from synthetic numbers. The only file read here is the packaged paper config
(:func:`paper_trial_config`, for a rule whose runs lack their resolved config).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

#: The scenario name of runs that are the paper's (scararepro.results.paper_scenario).
PAPER_SCENARIO = "paper scenario"


@dataclass(frozen=True)
class Run:
    """One stored trial: ``metrics.json``, its resolved config and (when stored) its series."""

    name: str
    metrics: Mapping[str, Any]
    config: Mapping[str, Any] | None = None
    series: Any = None

    @property
    def ok(self) -> bool:
        return self.metrics.get("status") == "ok"

    def value(self, dotted: str, default: Any = None) -> Any:
        """A value of the resolved config by dotted key (``default`` when absent)."""
        return config_value(self.config, dotted, default)


@dataclass(frozen=True)
class Study:
    """One sweep: its table (one row per trial), swept keys, runs with series if stored, and
    its spec (:class:`scararepro.sweeps.spec.SweepSpec`: the unit, the replicate design and
    the tracking-lost rule the study states; None reads as a spec stating no reference point).
    """

    name: str
    table: Any
    swept: tuple[str, ...] = ()
    runs: tuple[Run, ...] = ()
    spec: Any = None


@dataclass(frozen=True)
class ClaimInputs:
    """Everything the rules read. ``exp1`` / ``exp2`` map trial names to runs."""

    exp1: Mapping[str, Run] = field(default_factory=dict)
    exp2: Mapping[str, Run] = field(default_factory=dict)
    studies: Mapping[str, Study] = field(default_factory=dict)
    #: :data:`PAPER_SCENARIO`, or the name of the modified scenario the runs are from.
    scenario: str = PAPER_SCENARIO

    def study(self, name: str) -> Study | None:
        return self.studies.get(name)


def config_value(cfg: Mapping[str, Any] | None, dotted: str, default: Any = None) -> Any:
    """``cfg["a"]["b"]`` for ``"a.b"``; ``default`` when a part is absent.

    >>> config_value({"a": {"b": 2}}, "a.b"), config_value({}, "a.b", 0)
    (2, 0)
    """
    node: Any = cfg or {}
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


@lru_cache(maxsize=8)
def _paper_trials(experiment: str) -> dict[str, dict]:
    from importlib.resources import as_file
    from pathlib import Path

    from scararepro.config import load_experiment
    from scararepro.packaged import packaged
    from scararepro.results.paper_scenario import PAPER_CONFIGS

    with as_file(packaged(PAPER_CONFIGS[experiment])) as p:
        exp = load_experiment(Path(p))
    return {t.name: t.model_dump(mode="json") for t in exp.trials}


def paper_trial_config(experiment: str, trial: str) -> dict | None:
    """The packaged paper config of one trial (resolved), or None."""
    return _paper_trials(experiment).get(trial)
