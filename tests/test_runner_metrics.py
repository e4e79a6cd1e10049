"""metrics.json carries the observer's weight drift (for the communication-faults study)."""

import numpy as np
import pytest

from scararepro.config import TrialConfig
from scararepro.runner import trial_metrics
from scararepro.sim import simulate


@pytest.mark.parametrize("kind", ["smc", "grnn", "mlp"])
def test_weight_metrics_are_the_series_final_and_max(kind):
    cfg = TrialConfig.model_validate(
        {
            "name": kind,
            "timing": {"T": 0.3},
            "controller": {"kind": kind},
            "plant": {"payload": {"mass": 0.5}},
        }  # fmt: skip
    )
    res = simulate(cfg)
    m = trial_metrics(cfg, res)
    assert m["w_norm_a_final"] == res.w_norms[-1, 0]
    assert m["w_norm_b_max"] == np.max(res.w_norms[:, 1])
    if kind == "smc":
        assert m["w_norm_a_max"] == 0.0  # no observer, no weights
    else:
        assert m["w_norm_a_max"] > 0.0  # the payload mismatch makes the weights move
