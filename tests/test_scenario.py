"""Checks of the claims docs/model.md makes about the shared paper scenario."""

from pathlib import Path

import numpy as np
import pytest

from scararepro.config import load_experiment
from scararepro.core.mismatch import delta_along_reference

ROOT = Path(__file__).resolve().parents[1]
PAPER = [ROOT / "configs/paper/exp1-controllers.yaml", ROOT / "configs/paper/exp2-saturations.yaml"]


def _strip(d: dict) -> dict:
    d = dict(d)
    d.pop("name")
    d["controller"] = {k: v for k, v in d["controller"].items() if k != "kind"}
    d.pop("saturation")
    return d


def test_both_experiments_share_one_scenario():
    """Only controller.kind (Table 1) or saturation.kind (Table 2) differs between trials."""
    trials = [t.model_dump(mode="json") for p in PAPER for t in load_experiment(p).trials]
    assert len(trials) == 6
    first = _strip(trials[0])
    for t in trials[1:]:
        assert _strip(t) == first
    kinds = {(t["controller"]["kind"], t["saturation"]["kind"]) for t in trials}
    assert kinds == {("smc", "sin_atan"), ("grnn", "sin_atan"), ("mlp", "sin_atan"),
                     ("grnn", "sat"), ("grnn", "tanh")}  # fmt: skip


@pytest.mark.parametrize("path", PAPER, ids=lambda p: p.stem)
def test_b1_dominates_the_mismatch_bound(path):
    """docs/model.md section 4: b1 is ~3.5 x delta_0 = sup |delta| along the reference."""
    cfg = load_experiment(path).trials[0]
    _, delta = delta_along_reference(cfg)
    delta0 = float(np.abs(delta).max())
    assert 5.0 < delta0 < cfg.controller.gains.b1 / 3.0, delta0


@pytest.mark.parametrize("path", PAPER, ids=lambda p: p.stem)
def test_condition_47_holds(path):
    """alpha (2 b1 - alpha^3) > ((1/b2 + |de(0)| + alpha |e(0)|) + e(0)^2 / 2)^2 per joint."""
    for cfg in load_experiment(path).trials:
        g = cfg.controller.gains
        e0 = np.abs(cfg.trajectory.initial_error)
        de0 = np.abs(cfg.trajectory.initial_velocity_error)
        for a, e, de in zip(g.alpha_pair, e0, de0, strict=True):
            assert a * (2 * g.b1 - a**3) > ((1 / g.b2 + de + a * e) + e * e / 2) ** 2
