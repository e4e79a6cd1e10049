"""The declared unknowns (data/unknowns.yaml), the quasi-random design type and the study."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from test_sweep import write_spec

from scararepro.config import ConfigError
from scararepro.packaged import doc_text
from scararepro.sweeps.executors import LocalExecutor, SerialExecutor
from scararepro.sweeps.run import SWEEP_TABLE, run_sweep
from scararepro.sweeps.spec import load_sweep
from scararepro.sweeps.unknowns import (
    COLUMN_PREFIX,
    design_matrix,
    load_unknowns,
    packaged_path,
    to_point,
    to_values,
)

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "configs/studies/unknowns.yaml"
PAPER = ROOT / "configs/paper"
SMALL = {
    "version": 1,
    "unknowns": {
        "b1": {"key": "controller.gains.b1", "low": 30.0, "high": 60.0, "scale": "log",
               "unit": "rad/s^2", "reason": "a test range around the scenario's value"},
        "alpha_1": {"key": "controller.gains.alpha", "index": 0, "low": 1.0, "high": 3.0,
                    "unit": "rad/s", "reason": "a test range around the scenario's value"},
        "alpha_2": {"key": "controller.gains.alpha", "index": 1, "low": 1.0, "high": 3.0,
                    "unit": "rad/s", "reason": "a test range around the scenario's value"},
    },
}  # fmt: skip


def write_unknowns(path: Path, doc: dict) -> Path:
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- the file
def test_packaged_file_ships_and_every_unknown_sets_a_valid_key_of_both_experiments():
    assert Path(str(packaged_path())).is_file()
    assert str(packaged_path()).endswith("scararepro/data/unknowns.yaml")
    space = load_unknowns()
    assert len(space.unknowns) >= 18
    for need in ("alpha_1", "alpha_2", "b1", "b2", "xi_1", "xi_2", "b3", "b4", "amplitude_x",
                 "amplitude_y", "period", "T", "Ts", "viscous_scale", "coulomb_scale",
                 "payload", "mlp_hidden"):  # fmt: skip
        assert need in space.unknowns
    # both ends of every range give trials that validate (load_sweep validates each one)
    for corner in (0.0, 0.999999):
        point = to_point(space, to_values(space, [corner] * len(space.names)))
        assert point["trajectory.omega"][1] == pytest.approx(2 * point["trajectory.omega"][0])
        T, Ts = point["timing.T"], point["timing.Ts"]
        assert abs(T / Ts - round(T / Ts)) < 1e-9


def test_docs_table_gives_every_range_of_the_file():
    text = doc_text("model.md")
    sec = text[text.index("## 7. The paper's unknowns as a space") :]
    space = load_unknowns()
    for name, u in space.unknowns.items():
        row = next((ln for ln in sec.splitlines() if ln.startswith(f"| `{name}` |")), None)
        assert row is not None, f"docs/model.md 7 has no row for {name}"
        assert f"`{u.key}" in row
        if u.values is not None:
            assert "{" + ", ".join(f"{v:g}" for v in u.values) + "}" in row
        else:
            assert f"{u.low:g} – {u.high:g}" in row, (name, row)
        assert " ".join(u.reason.split())[:40].replace("|", "\\|") in row


@pytest.mark.parametrize(
    "edit, expect",
    [
        (lambda d: d["unknowns"]["b1"].update(low=70.0), r"unknowns\.b1 \(line \d+\): expected low < high"),  # noqa: E501
        (lambda d: d["unknowns"]["b1"].pop("reason"), r"unknowns\.b1\.reason.*: .*(missing|required)"),  # noqa: E501
        (lambda d: d["unknowns"]["b1"].update(colour="red"), r"unknowns\.b1\.colour.*: unknown key"),  # noqa: E501
        (lambda d: d["unknowns"]["alpha_2"].update(index=0), r"unknowns\.alpha_2\.key \(line \d+\): controller\.gains\.alpha is already set by unknown 'alpha_1'"),  # noqa: E501
        (lambda d: d["unknowns"]["b1"].update(scale="log", low=0.0), r"scale log needs low > 0"),
        (lambda d: d.update(version=2), r"version.*: "),
    ],
)  # fmt: skip
def test_a_bad_unknowns_file_is_one_line_naming_the_key(tmp_path, edit, expect):
    doc = yaml.safe_load(yaml.safe_dump(SMALL))
    edit(doc)
    f = write_unknowns(tmp_path / "u.yaml", doc)
    with pytest.raises(ConfigError) as exc:
        load_unknowns(f)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(str(f)), msg
    assert re.search(expect, msg), msg


def test_the_cli_refuses_a_bad_unknowns_file_with_exit_2_and_writes_nothing(tmp_path, cli):
    doc = yaml.safe_load(yaml.safe_dump(SMALL))
    doc["unknowns"]["b1"]["high"] = 10.0
    write_unknowns(tmp_path / "u.yaml", doc)
    spec = write_spec(tmp_path / "s.yaml", {"design": {"n": 4, "unknowns": "u.yaml"}})
    r = cli("sweep", spec, "--out", tmp_path / "runs", "--no-progress")
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "u.yaml: unknowns.b1 (line" in lines[0] and "low < high" in lines[0]
    assert "Traceback" not in r.stderr and not (tmp_path / "runs").exists()


# --------------------------------------------------------------------------- values
def test_log_and_integer_mappings_are_uniform_where_they_say():
    space = load_unknowns()
    u = np.linspace(0, 1, 100_000, endpoint=False)
    hidden = np.array([space.unknowns["mlp_hidden"].value(x) for x in u])
    assert hidden.min() == 5 and hidden.max() == 40 and np.all(hidden == np.round(hidden))
    # uniform in log over [4.5, 40.5): P(hidden = k) = log((k + .5) / (k - .5)) / log(40.5 / 4.5)
    for k in (5, 20, 40):
        want = math.log((k + 0.5) / (k - 0.5)) / math.log(40.5 / 4.5)
        assert np.mean(hidden == k) == pytest.approx(want, abs=2e-4)
    pts = np.array([space.unknowns["grnn_dq_points"].value(x) for x in u])
    assert np.mean(pts == 2) == pytest.approx(0.5, abs=1e-4)  # both ends equally likely
    b1 = np.array([space.unknowns["b1"].value(x) for x in u])
    assert np.median(b1) == pytest.approx(math.sqrt(25 * 100), rel=1e-3)  # log-uniform
    ts = [space.unknowns["Ts"].value(x) for x in (0.0, 0.34, 0.99)]
    assert ts == [0.0005, 0.001, 0.002]


def test_sobol_design_is_seeded_and_a_longer_one_extends_a_shorter_one():
    a = design_matrix(5, 16, method="sobol", seed=3)
    b = design_matrix(5, 64, method="sobol", seed=3)
    np.testing.assert_array_equal(a, b[:16])
    assert not np.array_equal(a, design_matrix(5, 16, method="sobol", seed=4))
    lhs = design_matrix(3, 10, method="lhs", seed=1)
    for j in range(3):  # one point in each tenth of every axis
        assert sorted(np.floor(lhs[:, j] * 10).astype(int)) == list(range(10))


# --------------------------------------------------------------------------- the spec
def test_the_study_expands_both_experiments_paired_on_every_design_point():
    sw = load_sweep(STUDY)
    variants = {"nonadaptive_smc", "grnn_smc", "mlp_smc", "sat", "tanh", "sin_atan"}
    assert {t.variant for t in sw.trials} == variants
    n = sw.spec.design.n
    assert len(sw.trials) == 6 * n
    by_point: dict[int, list] = {}
    for t in sw.trials:
        by_point.setdefault(t.design["design_point"], []).append(t)
    assert sorted(by_point) == list(range(n))
    for trials in by_point.values():
        assert {t.variant for t in trials} == variants
        assert len({tuple(sorted(t.design.items())) for t in trials}) == 1  # paired
        gains = {t.config.controller.gains.model_dump_json() for t in trials}
        assert len(gains) == 1
    # the full design extends the reduced one: its first trials are the same configs
    full = load_sweep(STUDY, design_n=2 * n)
    assert {t.config_hash for t in sw.trials} <= {t.config_hash for t in full.trials}


def test_design_errors_name_the_spec_key(tmp_path):
    write_unknowns(tmp_path / "u.yaml", SMALL)
    cases = [
        ({"design": {"n": 6, "unknowns": "u.yaml"}}, r"sweep\.design.*sobol needs n a power of two"),  # noqa: E501
        ({"design": {"n": 4, "unknowns": "u.yaml", "only": ["b9"]}}, r"sweep\.design\.only\[0\].*no unknown 'b9'"),  # noqa: E501
        ({"design": {"n": 4, "unknowns": "u.yaml"}, "grid": {"controller.gains.b1": [1.0]}}, r"controller\.gains\.b1 is set by an unknown of the design and also varied"),  # noqa: E501
    ]  # fmt: skip
    for sweep, expect in cases:
        spec = write_spec(tmp_path / "s.yaml", sweep)
        with pytest.raises(ConfigError) as exc:
            load_sweep(spec)
        assert "\n" not in str(exc.value) and re.search(expect, str(exc.value)), str(exc.value)
    spec = write_spec(tmp_path / "s.yaml", {"grid": {"controller.gains.b1": [1.0]}})
    with pytest.raises(ConfigError, match="--design-n: the sweep has no design"):
        load_sweep(spec, design_n=8)
    with pytest.raises(ConfigError, match="--design-n 6: sobol needs n a power of two"):
        load_sweep(
            write_spec(tmp_path / "s.yaml", {"design": {"n": 4, "unknowns": "u.yaml"}}), design_n=6
        )
    # a --set on a key the design sets is refused, as on a swept key
    with pytest.raises(ConfigError, match=r"--set controller\.gains\.b1: the sweep varies"):
        load_sweep(spec.parent / "s.yaml", ["controller.gains.b1=3"])


def test_an_element_no_unknown_sets_keeps_the_trials_value(tmp_path):
    write_unknowns(tmp_path / "u.yaml", SMALL)
    spec = write_spec(
        tmp_path / "s.yaml", {"design": {"n": 4, "unknowns": "u.yaml", "only": ["alpha_2"]}}
    )
    sw = load_sweep(spec)
    base = load_sweep(write_spec(tmp_path / "b.yaml", {})).trials[0].config.controller.gains.alpha
    for t in sw.trials:
        a = t.config.controller.gains.alpha
        assert a[0] == base and a[1] == t.design[f"{COLUMN_PREFIX}alpha_2"]


def test_two_bases_with_a_shared_trial_name_are_refused(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text(
        yaml.safe_dump({"base": [str(PAPER / "exp1-controllers.yaml")] * 2, "sweep": {}}),
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match=r"base \(line 1\): trial 'nonadaptive_smc' is in both"):
        load_sweep(f)


def _design_table(tmp_path: Path, executor, sub: str) -> pd.DataFrame:
    write_unknowns(tmp_path / "u.yaml", SMALL)
    spec = write_spec(
        tmp_path / "s.yaml",
        {"name": "space", "design": {"n": 4, "seed": 5, "unknowns": "u.yaml"}},
        trials=[{"name": "smc", "controller": {"kind": "smc"}},
                {"name": "grnn", "controller": {"kind": "grnn"}}],
    )  # fmt: skip
    sw = load_sweep(spec)
    run_sweep(sw, tmp_path / sub, executor=executor, engine="reference")
    return pd.read_parquet(tmp_path / sub / "space" / SWEEP_TABLE)


@pytest.fixture(scope="module")
def serial_design(tmp_path_factory):
    return _design_table(tmp_path_factory.mktemp("serial"), SerialExecutor(), "runs")


def test_the_design_is_stored_in_the_table(tmp_path, serial_design):
    df = serial_design
    assert len(df) == 8 and sorted(df["design_point"].unique()) == [0, 1, 2, 3]
    for name in ("b1", "alpha_1", "alpha_2"):
        col = df[f"{COLUMN_PREFIX}{name}"]
        assert col.notna().all()
        # the same value for both variants of a point (paired)
        assert (df.groupby("design_point")[f"{COLUMN_PREFIX}{name}"].nunique() == 1).all()
    assert df[f"{COLUMN_PREFIX}b1"].between(30, 60).all()
    # each trial ran with the values its row records
    write_unknowns(tmp_path / "u.yaml", SMALL)
    spec = write_spec(
        tmp_path / "s.yaml", {"name": "space", "design": {"n": 4, "seed": 5, "unknowns": "u.yaml"}},
        trials=[{"name": "smc", "controller": {"kind": "smc"}},
                {"name": "grnn", "controller": {"kind": "grnn"}}],
    )  # fmt: skip
    cfg = {t.config.name: t.config for t in load_sweep(spec).trials}
    for _, row in df.iterrows():
        c = cfg[row["trial"]]
        assert row["config_hash"] == c.config_hash()
        assert c.controller.gains.alpha == (
            row[f"{COLUMN_PREFIX}alpha_1"],
            row[f"{COLUMN_PREFIX}alpha_2"],
        )
        assert c.controller.gains.b1 == row[f"{COLUMN_PREFIX}b1"]


def test_the_design_study_resumes_and_equals_across_executors(tmp_path, serial_design):
    df = _design_table(tmp_path, LocalExecutor(2), "runs")
    pd.testing.assert_frame_equal(df, serial_design, check_exact=True)
    # resume: nothing reruns, the table is unchanged
    sw = load_sweep(tmp_path / "s.yaml")
    s = run_sweep(sw, tmp_path / "runs", executor=SerialExecutor(), engine="reference")
    assert (s.ran, s.skipped) == (0, 8)
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "runs" / "space" / SWEEP_TABLE), serial_design, check_exact=True
    )
    # a longer Sobol' design of the same seed reruns only the new points
    s = run_sweep(
        load_sweep(tmp_path / "s.yaml", design_n=8), tmp_path / "runs",
        executor=SerialExecutor(), engine="reference",
    )  # fmt: skip
    assert (s.ran, s.skipped) == (8, 8)


def test_the_design_study_on_dask_equals_in_process(tmp_path, serial_design):
    distributed = pytest.importorskip("distributed")
    from scararepro.sweeps.executors import DaskExecutor

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        df = _design_table(tmp_path, DaskExecutor(cluster.scheduler_address), "runs")
    pd.testing.assert_frame_equal(df, serial_design, check_exact=True)
