"""Logged trials (issue 4): reading, validation, derivation, and `source: log` runs."""

from __future__ import annotations

import inspect
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from scararepro.cli.app import app
from scararepro.config import ConfigError, LogTrialConfig, MetricsConfig, load_experiment
from scararepro.core import metrics
from scararepro.core.model import forward_kinematics
from scararepro.core.scenario import SERIES_COLUMNS
from scararepro.results import logs, records, tables

DATA = Path(__file__).resolve().parent / "data" / "logs"
BAD = DATA / "bad"
SAMPLE = Path(__file__).resolve().parents[1] / "configs" / "examples" / "sample.csv"
EXAMPLE = Path(__file__).resolve().parents[1] / "configs" / "examples" / "hardware-vs-sim.yaml"


def write_cfg(path: Path, trials: list[dict], defaults: dict | None = None) -> Path:
    path.write_text(
        yaml.safe_dump({"experiment": "logs", "defaults": defaults or {}, "trials": trials})
    )
    return path


def analytic_log(path: Path, t: np.ndarray, **extra) -> dict:
    """q = c + A sin(w t), q_ref = q - 1e-3, with known derivatives; written as CSV."""
    w = np.array([1.3, 2.1])
    q = np.array([0.2, 1.1]) + np.array([0.4, 0.3]) * np.sin(np.outer(t, w))
    dq = np.array([0.4, 0.3]) * w * np.cos(np.outer(t, w))
    cols = {"t": t, "q1": q[:, 0], "q2": q[:, 1], "q1_ref": q[:, 0] - 1e-3}
    cols |= {"q2_ref": q[:, 1] + 2e-3, "u1": np.sin(t), "u2": np.cos(t), **extra}
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.17g")
    return {"q": q, "dq": dq, "w": w}


# --------------------------------------------------------------------------- derivation
def test_derivative_is_second_order():
    """Central differences on sin: the error falls by 4x when dt halves (order 2)."""
    errs = []
    for n in (201, 401, 801):
        t = np.linspace(0.0, 2.0, n)
        errs.append(np.abs(logs.derivative(np.sin(3 * t), t[1] - t[0]) - 3 * np.cos(3 * t)).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    # order 2 gives 4 asymptotically; the one-sided ends converge the same way
    np.testing.assert_allclose(ratios, 4.0, rtol=0.1, err_msg="not second-order")


def test_missing_velocities_are_derived(tmp_path):
    """Without dq columns, dq comes from the differentiator within its truncation bound."""
    t = np.arange(1001) * 0.002
    ref = analytic_log(tmp_path / "a.csv", t)
    d = logs.read_log(tmp_path / "a.csv")
    assert d.derived == ["dq", "dq_ref"]
    # interior: |error| <= dt^2/6 max|dddq| = dt^2/6 A w^3; the ends' one-sided formula has
    # a constant 2x that (dt^2/3); allow that plus float rounding
    bound = (0.002**2) / 3 * np.array([0.4, 0.3]) * ref["w"] ** 3
    assert np.all(np.abs(d.dq - ref["dq"]) <= bound * 1.01 + 1e-12)


def test_units_deg_ms_equal_rad_s(tmp_path):
    t = np.arange(500) * 0.004
    analytic_log(tmp_path / "rad.csv", t)
    df = pd.read_csv(tmp_path / "rad.csv")
    for c in ("q1", "q2", "q1_ref", "q2_ref"):
        df[c] = np.rad2deg(df[c])
    df["t"] = df["t"] * 1000.0
    df.to_csv(tmp_path / "deg.csv", index=False, float_format="%.17g")
    a = logs.read_log(tmp_path / "rad.csv")
    b = logs.read_log(tmp_path / "deg.csv", angle="deg", time="ms")
    # deg->rad and ms->s conversions round at ~1e-16 relative of q (~1 rad), i.e. ~1e-13 of e
    np.testing.assert_allclose(b.t, a.t, rtol=0, atol=1e-15, err_msg="time conversion")
    np.testing.assert_allclose(b.q - b.q_ref, a.q - a.q_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(b.dq, a.dq, rtol=1e-12, atol=1e-12, err_msg="derived dq")


def test_linear_resampling_is_exact_for_linear_signals(tmp_path):
    t = np.arange(50) * 0.01
    t[20:] += 0.003  # one long step: irregular
    cols = {"t": t, "q1": 0.5 + 2 * t, "q2": 1.0 - t, "q1_ref": 0.5 + 2 * t, "q2_ref": 1 - t}
    cols |= {"u1": 3 * t, "u2": -t}
    pd.DataFrame(cols).to_csv(tmp_path / "irr.csv", index=False, float_format="%.17g")
    with pytest.raises(logs.LogError, match=r"row 21 .*irregular sampling"):
        logs.read_log(tmp_path / "irr.csv")
    d = logs.read_log(tmp_path / "irr.csv", resample="linear")
    assert d.resampled and d.warnings
    assert logs.check_sampling(d.t) is None
    np.testing.assert_allclose(np.diff(d.t), 0.01, rtol=1e-9, err_msg="median step")
    np.testing.assert_allclose(d.q[:, 0], 0.5 + 2 * d.t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(d.u[:, 0], 3 * d.t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(d.dq[:, 0], 2.0, rtol=1e-9, err_msg="derivative of 2 t")


# --------------------------------------------------------------------------- bad logs
BAD_CASES = {
    "missing_column.csv": ["missing column 'q1_ref'", "did you mean 'q1_ref'", "'q1ref'"],
    "nan_value.csv": ["row 3 (line 4)", "column 'q2'", "NaN"],
    "inf_value.csv": ["row 4 (line 5)", "column 'u1'", "infinite"],
    "empty_cell.csv": ["row 5 (line 6)", "column 'u2'"],
    "not_numeric.csv": ["row 2 (line 3)", "column 'q1'", "expected a number", "'abc'"],
    "empty.csv": ["empty file", "header"],
    "header_only.csv": ["no data rows"],
    "too_few_rows.csv": ["2 data rows", "at least 3"],
    "time_repeated.csv": ["row 4 (line 5)", "column 't'", "repeats", "strictly increasing"],
    "time_decreasing.csv": ["row 5 (line 6)", "goes back", "strictly increasing"],
    "irregular.csv": ["row 6 (line 7)", "irregular sampling", "1%", "resample: linear"],
    "half_pair.csv": ["'dq1' is present but 'dq2' is missing"],
    "duplicate_column.csv": ["'q1' appears more than once"],
    # issue 11 item 6: a log is read as it is or refused
    "decimal_comma.csv": [
        "row 3 (line 4)", "8 fields, expected 7", "decimal comma in column 'q2'", "'1,2'",
    ],
    "short_row.csv": ["row 4 (line 5)", "6 fields, expected 7"],
    "huge_angle.csv": ["row 4 (line 5)", "column 'q1'", "1e+300 rad > 100 rad"],
    "huge_velocity.csv": ["row 3 (line 4)", "column 'dq2'", "2e+04 rad/s > 10000 rad/s"],
    "huge_command.csv": ["row 5 (line 6)", "column 'u1'", "1e+07 > 1e+06", "MAX_ABS_COMMAND"],
    "angle_jump.csv": ["row 4 (line 5)", "column 'dq2' (derived from 'q2'", "> 10000 rad/s"],
    "huge_time.csv": ["metric 'ITAE' = inf is not finite", "columns t, q, q_ref"],
    "utf16.csv": ["UTF-16", "save it as UTF-8"],
    "gzip.csv": ["gzip-compressed"],
    "nul_bytes.csv": ["NUL bytes"],
    "control_chars.csv": ["missing column 't'", "'\\x1b[31mt'", "'u2\\x07'"],
}  # fmt: skip


def test_every_bad_fixture_has_a_case():
    assert sorted(p.name for p in BAD.glob("*.csv")) == sorted([*BAD_CASES, "degrees_as_rad.csv"])


@pytest.fixture()
def stored(tmp_path):
    """An experiment already stored from the good sample log; returns (out, cfg path, bytes)."""
    good = {"name": "good", "source": "log", "path": str(SAMPLE)}
    cfg = write_cfg(tmp_path / "exp.yaml", [good])
    out = tmp_path / "runs"
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    files = sorted(p for p in (out / "logs").rglob("*") if p.is_file())
    return out, good, {p: p.read_bytes() for p in files}


@pytest.mark.parametrize("name", sorted(BAD_CASES))
def test_bad_log_one_line_error_exit_2_nothing_touched(name, stored, tmp_path):
    out, good, before = stored
    cfg = write_cfg(
        tmp_path / "bad.yaml", [good, {"name": "bad", "source": "log", "path": str(BAD / name)}]
    )
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out), "--fresh"])
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert err.isprintable(), f"raw control characters in {err!r}"
    assert name in err
    for frag in BAD_CASES[name]:
        assert frag in err, (frag, err)
    assert "Traceback" not in res.output
    after = sorted(p for p in (out / "logs").rglob("*") if p.is_file())
    assert after == sorted(before), "files were added or removed"
    assert all(p.read_bytes() == before[p] for p in after), "a stored file changed"


def test_bad_logs_no_numpy_warnings(recwarn):
    """The refused logs are refused by a check, not after numpy overflow warnings."""
    for name in ("huge_angle.csv", "huge_time.csv"):
        with pytest.raises(logs.LogError):
            logs.read_trial_log(LogTrialConfig(name="x", source="log", path=str(BAD / name)))
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_range_limits_are_in_the_stated_units(tmp_path):
    """The bounds are physical: the same numbers in deg and ms are judged after conversion."""
    with pytest.raises(logs.LogError, match=r"5729\.58 deg \(100 rad\)"):
        logs.read_log(BAD / "huge_angle.csv", angle="deg")
    t = np.arange(20) * 0.01
    analytic_log(tmp_path / "a.csv", t)
    df = pd.read_csv(tmp_path / "a.csv")
    df["q1"] = 200.0  # rad: beyond the bound, but 200 deg is an angle
    df.to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(logs.LogError, match=r"row 1 \(line 2\).*in degrees\? set units\.angle"):
        logs.read_log(tmp_path / "a.csv")
    assert logs.read_log(tmp_path / "a.csv", angle="deg").q[0, 0] == pytest.approx(np.deg2rad(200))


def test_field_count_checked_with_comments_blank_lines_and_extra_columns(tmp_path):
    """Line numbers count the comment lines; blank lines are skipped (not rows)."""
    t = np.arange(10) * 0.01
    analytic_log(tmp_path / "a.csv", t, note=["x"] * 10)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert len(logs.read_log(tmp_path / "a.csv").t) == 10, "an ignored text column is fine"
    lines[6] += ",extra"
    (tmp_path / "b.csv").write_text("\n".join(["# c", "# c", *lines[:4], "", *lines[4:]]) + "\n")
    with pytest.raises(logs.LogError, match=r"row 6 \(line 10\): 9 fields, expected 8"):
        logs.read_log(tmp_path / "b.csv")


def test_semicolon_separated_log_gets_a_hint(tmp_path):
    (tmp_path / "s.csv").write_text("t;q1;q2;q1_ref;q2_ref;u1;u2\n0;0,1;0;0;0;0;0\n")
    with pytest.raises(logs.LogError, match=r"missing column 't'.*semicolon-separated"):
        logs.read_log(tmp_path / "s.csv")


def test_utf8_bom_is_read(tmp_path):
    """A UTF-8 byte-order mark (spreadsheet exports) is not part of the first column's name."""
    t = np.arange(10) * 0.01
    analytic_log(tmp_path / "a.csv", t)
    (tmp_path / "b.csv").write_bytes(b"\xef\xbb\xbf" + (tmp_path / "a.csv").read_bytes())
    np.testing.assert_array_equal(
        logs.read_log(tmp_path / "b.csv").q, logs.read_log(tmp_path / "a.csv").q
    )


def test_unit_mismatch_warns_then_strict_refuses(tmp_path):
    cfg = write_cfg(
        tmp_path / "d.yaml",
        [{"name": "d", "source": "log", "path": str(BAD / "degrees_as_rad.csv")}],
    )
    out = tmp_path / "runs"
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "warning:" in res.stderr and "degrees" in res.stderr
    assert math.isclose(logs.LOG_ANGLE_LIMIT, 8 * math.pi)
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "r2"), "--strict"])
    assert res.exit_code == 2
    assert "degrees_as_rad.csv" in res.stderr and "units.angle: deg" in res.stderr
    assert not (tmp_path / "r2").exists(), "strict failure wrote something"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_row_limit_refuses_in_bounded_reads(tmp_path, monkeypatch, fmt):
    """Above MAX_ROWS the log is refused (CSV: while streaming chunks, Parquet: metadata)."""
    monkeypatch.setattr(tables, "MAX_ROWS", 100)
    monkeypatch.setattr(tables, "CSV_CHUNK_ROWS", 30)
    t = np.arange(150) * 0.01
    analytic_log(tmp_path / "big.csv", t)
    path = tmp_path / f"big.{fmt}"
    if fmt == "parquet":
        pd.read_csv(tmp_path / "big.csv").to_parquet(path)
    with pytest.raises(logs.LogError, match=r"big\.\w+: .*exceeds the limit of 100 rows"):
        logs.read_log(path)
    monkeypatch.setattr(tables, "MAX_ROWS", 150)
    assert len(logs.read_log(path).t) == 150


def test_parquet_non_numeric_column(tmp_path):
    t = np.arange(10) * 0.01
    analytic_log(tmp_path / "a.csv", t)
    df = pd.read_csv(tmp_path / "a.csv")
    df["u1"] = "x"
    df.to_parquet(tmp_path / "a.parquet")
    with pytest.raises(logs.LogError, match=r"a\.parquet: column 'u1' has type .*expected numbers"):
        logs.read_log(tmp_path / "a.parquet")


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(logs.LogError, match="does not exist"):
        logs.read_log(tmp_path / "nope.csv")
    (tmp_path / "x.dat").write_text("t\n")
    with pytest.raises(logs.LogError, match="expected .csv or .parquet"):
        logs.read_log(tmp_path / "x.dat")


# --------------------------------------------------------------------------- config
def test_log_trial_config(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "l.csv").write_bytes(SAMPLE.read_bytes())
    cfg = write_cfg(
        tmp_path / "e.yaml",
        [{"name": "sim", "controller": {"kind": "smc"}}, {"name": "log", "source": "log",
          "path": "sub/l.csv", "controller": {"gains": {"alpha": 3.0}}}],
        defaults={"timing": {"T": 1.0}, "trajectory": {"space": "joint"}},
    )  # fmt: skip
    exp = load_experiment(cfg)
    sim, log = exp.trials
    assert sim.timing.T == 1.0
    assert isinstance(log, LogTrialConfig)
    assert log.path == str(tmp_path / "sub" / "l.csv"), "path resolved against the YAML's folder"
    h = log.config_hash()
    # moving the file does not change the hash; editing it does
    moved = log.model_copy(update={"path": str(SAMPLE)})
    assert moved.config_hash() == h
    (tmp_path / "sub" / "l.csv").write_bytes(SAMPLE.read_bytes() + b"\n")
    assert log.config_hash() != h


def test_log_trial_refuses_its_own_timing(tmp_path):
    cfg = tmp_path / "e.yaml"
    cfg.write_text(
        "experiment: e\ntrials:\n  - name: l\n    source: log\n    path: x.csv\n"
        "    timing: {T: 2}\n"
    )
    with pytest.raises(ConfigError, match=r"e\.yaml: trials\[0\]\.timing \(line 6\): unknown key"):
        load_experiment(cfg)
    cfg.write_text(
        "experiment: e\ntrials:\n  - name: l\n    source: log\n    path: x.csv\n"
        "    units: {angle: grad}\n"
    )
    with pytest.raises(ConfigError, match=r"trials\[0\]\.units\.angle \(line 6\): .*'grad'"):
        load_experiment(cfg)


# --------------------------------------------------------------------------- runs
def test_log_trial_stores_the_simulated_layout(tmp_path):
    cfg = write_cfg(
        tmp_path / "e.yaml",
        [{"name": "l", "source": "log", "path": str(SAMPLE),
          "metadata": {"robot": "SR-800 #2", "notes": "n"}}],
    )  # fmt: skip
    out = tmp_path / "runs"
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    man = json.loads((out / "logs" / "manifest.json").read_text())
    assert man["trials"][0]["source"] == "log"
    m = json.loads((out / "logs" / "l" / "metrics.json").read_text())
    assert (m["source"], m["status"], m["metadata"]["robot"]) == ("log", "ok", "SR-800 #2")
    assert m["log"]["rows"] == 501 and m["log"]["derived"] == []
    s = pd.read_parquet(out / "logs" / "l" / "series.parquet")
    assert list(s.columns) == list(SERIES_COLUMNS)
    assert s[["w_norm_a", "w_norm_b"]].isna().all().all(), "unknowable weights are NaN"
    q = s[["q1", "q2"]].to_numpy()
    np.testing.assert_array_equal(s[["x", "y"]].to_numpy(), forward_kinematics(q, (0.445, 0.355)))
    e = q - s[["q1_ref", "q2_ref"]].to_numpy()
    de = s[["dq1", "dq2"]].to_numpy() - s[["dq1_ref", "dq2_ref"]].to_numpy()
    np.testing.assert_array_equal(s[["r1", "r2"]].to_numpy(), de + 2.0 * e)  # default alpha
    # resume: same log, same hash -> skipped; nothing rewritten
    mtime = (out / "logs" / "l" / "metrics.json").stat().st_mtime_ns
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0
    assert (out / "logs" / "l" / "metrics.json").stat().st_mtime_ns == mtime


def test_sample_log_and_its_twin(tmp_path):
    """The sample is the twin, exported at 100 Hz: metrics agree to the trapezoid's accuracy."""
    assert SAMPLE.stat().st_size < 200_000
    assert "SIMULATED" in SAMPLE.read_text().splitlines()[1]
    out = tmp_path / "runs"
    res = CliRunner().invoke(app, ["run", str(EXAMPLE), "--out", str(out)])
    assert res.exit_code == 0, res.output
    twin = json.loads((out / "hardware-vs-sim" / "twin" / "metrics.json").read_text())
    log = json.loads((out / "hardware-vs-sim" / "logged" / "metrics.json").read_text())
    assert "not hardware" in log["metadata"]["robot"]
    # trapezoidal IAE/ITAE at 10 ms instead of 1 ms: O(dt^2) on a smooth |e|, measured ~1e-5
    for k in ("IAE", "ITAE", "rms_e1", "rms_e2"):
        assert math.isclose(log[k], twin[k], rel_tol=1e-3), (
            f"{k}: log {log[k]} vs twin {twin[k]}; if the simulation changed on purpose, "
            "regenerate the sample with tests/data/logs/make_sample.py"
        )
    assert log["max_abs_e2"] <= twin["max_abs_e2"], "decimation cannot raise a maximum"


# --------------------------------------------------------------------------- metrics config
_SAMPLE_DATA: list = []


def sample_data() -> logs.LogData:
    """The sample log, read once per session (hypothesis examples share it)."""
    if not _SAMPLE_DATA:
        _SAMPLE_DATA.append(logs.read_log(SAMPLE))
    return _SAMPLE_DATA[0]


def log_cfg(**metrics) -> LogTrialConfig:
    return LogTrialConfig(name="l", source="log", path=str(SAMPLE), metrics=metrics)


@pytest.mark.parametrize("skip", [0.0, 2.0])
def test_log_metrics_honour_chatter_skip(skip):
    """Issue 10: a logged trial's chattering index leaves out the first ``chatter_skip`` s."""
    d = sample_data()
    cfg = log_cfg(chatter_skip=skip)
    got = records.log_record(cfg, d, logs.trial_metrics(cfg, d))
    want = metrics.compute(d.t, d.q - d.q_ref, d.u, chatter_skip=skip)
    assert got["chatter_pct_u1"] == want["chatter_pct_u1"], (skip, got["chatter_pct_u1"])


def test_every_metrics_field_reaches_compute():
    """Every MetricsConfig field is a keyword of metrics.compute (compute_for passes them all)."""
    assert set(MetricsConfig.model_fields) <= set(inspect.signature(metrics.compute).parameters)


@settings(max_examples=25, deadline=None)
@given(
    units=st.sampled_from(["rad", "deg"]),
    window=st.floats(1e-3, 1.0, allow_nan=False),
    skip=st.floats(0.0, 6.0, allow_nan=False),
)
def test_log_metrics_equal_compute_for_any_metrics_config(units, window, skip):
    """Logged-trial metrics are metrics.compute on the same t, e, u for any MetricsConfig."""
    d = sample_data()
    mc = {"units": units, "chatter_window": window, "chatter_skip": skip}
    cfg = log_cfg(**mc)
    got = records.log_record(cfg, d, logs.trial_metrics(cfg, d))
    want = metrics.compute(d.t, d.q - d.q_ref, d.u, **mc)
    # NaN-safe: an empty chattering window (skip = T) is NaN in both (docs/model.md, Metrics)
    same = {k: got[k] == v or (math.isnan(got[k]) and math.isnan(v)) for k, v in want.items()}
    assert all(same.values()), {k: (got[k], want[k]) for k, ok in same.items() if not ok}


def test_resampled_grid_is_held_to_the_row_limit(tmp_path, monkeypatch):
    """``resample: linear`` makes ``floor(span / median dt) + 1`` samples: exactly the limit
    is read, one more is refused naming the gap and its row (issue 24)."""
    from scararepro.results import logdata

    t = np.append(np.arange(9) * 0.01, 0.99)  # median step 0.01 s: a grid of 100 samples
    analytic_log(tmp_path / "g.csv", t)
    monkeypatch.setattr(logdata, "MAX_ROWS", 100)
    d = logs.read_log(tmp_path / "g.csv", resample="linear")
    assert len(d.t) == 100 and d.resampled
    monkeypatch.setattr(logdata, "MAX_ROWS", 99)
    with pytest.raises(logs.LogError) as err:
        logs.read_log(tmp_path / "g.csv", resample="linear")
    msg = str(err.value)
    assert "g.csv: row 10 (line 11), column 't': a gap of 0.91 s" in msg, msg
    assert "would make 100 samples, more than the limit of 99 rows" in msg, msg
