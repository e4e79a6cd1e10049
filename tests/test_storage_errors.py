"""Error paths of results/storage.py: failed atomic writes, damaged JSON, foreign schemas."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from scararepro.results import storage
from scararepro.results.storage import (
    RESULTS_SCHEMA,
    ResultsError,
    read_json,
    read_manifest,
    read_metrics,
    read_series,
    write_json,
    write_parquet,
    write_trial,
)


class Boom(Exception):
    pass


def test_failed_atomic_write_leaves_no_temp_file_and_the_original_intact(tmp_path, monkeypatch):
    path = tmp_path / "m.json"
    write_json(path, {"a": 1})
    before = path.read_bytes()

    def fail(*a, **k):
        raise Boom

    monkeypatch.setattr(storage.os, "replace", fail)
    with pytest.raises(Boom):
        write_json(path, {"a": 2})
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_failed_write_callback_leaves_nothing(tmp_path):
    class Bad(pd.DataFrame):
        def to_parquet(self, *a, **k):  # type: ignore[override]
            raise Boom

    with pytest.raises(Boom):
        write_parquet(tmp_path / "s.parquet", Bad({"x": [1.0]}))
    assert list(tmp_path.iterdir()) == []


def test_failed_trial_write_removes_its_temp_folder_and_keeps_the_old_trial(tmp_path, monkeypatch):
    trial = tmp_path / "t1"
    df = pd.DataFrame({"x": [1.0, 2.0]})
    write_trial(trial, df, {"IAE": 1.0, "ITAE": 2.0, "status": "ok"})
    old = (trial / "metrics.json").read_bytes()

    def fail(*a, **k):
        raise Boom

    monkeypatch.setattr(storage, "write_json", fail)
    with pytest.raises(Boom):
        write_trial(trial, df, {"IAE": 9.0, "ITAE": 9.0, "status": "ok"})
    assert (trial / "metrics.json").read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t1"]


def test_non_finite_floats_are_written_as_null(tmp_path):
    write_json(tmp_path / "x.json", {"a": float("nan"), "b": [float("inf"), 1.0]})
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": None, "b": [None, 1.0]}


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"{not json", "damaged JSON"),
        (b"\xff\xfe\x00", "damaged JSON"),
        (b"[1, 2]", "expected a JSON object"),
        (b'"text"', "expected a JSON object"),
    ],
)
def test_damaged_or_non_object_json_is_one_results_error(tmp_path, content, message):
    path = tmp_path / "x.json"
    path.write_bytes(content)
    with pytest.raises(ResultsError, match=message) as exc:
        read_json(path)
    assert "\n" not in str(exc.value)
    with pytest.raises(ResultsError, match="missing"):
        read_json(tmp_path / "absent.json")


def test_manifest_of_another_schema_or_without_trials_is_refused(tmp_path):
    write_json(tmp_path / "manifest.json", {"schema_version": RESULTS_SCHEMA + 1, "trials": []})
    with pytest.raises(ResultsError, match=f"schema_version {RESULTS_SCHEMA + 1}, expected"):
        read_manifest(tmp_path)
    write_json(tmp_path / "manifest.json", {"trials": []})
    with pytest.raises(ResultsError, match="schema_version None"):
        read_manifest(tmp_path)
    write_json(tmp_path / "manifest.json", {"schema_version": RESULTS_SCHEMA, "trials": {}})
    with pytest.raises(ResultsError, match="missing key 'trials'"):
        read_manifest(tmp_path)
    write_json(tmp_path / "manifest.json", {"schema_version": RESULTS_SCHEMA, "trials": []})
    assert read_manifest(tmp_path)["trials"] == []


def test_metrics_missing_keys_or_bad_status_and_damaged_parquet(tmp_path):
    write_json(tmp_path / "metrics.json", {"IAE": 1.0, "status": "ok"})
    with pytest.raises(ResultsError, match="missing key 'ITAE'"):
        read_metrics(tmp_path)
    write_json(tmp_path / "metrics.json", {"IAE": 1.0, "ITAE": 1.0, "status": "running"})
    with pytest.raises(ResultsError, match="'running' is not ok"):
        read_metrics(tmp_path)
    with pytest.raises(ResultsError, match="missing"):
        read_series(tmp_path)
    (tmp_path / "series.parquet").write_bytes(b"PAR1 not really")
    with pytest.raises(ResultsError, match="damaged Parquet"):
        read_series(tmp_path)
    with pytest.raises(ResultsError, match="no such results folder"):
        storage.experiments(tmp_path / "nowhere")
