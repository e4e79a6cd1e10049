"""`scararepro run` end to end: results layout, resume, --fresh, divergence, `python -m`."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
from conftest import write_experiment

from scararepro.core.scenario import SERIES_COLUMNS
from scararepro.results.storage import read_manifest, read_metrics, read_series

TRIALS = [
    {"name": "smc", "controller": {"kind": "smc"}},
    {"name": "<grnn & co>", "controller": {"kind": "grnn"}},
]
DEFAULTS = {"timing": {"T": 0.5, "Ts": 0.001}, "plant": {"payload": {"mass": 1.0}}}


def _run(cli, cfg, out, *extra):
    result = cli("run", cfg, "--out", out, *extra)
    assert result.exit_code == 0, result.stderr
    assert "Traceback" not in result.stderr
    return result


def test_run_writes_the_documented_layout_and_resumes(cli, tmp_path):
    from scararepro.results.runner import trial_dirname

    cfg = write_experiment(tmp_path / "e.yaml", TRIALS, DEFAULTS, name="cli")
    out = tmp_path / "runs"
    _run(cli, cfg, out)
    exp = out / "cli"
    man = read_manifest(exp)
    assert man["schema_version"] == 1 and man["experiment"] == "cli" and man["complete"]
    assert [t["name"] for t in man["trials"]] == ["smc", "<grnn & co>"]
    assert len(man["resolved_config"]) == 2 and man["config_file_sha256"]
    first = {}
    for t in man["trials"]:
        tdir = exp / t["dir"]
        assert t["dir"] == trial_dirname(t["name"]) and "<" not in t["dir"]
        m = read_metrics(tdir)
        assert isinstance(m["IAE"], float) and isinstance(m["ITAE"], float)
        assert m["status"] == "ok" and m["diverged_at"] is None and m["trial"] == t["name"]
        df = read_series(tdir)
        assert tuple(df.columns) == SERIES_COLUMNS
        assert len(df) == 501 and np.all(np.isfinite(df.to_numpy()))
        np.testing.assert_allclose(df["t"].to_numpy(), np.arange(501) * 1e-3, atol=1e-12)
        first[t["name"]] = (tdir / "metrics.json").read_bytes()
    # second run resumes: stored trials are skipped and their files are untouched
    mtimes = {p: p.stat().st_mtime_ns for p in exp.rglob("metrics.json")}
    _run(cli, cfg, out)
    assert {p: p.stat().st_mtime_ns for p in exp.rglob("metrics.json")} == mtimes
    # --fresh re-runs and, being deterministic, writes the same metrics
    _run(cli, cfg, out, "--fresh")
    for t in read_manifest(exp)["trials"]:
        path = exp / t["dir"] / "metrics.json"
        assert path.stat().st_mtime_ns != mtimes[path]
        assert path.read_bytes() == first[t["name"]]


def test_a_changed_config_is_refused_until_fresh(cli, tmp_path):
    """Issue 9: a stored trial of another config is never replaced silently."""
    from scararepro.results.runner import trial_dirname
    from scararepro.results.storage import ResultsError, StoredConfigDiffers

    cfg = write_experiment(tmp_path / "e.yaml", TRIALS, DEFAULTS, name="cli")
    out = tmp_path / "runs"
    _run(cli, cfg, out)
    paths = [out / "cli" / trial_dirname(t["name"]) / "metrics.json" for t in TRIALS]
    before = [p.stat().st_mtime_ns for p in paths]
    trials = [TRIALS[0], {**TRIALS[1], "controller": {"kind": "grnn", "gains": {"b3": 10}}}]
    write_experiment(tmp_path / "e.yaml", trials, DEFAULTS, name="cli")
    res = cli("run", cfg, "--out", out)
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert re.search(r"<grnn & co>: .*\(controller.gains.b3 50 -> 10\)", res.stderr)
    assert issubclass(StoredConfigDiffers, ResultsError)
    assert [p.stat().st_mtime_ns for p in paths] == before
    _run(cli, cfg, out, "--fresh")
    assert (
        json.loads(paths[1].read_text())["config_hash"]
        == read_manifest(out / "cli")["trials"][1]["config_hash"]
    )


def test_diverging_trial_is_recorded_and_others_still_run(cli, tmp_path):
    trials = [
        {"name": "blows", "plant": {"dq_max": 0.05}},  # reference speed is ~0.3-0.5 rad/s
        {"name": "fine", "controller": {"kind": "smc"}},
    ]
    cfg = write_experiment(tmp_path / "e.yaml", trials, DEFAULTS, name="div")
    _run(cli, cfg, tmp_path / "runs")
    exp = tmp_path / "runs/div"
    bad = json.loads((exp / "blows/metrics.json").read_text())
    assert bad["status"] == "diverged" and "dq_max" in bad["reason"]
    assert 0 < bad["diverged_at"] < 0.5
    assert isinstance(bad["IAE"], float)
    assert read_metrics(exp / "fine")["status"] == "ok"
    man = read_manifest(exp)
    assert [t["status"] for t in man["trials"]] == ["diverged", "ok"]


def test_python_m_help():
    res = subprocess.run([sys.executable, "-m", "scararepro", "--help"], capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert res.returncode == 0 and "run" in res.stdout and "Traceback" not in res.stderr
