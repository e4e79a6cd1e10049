"""Sweep specs: expansion (grid / zip / random / replicates), validation, run, resume.

Trials are tiny (T = 0.3 s at Ts = 1 ms: 300 samples, ~0.05 s each on the reference loop)
and use ``engine="reference"`` so no compilation happens here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
import yaml

from scararepro.config import ConfigError, TrialConfig
from scararepro.results.storage import read_json
from scararepro.sweeps.executors import SerialExecutor
from scararepro.sweeps.run import SWEEP_TABLE, run_sweep
from scararepro.sweeps.spec import SweepSpec, load_sweep, sweep_points

T_SHORT = 0.3  # [s] trial length of every sweep test (300 samples)


def write_spec(path: Path, sweep: dict, trials=None, defaults=None, name="tiny") -> Path:
    doc = {
        "experiment": name,
        "defaults": defaults
        or {"timing": {"T": T_SHORT, "Ts": 0.001}, "plant": {"noise": {"q_std": 1e-4}}},
        "trials": trials or [{"name": "grnn", "controller": {"kind": "grnn"}}],
        "sweep": sweep,
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def run(sw, out, **kw):
    return run_sweep(sw, out, executor=SerialExecutor(), engine="reference", **kw)


# --------------------------------------------------------------------------- expansion
def test_grid_is_the_cartesian_product_and_zip_pairs(tmp_path):
    spec = SweepSpec.model_validate(
        {
            "grid": {"saturation.kind": ["sat", "tanh"], "controller.gains.b2": [2, 5, 10]},
            "zip": {"controller.gains.b3": [10, 50], "controller.gains.b4": [0.1, 0.5]},
        }
    )
    pts = sweep_points(spec)
    assert len(pts) == 2 * 3 * 2
    # every grid combination occurs exactly once per zip pair, and zip values stay paired
    combos = {
        (p["saturation.kind"], p["controller.gains.b2"], p["controller.gains.b3"]) for p in pts
    }
    assert len(combos) == 12
    assert all(
        (p["controller.gains.b3"], p["controller.gains.b4"]) in {(10, 0.1), (50, 0.5)} for p in pts
    )


def test_random_draws_are_seeded_and_inside_their_ranges():
    raw = {
        "random": {
            "n": 200,
            "seed": 7,
            "params": {
                "plant.payload.mass": {"dist": "uniform", "low": 0.5, "high": 2.0},
                "controller.gains.b1": {"dist": "loguniform", "low": 5.0, "high": 50.0},
                "plant.inertia_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
                "saturation.kind": {"dist": "choice", "values": ["tanh", "sat"]},
            },
        }
    }
    a = sweep_points(SweepSpec.model_validate(raw))
    b = sweep_points(SweepSpec.model_validate(raw))
    assert a == b  # same seed, same draws
    raw["random"]["seed"] = 8
    assert sweep_points(SweepSpec.model_validate(raw)) != a
    m = [p["plant.payload.mass"] for p in a]
    b1 = [p["controller.gains.b1"] for p in a]
    assert 0.5 <= min(m) and max(m) < 2.0
    assert 5.0 <= min(b1) and max(b1) < 50.0
    # log-uniform: log(b1) is uniform, so its median is the geometric mean (sqrt(250) = 15.8);
    # with 200 draws the sample median of a U(log 5, log 50) lies within 0.2 in log units
    assert abs(math.log(sorted(b1)[100]) - math.log(math.sqrt(250.0))) < 0.2
    assert {p["saturation.kind"] for p in a} == {"tanh", "sat"}


def test_replicates_set_seeds_and_names_are_unique(tmp_path):
    f = write_spec(
        tmp_path / "s.yaml",
        {
            "grid": {"saturation.kind": ["tanh", "sin_atan"]},
            "replicates": 3,
            "base_seed": 10,
            "seed_keys": ["timing.seed", "controller.mlp.seed"],
        },
        trials=[
            {"name": "grnn", "controller": {"kind": "grnn"}},
            {"name": "smc", "controller": {"kind": "smc"}},
        ],
    )
    sw = load_sweep(f)
    assert len(sw.trials) == 2 * 2 * 3
    assert sorted({t.config.timing.seed for t in sw.trials}) == [10, 11, 12]
    assert all(t.config.controller.mlp.seed == t.config.timing.seed for t in sw.trials)
    assert all(t.config.timing.seed == 10 + t.replicate for t in sw.trials)
    assert len({t.config.name for t in sw.trials}) == len(sw.trials)
    assert len({t.config_hash for t in sw.trials}) == len(sw.trials)
    # a swept value reaches the validated config
    assert {(t.point["saturation.kind"], t.config.saturation.kind) for t in sw.trials} == {
        ("tanh", "tanh"),
        ("sin_atan", "sin_atan"),
    }


def test_variants_select_base_trials(tmp_path):
    f = write_spec(
        tmp_path / "s.yaml",
        {"variants": ["smc"], "grid": {"controller.gains.b2": [2.0, 4.0]}},
        trials=[
            {"name": "grnn", "controller": {"kind": "grnn"}},
            {"name": "smc", "controller": {"kind": "smc"}},
        ],
    )
    sw = load_sweep(f)
    assert [t.variant for t in sw.trials] == ["smc", "smc"]
    assert [t.config.controller.gains.b2 for t in sw.trials] == [2.0, 4.0]


def test_own_file_with_base_and_defaults(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(
        yaml.safe_dump(
            {
                "experiment": "base",
                "defaults": {"timing": {"T": 5.0, "Ts": 0.001}},
                "trials": [{"name": "a", "controller": {"kind": "smc"}}],
            }
        )
    )
    spec = tmp_path / "study.yaml"
    spec.write_text(
        "base: base.yaml\n"
        "defaults: {timing: {T: 0.3}}\n"
        "sweep: {grid: {controller.gains.b1: [10, 20]}}\n"
    )
    sw = load_sweep(spec)
    assert sw.name == "study"
    assert [t.config.timing.T for t in sw.trials] == [0.3, 0.3]
    assert [t.config.controller.gains.b1 for t in sw.trials] == [10.0, 20.0]
    # the expanded config equals the one `run` would build from the same values
    direct = TrialConfig.model_validate(
        {"name": sw.trials[0].config.name, "controller": {"kind": "smc", "gains": {"b1": 10}},
         "timing": {"T": 0.3, "Ts": 0.001}}
    )  # fmt: skip
    assert sw.trials[0].config_hash == direct.config_hash()


# --------------------------------------------------------------------------- bad specs
@pytest.mark.parametrize(
    ("sweep", "expect"),
    [
        (
            {"grid": {"controller.gains.b2": [1.0, -1.0]}},
            ["sweep.grid.controller.gains.b2", "line", "-1"],
        ),
        (
            {"grid": {"controller.gains.bb2": [1.0]}},
            ["sweep.grid.controller.gains.bb2", "unknown key"],
        ),
        (
            {"zip": {"controller.gains.b3": [1, 2], "controller.gains.b4": [1]}},
            ["sweep.zip", "equal lengths"],
        ),
        (
            {"grid": {"saturation.kind": ["tanh", "nope"]}},
            ["sweep.grid.saturation.kind", "unknown saturation"],
        ),
        ({"gird": {"a": [1]}}, ["sweep.gird", "unknown key"]),
        ({"replicates": 0}, ["sweep.replicates", "line"]),
        (
            {
                "random": {
                    "n": 2,
                    "params": {"plant.payload.mass": {"dist": "uniform", "low": 2, "high": 1}},
                }
            },
            ["sweep.random.params.plant.payload.mass", "low < high"],
        ),
        ({"variants": ["nope"]}, ["sweep.variants[0]", "no trial named 'nope'"]),
        ({"grid": {"timing.seed": [1]}, "replicates": 2}, ["seed_keys", "also swept"]),
        ({"grid": {"controller.gains.b2": [1, 1]}}, ["share the name"]),
    ],
)
def test_bad_spec_is_one_line_with_file_and_key(tmp_path, sweep, expect):
    f = write_spec(tmp_path / "bad.yaml", sweep)
    with pytest.raises(ConfigError) as exc:
        load_sweep(f)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(f))
    for part in expect:
        assert part in msg, msg


def test_cli_bad_spec_exits_2_without_traceback(tmp_path, cli):
    f = write_spec(tmp_path / "bad.yaml", {"grid": {"controller.gains.b2": [0.0]}})
    r = cli("sweep", f, "--out", tmp_path / "runs", "--workers", "1")
    assert r.exit_code == 2
    err = r.stderr.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    assert "sweep.grid.controller.gains.b2 (line" in err


# --------------------------------------------------------------------------- running
def test_run_writes_tidy_table_and_manifest(tmp_path):
    f = write_spec(
        tmp_path / "s.yaml", {"grid": {"saturation.kind": ["tanh", "sat"]}, "replicates": 2}
    )
    sw = load_sweep(f)
    s = run(sw, tmp_path / "runs")
    assert s.complete and s.counts == {"ok": 4}
    df = pd.read_parquet(tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE)
    assert len(df) == 4
    for col in (
        "saturation.kind",
        "IAE",
        "ITAE",
        "status",
        "config_hash",
        "seed",
        "variant",
        "engine",
    ):
        assert col in df.columns
    assert list(df["trial_index"]) == [0, 1, 2, 3]
    assert list(df["saturation.kind"]) == list(df["saturation"])  # swept column == resolved value
    assert set(df["config_hash"]) == {t.config_hash for t in sw.trials}
    assert (df["IAE"] > 0).all() and (df["engine"] == "reference").all()
    man = read_json(tmp_path / "runs" / "tiny-sweep" / "manifest.json")
    assert man["kind"] == "sweep" and man["complete"] is True and man["schema_version"] == 1
    assert len(man["resolved_config"]) == 4
    assert man["trials"] == []  # no store_series: nothing in the runner layout
    assert man["sweep"]["counts"] == {"ok": 4}


def test_metrics_equal_a_plain_run(tmp_path):
    """A sweep trial's IAE is the runner's IAE for the same config (same loop, same seed)."""
    from scararepro.core.sim import simulate
    from scararepro.results.records import sim_record

    f = write_spec(tmp_path / "s.yaml", {"grid": {"controller.gains.b2": [3.0]}})
    sw = load_sweep(f)
    run(sw, tmp_path / "runs")
    df = pd.read_parquet(tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE)
    cfg = sw.trials[0].config
    m = sim_record(cfg, simulate(cfg), "reference")
    assert df["IAE"].iloc[0] == m["IAE"] and df["ITAE"].iloc[0] == m["ITAE"]


def test_resume_skips_stored_trials_and_keeps_values(tmp_path):
    f = write_spec(tmp_path / "s.yaml", {"grid": {"controller.gains.b2": [2.0, 5.0]}})
    sw = load_sweep(f)
    run(sw, tmp_path / "runs")
    before = pd.read_parquet(tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE)
    seen = []
    s = run(sw, tmp_path / "runs", on_result=lambda st, row, skipped: seen.append(skipped))
    assert s.skipped == 2 and s.ran == 0 and seen == [True, True]
    after = pd.read_parquet(tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE)
    pd.testing.assert_frame_equal(before, after)
    # a widened grid runs only the new point
    f2 = write_spec(tmp_path / "s.yaml", {"grid": {"controller.gains.b2": [2.0, 5.0, 8.0]}})
    s = run(load_sweep(f2), tmp_path / "runs")
    assert (s.ran, s.skipped) == (1, 2)


def test_interrupt_keeps_finished_trials_then_resumes(tmp_path):
    f = write_spec(tmp_path / "s.yaml", {"grid": {"controller.gains.b2": [1.0, 2.0, 3.0, 4.0]}})
    sw = load_sweep(f)
    n = {"done": 0}

    def stop_after_two(st, row, skipped):
        n["done"] += 1
        if n["done"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(sw, tmp_path / "runs", on_result=stop_after_two)
    sdir = tmp_path / "runs" / "tiny-sweep"
    assert len(pd.read_parquet(sdir / SWEEP_TABLE)) == 2
    assert read_json(sdir / "manifest.json")["complete"] is False
    s = run(sw, tmp_path / "runs")
    assert (s.ran, s.skipped, s.complete) == (2, 2, True)


def test_diverged_and_error_trials_are_recorded_and_do_not_stop(tmp_path, monkeypatch):
    from scararepro.core import loop

    f = write_spec(
        tmp_path / "s.yaml",
        # dq_max = 1e-3 rad/s: the reference itself moves faster, so the trial diverges
        {"grid": {"plant.dq_max": [100.0, 0.001], "controller.gains.b1": [20.0, 21.0]}},
    )
    real = loop.run

    def flaky(cfg, engine="auto", progress=None, **kw):
        if cfg.controller.gains.b1 == 21.0 and cfg.plant.dq_max == 100.0:
            raise FloatingPointError("boom")
        return real(cfg, engine, progress, **kw)

    monkeypatch.setattr(loop, "run", flaky)
    s = run(load_sweep(f), tmp_path / "runs")
    assert s.counts == {"ok": 1, "diverged": 2, "error": 1}
    df = pd.read_parquet(tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE)
    err = df[df["status"] == "error"].iloc[0]
    assert err["reason"] == "FloatingPointError: boom" and math.isnan(err["IAE"])
    div = df[df["status"] == "diverged"]
    assert div["reason"].str.contains("dq_max").all() and div["diverged_at"].notna().all()
    # a rerun retries only the error trial
    monkeypatch.setattr(loop, "run", real)
    s = run(load_sweep(f), tmp_path / "runs")
    assert (s.ran, s.counts) == (1, {"ok": 2, "diverged": 2})


def test_store_series(tmp_path):
    f = write_spec(
        tmp_path / "s.yaml", {"grid": {"controller.gains.b2": [2.0]}, "store_series": True}
    )
    sw = load_sweep(f)
    run(sw, tmp_path / "runs")
    man = read_json(tmp_path / "runs" / "tiny-sweep" / "manifest.json")
    tdir = tmp_path / "runs" / "tiny-sweep" / man["trials"][0]["dir"]
    series = pd.read_parquet(tdir / "series.parquet")
    assert len(series) == round(T_SHORT / 0.001) + 1
    assert (
        json.loads((tdir / "metrics.json").read_text())["config_hash"] == sw.trials[0].config_hash
    )


def test_cli_sweep_runs_and_prints_summary(tmp_path, cli):
    f = write_spec(tmp_path / "s.yaml", {"grid": {"saturation.kind": ["tanh", "sat"]}})
    r = cli("sweep", f, "--out", tmp_path / "runs", "--workers", "1", "--engine", "reference",
            "--no-progress")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    assert "tiny-sweep" in r.stdout and "ok 2" in r.stderr
    assert (tmp_path / "runs" / "tiny-sweep" / SWEEP_TABLE).is_file()


def test_build_table_keeps_metric_columns_float_when_every_value_is_missing():
    """Issue 25.7: every chattering window empty (stored as null) is a float NaN column, so
    comparisons and means work on it; a text column stays text."""
    from types import SimpleNamespace

    import numpy as np

    from scararepro.sweeps.run import build_table

    sw = SimpleNamespace(swept_keys=[], spec=SimpleNamespace(drawn_keys=[]))
    rows = {i: {"trial_index": i, "status": "ok", "reason": None, "IAE": 1.0 + i,
                "chatter_pct_u1": None, "chatter_pct_u2": None if i else 3.0}
            for i in range(3)}  # fmt: skip
    df = build_table(sw, rows)
    assert df["chatter_pct_u1"].dtype == float and df["chatter_pct_u1"].isna().all()
    assert df["chatter_pct_u2"].dtype == float and df["chatter_pct_u2"].iloc[0] == 3.0
    assert bool((df["chatter_pct_u1"] > 1.0).any()) is False  # NaN-safe: no TypeError
    assert df["reason"].dtype == object  # not a metric
    assert np.isnan(df["chatter_pct_u2"].iloc[1])


def test_summary_rows_come_in_the_studys_order_not_as_strings():
    """Issue 25.7: the hardware study's labels 'elastic K 300, 1000, 10000' as listed, where a
    string sort gave 1000, 10000, 300; a grid's values in the order the spec writes them."""
    from types import SimpleNamespace

    import pandas as pd

    from scararepro.sweeps import summaries as sm

    labels = ["elastic K 300", "elastic K 1000", "elastic K 10000"]
    rows = [{"variant": "grnn", "notes": lab, "status": "ok", "IAE": 1.0 + i, "seed": s}
            for i, lab in enumerate(labels) for s in range(2)]  # fmt: skip
    spec = SimpleNamespace(grid={}, zip={"notes": labels}, random=None, replicates=2,
                           drawn_keys=[])  # fmt: skip
    df = pd.DataFrame(rows)
    got = [r.group[1] for r in sm.summary_rows(df, spec, lost=[False] * len(df))]
    assert got == labels and sorted(labels) != labels  # a string sort would differ
