"""Executors: local processes and Dask give the same table as in-process, bit for bit."""

from __future__ import annotations

import os
import sys

import pandas as pd
import pytest
from test_sweep import write_spec

from scararepro.sweeps.executors import (
    DaskExecutor,
    ExecutorError,
    LocalExecutor,
    SerialExecutor,
    make_executor,
)
from scararepro.sweeps.run import SWEEP_TABLE, run_sweep
from scararepro.sweeps.spec import load_sweep

SPEC = {"grid": {"saturation.kind": ["tanh", "sat"]}, "replicates": 2}


def table(tmp_path, executor, sub):
    sw = load_sweep(write_spec(tmp_path / "s.yaml", SPEC))
    run_sweep(sw, tmp_path / sub, executor=executor, engine="reference")
    return pd.read_parquet(tmp_path / sub / sw.name / SWEEP_TABLE)


@pytest.fixture(scope="module")
def serial_table(tmp_path_factory):
    return table(tmp_path_factory.mktemp("serial"), SerialExecutor(), "runs")


def test_local_processes_equal_in_process(tmp_path, serial_table):
    df = table(tmp_path, LocalExecutor(2), "runs")
    # exact equality of every cell: same code, same seeds, floats pickled losslessly
    pd.testing.assert_frame_equal(df, serial_table, check_exact=True)


def test_dask_local_cluster_equals_in_process(tmp_path, serial_table):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        ex = DaskExecutor(cluster.scheduler_address)
        assert ex.workers == 2
        df = table(tmp_path, ex, "runs")
    pd.testing.assert_frame_equal(df, serial_table, check_exact=True)


def test_missing_dask_is_one_clear_line(monkeypatch, tmp_path, cli):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import now raises ImportError
    with pytest.raises(ExecutorError, match=r"pip install 'scararepro\[distributed\]'"):
        make_executor("dask", address="tcp://127.0.0.1:1")
    f = write_spec(tmp_path / "s.yaml", SPEC)
    r = cli("sweep", f, "--executor", "dask", "--address", "tcp://127.0.0.1:1")
    assert r.exit_code == 2
    assert r.stderr.startswith("error: --executor dask needs") and r.stderr.count("\n") == 1


def test_bad_executor_options(tmp_path, cli):
    f = write_spec(tmp_path / "s.yaml", SPEC)
    for args, msg in (
        (("--executor", "spark"), "'--executor': 'spark' is not one of 'local', 'dask'"),
        (("--address", "tcp://x:1"), "only used with --executor dask"),
        (("--workers", "0"), "'--workers': Input should be greater than or equal to 1"),
        (("--engine", "fast"), "'--engine': 'fast' is not one of 'auto', 'reference'"),
    ):
        r = cli("sweep", f, *args)
        assert r.exit_code == 2 and msg in r.stderr and "Traceback" not in r.stderr


def _die_on_two(x: int) -> int:
    if x == 2:
        os._exit(3)  # a worker crash (as a segfault in compiled code would be)
    return x * 10


def test_dead_worker_becomes_an_error_and_the_rest_runs():
    ex = LocalExecutor(2)
    done = list(ex.run(_die_on_two, range(8)))
    ex.close()
    assert sorted(d.task for d in done) == list(range(8))  # every task reported once
    ok = {d.task: d.value for d in done if d.error is None}
    failed = {d.task for d in done if d.error is not None}
    assert 2 in failed and all("worker process died" in d.error for d in done if d.error)
    assert all(v == 10 * k for k, v in ok.items())
    assert len(ok) >= 8 - 2 * 2  # at most the tasks in flight with the crash are lost


# --------------------------------------------------------------------------- Dask errors
# (issue 13) Connection errors and lost workers, with a stand-in for distributed so that
# no scheduler is needed and nothing waits for a timeout.
class _FakeDistributed:
    """The parts of ``distributed`` that DaskExecutor uses; Client fails as told."""

    def __init__(self, error=None, results=None):
        self.error, self.results, self.closed = error, results or {}, []

        outer = self

        class LocalCluster:
            def __init__(self, **kw):
                self.kw = kw

            def close(self, timeout=None):
                outer.closed.append("cluster")

        class Future:
            def __init__(self, key, task):
                self.key, self.task = key, task

            def result(self):
                v = outer.results[self.task]
                if isinstance(v, BaseException):
                    raise v
                return v

        class Client:
            def __init__(self, address, timeout=None):
                if outer.error is not None:
                    raise outer.error

            def scheduler_info(self):
                return {"workers": {"w1": {}, "w2": {}}}

            def map(self, fn, tasks, pure=True):
                return [Future(f"k{i}", t) for i, t in enumerate(tasks)]

            def close(self, timeout=None):
                outer.closed.append("client")

        self.LocalCluster, self.Client = LocalCluster, Client

    @staticmethod
    def as_completed(futures):
        return iter(list(futures)[::-1])  # any order


def _with_fake(monkeypatch, fake):
    monkeypatch.setitem(sys.modules, "distributed", fake)


def test_unreachable_scheduler_is_one_line_naming_the_address(monkeypatch, tmp_path, cli):
    err = OSError("Timed out trying to connect to tcp://127.0.0.1:1\n  after 10 s")
    _with_fake(monkeypatch, _FakeDistributed(error=err))
    with pytest.raises(ExecutorError) as info:
        DaskExecutor("tcp://127.0.0.1:1")
    assert str(info.value) == (
        "--address tcp://127.0.0.1:1: cannot connect to Dask "
        "(Timed out trying to connect to tcp://127.0.0.1:1 after 10 s)"
    )
    f = write_spec(tmp_path / "s.yaml", SPEC)
    r = cli("sweep", f, "--executor", "dask", "--address", "tcp://127.0.0.1:1")
    assert r.exit_code == 2 and r.stderr.count("\n") == 1
    assert "cannot connect to Dask" in r.stderr and "Traceback" not in r.stderr


def test_a_private_cluster_that_cannot_connect_is_closed(monkeypatch):
    fake = _FakeDistributed(error=TimeoutError())
    _with_fake(monkeypatch, fake)
    with pytest.raises(
        ExecutorError, match=r"^--address None: cannot connect to Dask \(TimeoutError\)$"
    ):
        DaskExecutor(workers=2)
    assert fake.closed == ["cluster"]


def test_a_lost_dask_worker_is_an_error_of_that_task_only(monkeypatch):
    class KilledWorker(Exception):
        pass

    lost = KilledWorker("Attempted to run task k1 on 3 different workers,\n all died")
    fake = _FakeDistributed(results={0: 0, 1: lost, 2: 20})
    _with_fake(monkeypatch, fake)
    ex = DaskExecutor("tcp://scheduler:8786")
    assert ex.workers == 2
    done = {d.task: d for d in ex.run(lambda x: x * 10, [0, 1, 2])}
    ex.close()
    assert (done[0].value, done[2].value) == (0, 20) and done[0].error is None
    assert done[1].error == (
        "KilledWorker: Attempted to run task k1 on 3 different workers, all died"
    )
    assert fake.closed == ["client"]
