"""metrics.json records: one builder (scararepro.results.records) for simulated, errored and logged
trials, and the observer's weight drift (for the communication-faults study)."""

import numpy as np
import pytest

from scararepro.config import TrialConfig
from scararepro.core.sim import simulate
from scararepro.results.records import error_record, log_record, sim_record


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
    m = sim_record(cfg, res, "reference")
    assert m["w_norm_a_final"] == res.w_norms[-1, 0]
    assert m["w_norm_b_max"] == np.max(res.w_norms[:, 1])
    if kind == "smc":
        assert m["w_norm_a_max"] == 0.0  # no observer, no weights
    else:
        assert m["w_norm_a_max"] > 0.0  # the payload mismatch makes the weights move


def test_every_record_has_the_same_identity_fields():
    """Simulated, errored and logged records share one schema head (one builder)."""
    from pathlib import Path

    from scararepro.config import LogTrialConfig
    from scararepro.results import logs

    cfg = TrialConfig.model_validate({"name": "s", "timing": {"T": 0.1}})
    sim = sim_record(cfg, simulate(cfg), "reference")
    err = error_record(cfg, "RuntimeError: boom")
    sample = Path(logs.__file__).parents[1] / "data" / "configs" / "examples" / "sample.csv"
    lcfg = LogTrialConfig(name="l", source="log", path=str(sample))
    data = logs.read_trial_log(lcfg)
    log = log_record(lcfg, data, data.metrics)
    head = {
        "schema_version",
        "trial",
        "source",
        "status",
        "diverged_at",
        "reason",
        "complete",
        "seed",
        "config_hash",
        "controller",
        "saturation",
        "law_form",
        "units",
        "T",
        "Ts",
    }
    for rec in (sim, err, log):
        assert head <= set(rec), head - set(rec)
    assert (sim["source"], err["status"], log["source"]) == ("sim", "error", "log")
    assert sim["engine"] == "reference" and sim["IAE"] > 0 and "IAE" not in err
    assert log["IAE"] == data.metrics["IAE"] and log["T"] == float(data.t[-1])
