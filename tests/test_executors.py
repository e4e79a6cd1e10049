"""Executors: local processes and Dask give the same table as in-process, bit for bit."""

from __future__ import annotations

import os
import sys
import time

import pandas as pd
import pytest
from conftest import REPO
from test_sweep import write_spec

from scararepro.cli.console import EXIT_CLUSTER
from scararepro.sweeps import executors
from scararepro.sweeps.executors import _LIBRARY_LOGGERS as LIBRARY_LOGGERS
from scararepro.sweeps.executors import (
    ClusterLost,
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
# (issues 13, 26) Connection errors, lost workers, a silent scheduler, with a stand-in for
# distributed so that no scheduler is needed and nothing waits for a real timeout. The
# same failures on real processes: tests/test_dask_failures.py.
class _FakeDistributed:
    """The parts of ``distributed`` that DaskExecutor uses; Client fails as told.

    ``results`` maps a task to its value (or the exception ``result()`` raises);
    a task not in it never finishes. ``identity`` is what the scheduler answers to a
    health check (an exception is raised).
    """

    def __init__(self, error=None, results=None, identity=None):
        self.error, self.results, self.closed = error, results or {}, []
        self.identity = identity if identity is not None else {"n_workers": 2}
        self.status = "running"

        outer = self

        class LocalCluster:
            scheduler_address = "tcp://127.0.0.1:40000"

            def __init__(self, **kw):
                self.kw = kw

            def close(self, timeout=None):
                outer.closed.append("cluster")

        class Future:
            def __init__(self, key, task):
                self.key, self.task = key, task

            def result(self, timeout=None):
                v = outer.results[self.task]
                if isinstance(v, list):  # one outcome a call
                    v = v.pop(0)
                if isinstance(v, BaseException):
                    raise v
                return v

        class Scheduler:
            @staticmethod
            def identity(n_workers=-1):
                answer = outer.identity() if callable(outer.identity) else outer.identity
                if isinstance(answer, BaseException):
                    raise answer
                return answer

        class Client:
            scheduler = Scheduler()

            def __init__(self, address, timeout=None):
                if outer.error is not None:
                    raise outer.error

            @property
            def status(self):
                return outer.status

            def scheduler_info(self):  # the workers at start: as many as identity says
                n = outer.identity.get("n_workers", 0) if isinstance(outer.identity, dict) else 2
                return {"workers": {f"w{i}": {} for i in range(n)}}

            def sync(self, fn, *args, callback_timeout=None, **kw):
                return fn(*args, **kw)

            def map(self, fn, tasks, pure=True):
                return [Future(f"k{i}", t) for i, t in enumerate(tasks)]

            def cancel(self, futures, force=False):
                outer.closed.append("cancel")

            def close(self, timeout=None):
                outer.closed.append("client")

        class as_completed:  # noqa: N801 - distributed's name
            def __init__(self, futures):
                self.ready = [f for f in futures if outer.done(f.task)][::-1]  # any order
                self.left = len(futures)

            def is_empty(self):
                return self.left == 0

            def add(self, future):
                self.ready.append(future)
                self.left += 1

            def next_batch(self, block=True):
                batch, self.ready = self.ready, []
                self.left -= len(batch)
                return batch

        self.LocalCluster, self.Client, self.as_completed = LocalCluster, Client, as_completed

    def done(self, task) -> bool:
        try:
            return task in self.results
        except TypeError:  # a sweep's TrialTask (unhashable): never finishes here
            return False


def _with_fake(monkeypatch, fake):
    monkeypatch.setitem(sys.modules, "distributed", fake)


@pytest.fixture(autouse=True)
def library_levels():
    """The levels of distributed's loggers back as they were after each test."""
    import logging

    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in LIBRARY_LOGGERS]
    old = {n: logging.getLogger(n).level for n in {*names, *LIBRARY_LOGGERS}}
    yield
    executors.restore_levels(old)


def test_unreachable_scheduler_is_one_line_naming_the_address(monkeypatch, tmp_path, cli):
    err = OSError("Timed out trying to connect to tcp://127.0.0.1:1\n  after 10 s")
    fake = _FakeDistributed(error=err)
    _with_fake(monkeypatch, fake)
    with pytest.raises(ClusterLost) as info:
        DaskExecutor("tcp://127.0.0.1:1", timeout=10)
    assert str(info.value) == (
        "cannot reach the Dask scheduler at tcp://127.0.0.1:1 within 10 s (--dask-timeout)"
    )
    fake.error = OSError("ssl: certificate\n verify failed")  # another reason is named
    with pytest.raises(ClusterLost, match=r"within 30 s \(--dask-timeout\): ssl: certificate "):
        DaskExecutor("tcp://127.0.0.1:1")
    f = write_spec(tmp_path / "s.yaml", SPEC)
    r = cli("sweep", f, "--executor", "dask", "--address", "tcp://127.0.0.1:1")
    assert r.exit_code == EXIT_CLUSTER == 3 and r.stderr.count("\n") == 1
    assert r.stderr.startswith("error: cannot reach the Dask scheduler at tcp://127.0.0.1:1")
    assert r.stderr.rstrip().endswith("nothing was run; run the same command again once it is up")
    assert "Traceback" not in r.stderr


def test_a_malformed_address_is_bad_input(monkeypatch, tmp_path, cli):
    _with_fake(monkeypatch, _FakeDistributed(error=ValueError("missing port number in 'x'")))
    f = write_spec(tmp_path / "s.yaml", SPEC)
    r = cli("sweep", f, "--executor", "dask", "--address", "tcp://x")
    assert r.exit_code == 2 and r.stderr.count("\n") == 1
    assert r.stderr == (
        "error: --address tcp://x: not a Dask scheduler address (missing port number in 'x')\n"
    )


def test_dask_timeout_is_checked(tmp_path, cli):
    f = write_spec(tmp_path / "s.yaml", SPEC)
    for args, msg in (
        (("--dask-timeout", "5"), "--dask-timeout is only used with --executor dask"),
        (
            ("--executor", "dask", "--dask-timeout", "0"),
            "'--dask-timeout': Input should be greater than or equal to 0.1",
        ),
    ):
        r = cli("sweep", f, *args)
        assert r.exit_code == 2 and msg in r.stderr and "Traceback" not in r.stderr, r.stderr
    with pytest.raises(ExecutorError, match=r"^--dask-timeout -1: expected a positive number"):
        DaskExecutor("tcp://127.0.0.1:1", timeout=-1)


def test_a_private_cluster_that_cannot_start_is_closed(monkeypatch):
    fake = _FakeDistributed(error=TimeoutError())
    _with_fake(monkeypatch, fake)
    with pytest.raises(ClusterLost, match=r"^cannot start a local Dask cluster \(TimeoutError\)$"):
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


@pytest.fixture
def fast_checks(monkeypatch):
    """Health checks every 10 ms (the real interval is 1 s)."""
    monkeypatch.setattr(executors, "DASK_CHECK_S", 0.01)
    monkeypatch.setattr(executors, "DASK_POLL_S", 0.005)


@pytest.mark.parametrize(
    ("identity", "status", "line"),
    [
        ({"n_workers": 0}, "running",
         "the Dask scheduler at tcp://s:1 has no worker (none for 0.2 s, --dask-timeout)"),
        (TimeoutError("timed out"), "running",
         "the Dask scheduler at tcp://s:1 did not answer for 0.2 s (--dask-timeout)"),
        ({"n_workers": 2}, "connecting", "lost the Dask scheduler at tcp://s:1"),
    ],
)  # fmt: skip
def test_a_cluster_that_cannot_go_on_ends_the_run_in_bounded_time(
    monkeypatch, fast_checks, identity, status, line
):
    # no task finishes: without the checks, run() would wait forever
    fake = _FakeDistributed(identity=identity)
    _with_fake(monkeypatch, fake)
    ex = DaskExecutor("tcp://s:1", timeout=0.2)
    it = ex.run(lambda x: x, [0, 1])
    fake.status = status
    t0 = time.monotonic()
    with pytest.raises(ClusterLost) as info:
        next(it)
    waited = time.monotonic() - t0
    assert str(info.value) == line
    if status == "running":  # waited the timeout, not much more (a loaded machine: +2 s)
        assert 0.2 <= waited < 2.2
    ex.close(cancel=True)  # a lost scheduler is not asked to cancel (it would not answer)
    assert fake.closed == (["client"] if status != "running" else ["cancel", "client"])


def test_workers_lost_after_some_were_seen_is_named_so(monkeypatch, fast_checks):
    answers = iter([{"n_workers": 2}] * 3)  # three checks see two workers, then none

    fake = _FakeDistributed(results={0: 0}, identity=lambda: next(answers, {"n_workers": 0}))
    _with_fake(monkeypatch, fake)
    ex = DaskExecutor("tcp://s:1", timeout=0.2)
    it = ex.run(lambda x: x, [0, 1, 2])
    next(it)
    with pytest.raises(ClusterLost) as info:
        next(it)
    assert str(info.value) == (
        "lost every Dask worker of the scheduler at tcp://s:1 (none for 0.2 s, --dask-timeout)"
    )
    ex.close()


def test_a_result_lost_with_its_worker_is_waited_for_again(monkeypatch):
    # the worker that held task 1's result died before it was fetched: distributed runs the
    # task again, result() times out meanwhile; no error row, the task is yielded once
    fake = _FakeDistributed(results={0: 0, 1: [TimeoutError(), TimeoutError(), 10]})
    _with_fake(monkeypatch, fake)
    ex = DaskExecutor("tcp://s:1")
    done = list(ex.run(lambda x: x * 10, [0, 1]))
    assert sorted((d.task, d.value, d.error) for d in done) == [(0, 0, None), (1, 10, None)]
    # a result that can never be fetched (the scheduler still there): an error, in bounded tries
    fake.results[1] = [OSError("in <TCP>: connection\n refused")] * (executors.DASK_REFETCH + 1)
    done = {d.task: d for d in ex.run(lambda x: x * 10, [0, 1])}
    assert done[1].error == "result not received (OSError: in <TCP>: connection refused)"
    ex.close()


def test_a_cancelled_future_of_a_lost_scheduler_is_the_cluster_lost(monkeypatch):
    from asyncio import CancelledError

    gone = CancelledError("k1 cancelled for reason: scheduler-connection-lost.")
    fake = _FakeDistributed(results={0: 0, 1: gone})
    _with_fake(monkeypatch, fake)
    ex = DaskExecutor("tcp://s:1")
    with pytest.raises(ClusterLost, match="^lost the Dask scheduler at tcp://s:1$"):
        list(ex.run(lambda x: x, [0, 1]))
    # cancelled by someone else, the scheduler still there: an error of that task only
    fake.results[1] = CancelledError("k1 cancelled for reason: unknown.")
    done = {d.task: d for d in ex.run(lambda x: x, [0, 1])}
    assert done[1].error == "CancelledError: k1 cancelled for reason: unknown."
    ex.close()


def test_distributed_logs_are_silenced_unless_asked(monkeypatch, library_levels):
    import logging

    _with_fake(monkeypatch, _FakeDistributed())
    client_log = logging.getLogger("distributed.client")
    client_log.setLevel(logging.WARNING)  # as distributed's config sets it
    ex = DaskExecutor("tcp://s:1", library_logs=True)  # -v: nothing changes
    assert client_log.isEnabledFor(logging.WARNING)
    ex.close()
    DaskExecutor("tcp://s:1").close()
    # silenced for the rest of the process: the child with its own level, a child created
    # later, and asyncio's leftovers ("Task exception was never retrieved")
    for name in ("distributed.client", "distributed.nanny.new", "asyncio", "tornado"):
        assert not logging.getLogger(name).isEnabledFor(logging.CRITICAL), name
    assert logging.getLogger("scararepro").isEnabledFor(logging.WARNING)  # only those


def test_the_cli_silences_distributed_unless_verbose(monkeypatch, tmp_path, cli, library_levels):
    import logging

    fake = _FakeDistributed(results={}, identity={"n_workers": 0})
    _with_fake(monkeypatch, fake)
    monkeypatch.setattr(executors, "DASK_CHECK_S", 0.01)
    client_log = logging.getLogger("distributed.client")
    client_log.setLevel(logging.WARNING)
    f = write_spec(tmp_path / "s.yaml", SPEC)
    args = ("sweep", f, "--executor", "dask", "--address", "tcp://s:1", "--dask-timeout", "0.1",
            "--out", tmp_path / "runs")  # fmt: skip
    r = cli(*args, "-v")
    assert r.exit_code == 3 and client_log.isEnabledFor(logging.WARNING)  # -v: let through
    assert r.stderr.endswith(
        "error: the Dask scheduler at tcp://s:1 has no worker (none for 0.1 s, --dask-timeout); "
        "0 of 4 trials are stored; run the same command again to resume\n"
    )
    r = cli(*args)
    assert r.exit_code == 3 and not client_log.isEnabledFor(logging.CRITICAL)


def test_a_private_dask_cluster_starts_and_closes_without_warnings(cli, tmp_path):
    """Issue 25.7: ``--executor dask`` without an address, on a machine where another
    cluster holds the dashboard's default port 8787 (held here if free): stderr holds the
    progress and the summary line, no warning (it said "Port 8787 is already in use")."""
    import socket

    pytest.importorskip("distributed")
    held = socket.socket()
    try:
        held.bind(("127.0.0.1", 8787))
        held.listen()
    except OSError:  # taken already: the case itself
        pass
    spec = tmp_path / "tiny.yaml"
    spec.write_text(
        f"base: {REPO / 'configs/paper/exp2-saturations.yaml'}\ndefaults:\n  timing: {{T: 0.1}}\n"
        "sweep:\n  name: tiny\n  grid: {controller.gains.b2: [2.0]}\n  replicates: 1\n",
        encoding="utf-8",
    )
    try:
        r = cli("sweep", spec, "--executor", "dask", "--workers", "1", "--engine", "reference",
                "--out", tmp_path / "runs")  # fmt: skip
    finally:
        held.close()
    assert r.exit_code == 0, r.stderr
    assert "warn" not in r.stderr.lower() and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines[-1].startswith("tiny: 3 trials (3 run, 0 stored): ok 3"), lines
    assert all(x.startswith("tiny: ") for x in lines), lines
