"""`scararepro export`: stored trials in the log format, and export -> ingest round trips."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import write_experiment
from typer.testing import CliRunner

from scararepro.cli.app import app
from scararepro.config import load_experiment
from scararepro.results import logs
from scararepro.results.runner import run_experiment

KINDS = ("smc", "grnn", "mlp")


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory) -> Path:
    """A 1 s noise-free run of each controller (1001 samples)."""
    tmp = tmp_path_factory.mktemp("sim")
    cfg = write_experiment(
        tmp / "sim.yaml",
        [{"name": k, "controller": {"kind": k}} for k in KINDS],
        defaults={"timing": {"T": 1.0, "Ts": 0.001}, "plant": {"payload": {"mass": 1}}},
        name="sim",
    )
    run_experiment(load_experiment(cfg), tmp / "runs")
    return tmp / "runs" / "sim"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_then_ingest_gives_identical_metrics(sim_run, tmp_path, fmt):
    res = CliRunner().invoke(
        app, ["export", str(sim_run), "--format", fmt, "--out", str(tmp_path / "ex")]
    )
    assert res.exit_code == 0, res.output
    cfg = tmp_path / "ingest.yaml"
    trials = [
        {"name": k, "source": "log", "path": f"ex/{k}.{fmt}", "controller": {"kind": k}}
        for k in KINDS
    ]
    cfg.write_text(yaml.safe_dump({"experiment": "ingest", "trials": trials}))
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    for k in KINDS:
        a = json.loads((sim_run / k / "metrics.json").read_text())
        b = json.loads((tmp_path / "runs" / "ingest" / k / "metrics.json").read_text())
        assert b["log"]["derived"] == [], "dq columns are exported: nothing is re-derived"
        # repr round-trips float64 exactly and e = q - q_ref is the same subtraction, so
        # the metrics agree to the last bit; 1e-12 is the brief's bound
        for key in ("IAE", "ITAE"):
            assert math.isclose(a[key], b[key], rel_tol=1e-12, abs_tol=0), (k, key)
        # observer weights are not part of the log format (docs/logs.md), like w_norm_* below
        floats = [
            x for x in a
            if isinstance(a[x], float) and x not in ("T", "Ts") and not x.startswith("w_norm")
        ]  # fmt: skip
        assert all(a[x] == b[x] for x in floats), [x for x in floats if a[x] != b[x]]
        sa = pd.read_parquet(sim_run / k / "series.parquet")
        sb = pd.read_parquet(tmp_path / "runs" / "ingest" / k / "series.parquet")
        # nor is the true mismatch delta, which only a simulation knows (NaN in a log)
        cols = [
            c for c in sa.columns if not c.startswith("w_norm") and c not in ("delta1", "delta2")
        ]
        pd.testing.assert_frame_equal(sa[cols], sb[cols], check_exact=True)


def test_exported_csv_layout(sim_run, tmp_path):
    res = CliRunner().invoke(
        app, ["export", str(sim_run / "grnn"), "--out", str(tmp_path), "--every", "10"]
    )
    assert res.exit_code == 0, res.output
    path = tmp_path / "grnn.csv"
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# scararepro export") and "SIMULATED" in lines[1]
    head = next(ln for ln in lines if not ln.startswith("#"))
    assert head.split(",") == list(logs.LOG_COLUMNS)
    d = logs.read_log(path)
    assert len(d.t) == 101, "1001 samples, every 10th"
    assert math.isclose(d.dt, 0.01, rel_tol=1e-12)
    full = pd.read_parquet(sim_run / "grnn" / "series.parquet")
    assert (d.q[:, 0] == full["q1"].to_numpy()[::10]).all(), "exact values, not rounded"


def test_export_bad_inputs(tmp_path, sim_run):
    r = CliRunner()
    res = r.invoke(app, ["export", str(tmp_path / "nothing"), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "nothing: no such folder" in res.stderr
    res = r.invoke(app, ["export", str(tmp_path), "--out", str(tmp_path)])
    assert res.exit_code == 2 and "neither an experiment folder" in res.stderr
    res = r.invoke(app, ["export", str(sim_run), "--format", "xlsx", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "'xlsx' is not one of 'csv', 'parquet'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    res = r.invoke(app, ["export", str(sim_run), "--every", "0", "--out", str(tmp_path)])
    assert (
        res.exit_code == 2 and "'--every': Input should be greater than or equal to 1" in res.stderr
    )
    assert not list(tmp_path.glob("*.csv")), "nothing written on bad input"


def test_noisy_trial_export_warns(tmp_path):
    """With measurement noise the series holds true states, not what the controller saw."""
    cfg = write_experiment(
        tmp_path / "n.yaml",
        [{"name": "n", "plant": {"noise": {"q_std": 1e-4}}}],
        defaults={"timing": {"T": 0.1, "Ts": 0.001}},
        name="noisy",
    )
    run_experiment(load_experiment(cfg), tmp_path / "runs")
    res = CliRunner().invoke(app, ["export", str(tmp_path / "runs" / "noisy"), "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "warning: n:" in res.stderr and "measurements" in res.stderr
    # the exported q, dq are what the controller measured, so ingesting the log gives the
    # trial's own metrics: e_log = (q_ref + e) - q_ref differs from e by rounding only
    log_cfg = tmp_path / "ingest.yaml"
    log_cfg.write_text(yaml.safe_dump({
        "experiment": "ingested",
        "trials": [{"name": "n", "source": "log", "path": str(tmp_path / "n.csv")}],
    }))  # fmt: skip
    res = CliRunner().invoke(app, ["run", str(log_cfg), "--out", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    a = json.loads((tmp_path / "runs" / "noisy" / "n" / "metrics.json").read_text())
    b = json.loads((tmp_path / "runs" / "ingested" / "n" / "metrics.json").read_text())
    for key in ("IAE", "ITAE", "rms_e1", "max_abs_e2"):
        assert math.isclose(a[key], b[key], rel_tol=1e-12), key  # a few ulps of q_ref


def test_csv_floats_are_the_shortest_round_trip_text(sim_run, tmp_path):
    """Issue 25.7: every number of an exported CSV is repr(float) of its value (``0.01``, not
    ``0.01000000000000000021``) and reads back to the same float64."""
    res = CliRunner().invoke(app, ["export", str(sim_run), "--format", "csv", "--out",
                                   str(tmp_path / "ex")])  # fmt: skip
    assert res.exit_code == 0, res.output
    path = next((tmp_path / "ex").glob("*.csv"))
    lines = [x for x in path.read_text().splitlines() if not x.startswith("#")]
    cells = [c for line in lines[1:] for c in line.split(",") if c]
    assert len(cells) > 1000
    assert all(repr(float(c)) == c or repr(float(c)) == c + ".0" for c in cells), [
        c for c in cells if repr(float(c)) not in (c, c + ".0")][:5]  # fmt: skip
    back = pd.read_csv(path, comment="#")
    series = pd.read_parquet(next(sim_run.glob("*/series.parquet")))
    np.testing.assert_array_equal(back["t"].to_numpy(), series["t"].to_numpy())  # exact
