"""The CLI a user expects (issue 9): version, help, choices, --json, selection, dry run,
plain output in a pipe, override precedence for run / sweep / observe, clean path errors.

Trials are tiny (T = 0.2 s on the reference loop) so no compilation happens here.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import write_experiment

from scararepro.config import load_experiment
from scararepro.results.storage import read_manifest, read_metrics

DEFAULTS = {"timing": {"T": 0.2, "Ts": 0.001}}
LONG = "a_rather_long_trial_name_that_a_narrow_table_would_cut_short"
TRIALS = [
    {"name": "smc", "controller": {"kind": "smc"}},
    {"name": "grnn_smc", "controller": {"kind": "grnn"}, "timing": {"T": 0.3}},
    {"name": LONG, "controller": {"kind": "smc"}, "saturation": {"kind": "tanh"}},
]


@pytest.fixture
def exp_file(tmp_path) -> Path:
    return write_experiment(tmp_path / "e.yaml", TRIALS, DEFAULTS, name="prod")


def _one_line_error(res, *needles: str) -> None:
    assert res.exit_code == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


def test_version_answers(cli):
    from scararepro import __version__

    res = cli("--version")
    assert res.exit_code == 0
    assert res.stdout.startswith(f"scararepro {__version__}")


@pytest.mark.parametrize("command", ["run", "report", "sweep", "export", "observe"])
def test_help_short_option_lists_choices_and_ends_with_an_example(cli, command, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich wraps help at the terminal's width
    res = cli(command, "-h")
    assert res.exit_code == 0, res.stderr
    text = " ".join(res.stdout.split())
    assert f"Example: scararepro {command}" in text
    if command in ("run", "sweep"):
        assert "auto|reference|numba" in text and "KEY=VALUE" in text and "repeat" in text
    if command == "export":
        assert "csv|parquet" in text


def test_bad_choice_is_one_line_exit_2(cli, exp_file):
    _one_line_error(cli("run", exp_file, "--engine", "fast"), "'fast' is not one of")


def test_run_json_parses_and_pipe_output_is_plain_and_uncut(cli, exp_file, tmp_path):
    out = tmp_path / "runs"
    res = cli("run", exp_file, "--out", out, "--engine", "reference", "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert [t["name"] for t in doc["trials"]] == [t["name"] for t in TRIALS]
    for t in doc["trials"]:
        stored = read_metrics(Path(t["dir"]))
        assert t["IAE"] == stored["IAE"] and t["status"] == "ok" and t["stored"] is False
    # CliRunner's stdout is not a terminal: one plain line a trial, the long name whole
    res = cli("run", exp_file, "--out", out, "--engine", "reference")
    assert res.exit_code == 0
    lines = res.stdout.strip().splitlines()
    assert any(line.startswith(f"{LONG}: ok, IAE ") for line in lines), res.stdout
    assert all("(stored)" in line for line in lines[1:])
    assert "─" not in res.stdout and "…" not in res.stdout
    # -q prints nothing but errors
    res = cli("run", exp_file, "--out", out, "--engine", "reference", "-q")
    assert res.exit_code == 0 and res.stdout == "" and res.stderr == ""


def test_trial_selection_and_dry_run(cli, exp_file, tmp_path):
    out = tmp_path / "runs"
    res = cli("run", exp_file, "--out", out, "--dry-run", "-k", "grnn")
    assert res.exit_code == 0, res.stderr
    docs = [d for d in yaml.safe_load_all(res.stdout) if d]
    assert [d["name"] for d in docs] == ["grnn_smc"]
    assert docs[0]["timing"]["T"] == 0.3, "the resolved config (trial wins over defaults)"
    assert "# prod/grnn_smc: run" in res.stdout
    assert not out.exists(), "a dry run writes nothing"

    res = cli("run", exp_file, "--out", out, "--engine", "reference", "--trial", "smc")
    assert res.exit_code == 0, res.stderr
    assert (out / "prod" / "smc" / "metrics.json").is_file()
    assert not (out / "prod" / "grnn_smc").exists()
    res = cli("run", exp_file, "--out", out, "--dry-run", "--json", "-t", "smc", "-t", "grnn_smc")
    plan = {t["name"]: t["action"] for t in json.loads(res.stdout)["trials"]}
    assert plan == {"smc": "skip (stored)", "grnn_smc": "run"}

    _one_line_error(cli("run", exp_file, "--trial", "grn_smc"), "did you mean 'grnn_smc'?")
    _one_line_error(cli("run", exp_file, "-k", "zzz"), "-k 'zzz': matches no trial")


def test_run_set_wins_over_the_trials_own_value(exp_file):
    exp = load_experiment(exp_file, ["timing.T=0.1"])
    assert {t.timing.T for t in exp.trials} == {0.1}, "grnn_smc sets T: 0.3 itself"


def _sweep_files(tmp_path: Path) -> Path:
    base = write_experiment(
        tmp_path / "base.yaml", [{"name": "smc", "controller": {"kind": "smc"}}], DEFAULTS
    )
    spec = {
        "base": base.name,
        "experiment": "prec",
        "defaults": {"timing": {"T": 0.3}, "controller": {"gains": {"b2": 4.0}}},
        "sweep": {"grid": {"saturation.kind": ["sat", "tanh"]}},
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    return path


def test_sweep_set_is_applied_last_and_refused_on_a_swept_key(cli, tmp_path):
    spec = _sweep_files(tmp_path)
    out = tmp_path / "runs"
    args = ("sweep", spec, "--out", out, "--workers", "1", "--engine", "reference")
    res = cli(*args, "--set", "timing.T=0.2", "--set", "controller.gains.b2=9", "--json")
    assert res.exit_code == 0, res.stderr
    df = pd.read_parquet(out / "prec" / "sweep.parquet")
    assert set(df["T"]) == {0.2}, "--set wins over the spec's defaults (T: 0.3)"
    man = read_manifest(out / "prec")
    assert {t["controller"]["gains"]["b2"] for t in man["resolved_config"]} == {9.0}
    assert man["overrides"] == ["timing.T=0.2", "controller.gains.b2=9"]
    assert json.loads(res.stdout)["ran"] == 2
    # without the --set, the stored trials are another config: refused, named, until --fresh
    _one_line_error(cli(*args, "--json"), "timing.T 0.2 -> 0.3", "--fresh")
    res = cli(*args, "--json", "--fresh")
    assert json.loads(res.stdout)["ran"] == 2
    assert set(pd.read_parquet(out / "prec" / "sweep.parquet")["T"]) == {0.3}
    _one_line_error(
        cli(*args, "--set", "saturation.kind=tanh"), "--set saturation.kind", "sweep.grid"
    )
    _one_line_error(cli(*args, "--set", "controller.gains.bb2=3"), "did you mean 'b2'?")


def test_run_and_sweep_suggest_each_other(cli, tmp_path, exp_file):
    spec = _sweep_files(tmp_path)
    _one_line_error(cli("run", spec), "scararepro sweep")
    _one_line_error(cli("sweep", exp_file), "scararepro run")


def test_observe_takes_a_run_folder_and_set_and_warns_on_another_config(cli, tmp_path):
    cfg = write_experiment(
        tmp_path / "o.yaml", [{"name": "grnn", "controller": {"kind": "grnn"}}], DEFAULTS, "obs"
    )
    out = tmp_path / "runs"
    assert cli("run", cfg, "--out", out, "--engine", "reference").exit_code == 0
    assert cli("export", out / "obs", "--out", tmp_path / "x").exit_code == 0
    log = tmp_path / "x" / "grnn.csv"
    same = cli("observe", log, "--run", out / "obs")
    assert same.exit_code == 0, same.stderr
    assert "warning" not in same.stderr
    by_file = cli("observe", log, "--config", cfg)
    assert json.loads(by_file.stdout) == json.loads(same.stdout)
    other = cli("observe", log, "--run", out / "obs", "--set", "controller.gains.b3=10")
    assert other.exit_code == 0, other.stderr
    assert "warning:" in other.stderr and "another config" in other.stderr
    assert json.loads(other.stdout)["rms_delta_hat"] != json.loads(same.stdout)["rms_delta_hat"]
    _one_line_error(cli("observe", log), "exactly one of --config")
    _one_line_error(cli("observe", log, "--run", tmp_path), "manifest.json")


@pytest.mark.parametrize("bad", ["/proc/scararepro-x", "FILE"])
def test_impossible_out_is_one_line_exit_2(cli, exp_file, tmp_path, bad):
    target = tmp_path / "a-file" if bad == "FILE" else Path(bad)
    if bad == "FILE":
        target.write_text("x")
    runs = tmp_path / "runs"
    res = cli("run", exp_file, "--out", runs, "--trial", "smc", "--engine", "reference")
    assert res.exit_code == 0, res.stderr
    for args in (
        ("run", exp_file, "--out", target),
        ("sweep", _sweep_files(tmp_path), "--out", target),
        ("report", runs, "-o", target),
        ("export", runs / "prod", "-o", target),
    ):
        _one_line_error(cli(*args), "--out", str(target))


def test_report_of_a_missing_folder_says_so(cli, tmp_path):
    _one_line_error(cli("report", tmp_path / "none"), "no such results folder")


def test_export_of_a_sweep_without_series_says_so(cli, tmp_path):
    out = tmp_path / "runs"
    res = cli("sweep", _sweep_files(tmp_path), "--out", out, "--workers", "1", "-q")
    assert res.exit_code == 0, res.stderr
    _one_line_error(cli("export", out / "prec", "-o", tmp_path / "x"), "store_series: true")


def test_cartesian_reference_outside_the_workspace_is_one_line(cli, tmp_path):
    trial = {
        "name": "far",
        "trajectory": {"space": "cartesian", "centre": [2.0, 0.0], "amplitude": [0.1, 0.1]},
    }
    cfg = write_experiment(tmp_path / "c.yaml", [trial], DEFAULTS, "cart")
    res = cli("run", cfg, "--out", tmp_path / "runs")
    _one_line_error(res, "c.yaml", "trajectory")
    assert not (tmp_path / "runs").exists()


def test_progress_lines_are_never_wrapped(cli, tmp_path):
    """A long trial line on stderr (a pipe, 80 columns) stays one line."""
    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    cfg = write_experiment(deep / "e.yaml", [TRIALS[2]], DEFAULTS, name="wrap")
    res = cli("run", cfg, "--out", tmp_path / "runs", "--engine", "reference")
    assert res.exit_code == 0, res.stderr
    assert any(line.startswith("[1/1] wrap/") and line.endswith("Ts=0.001 s")
               for line in res.stderr.splitlines()), res.stderr  # fmt: skip


def test_installed_build_reports_the_stamped_version_and_commit(monkeypatch):
    """An installed copy (no source checkout) reads the commit setuptools-scm stamped."""
    import types

    import scararepro
    from scararepro.results import provenance

    fake = types.SimpleNamespace(__version__="0.1.dev3+gabc1234.d20261215")
    monkeypatch.setattr(scararepro, "_version", fake, raising=False)
    monkeypatch.setattr(provenance, "source_checkout", lambda: None)
    info = provenance.build_info()
    assert info == {"version": "0.1.dev3+gabc1234.d20261215", "commit": "abc1234", "from": "build"}
    assert provenance.workdir_repository(Path("/")) is None, "outside git: no user repository"
