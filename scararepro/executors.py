"""Where sweep trials run: in this process, on local processes, or on a Dask cluster.

Every executor runs the same picklable task function (:func:`run_task`) on the same task
payloads (trial configs as JSON dicts), so a sweep gives bit-identical metrics whichever
executor runs it. An executor yields results as they complete (order is not kept; the
sweep table is sorted by trial index afterwards).

* :class:`LocalExecutor` — ``concurrent.futures.ProcessPoolExecutor`` with ``workers``
  processes (default ``os.cpu_count()``); ``workers=1`` runs in this process. Workers
  ignore SIGINT, so Ctrl-C reaches only the parent, which cancels what is queued and
  terminates the workers it started.
* :class:`DaskExecutor` — a ``distributed.Client`` on ``address`` (``tcp://HOST:PORT``),
  or on a private ``LocalCluster`` when no address is given. Needs the optional extra
  ``pip install 'scararepro[distributed]'`` and scararepro importable on the workers.

A trial that raises is returned with status ``error`` and the reason; it never stops the
sweep. With ``engine="auto"`` each trial runs on the compiled loop
(:func:`scararepro.engine.run`) when it supports the config, else on the reference
:func:`scararepro.sim.simulate`; the table's ``engine`` column says which. (The compiled
loop matches the reference to ~1e-12 relative, see ``scararepro.engine``.) Parallelism is
over trials (processes or Dask workers), not inside one.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Protocol


class ExecutorError(Exception):
    """An executor that cannot start (missing extra, bad address). ``str()`` is one line."""


@dataclass(frozen=True)
class TrialTask:
    """Trial configs (``TrialConfig.model_dump(mode="json")``) to run in one call."""

    configs: list[dict]
    store_series: bool = False
    #: ``auto`` (compiled engine when it supports the config), ``reference`` or ``numba``.
    engine: str = "auto"


@dataclass
class TrialResult:
    """A trial's ``metrics.json`` payload (status ok | diverged | error) and its series."""

    metrics: dict
    series: Any = None
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def _run_one(cfg_json: dict, store_series: bool, engine: str = "auto") -> TrialResult:
    import time

    from scararepro import loop
    from scararepro.config import TrialConfig
    from scararepro.runner import trial_metrics
    from scararepro.sweep import error_metrics

    cfg = TrialConfig.model_validate(cfg_json)
    t0 = time.perf_counter()
    try:
        res, used = loop.run(cfg, engine=engine)
        m = {**trial_metrics(cfg, res), "engine": used}
        series = res.to_pandas() if store_series else None
    except Exception as exc:  # recorded as an error trial; the sweep goes on
        m, series = error_metrics(cfg, f"{type(exc).__name__}: {exc}"), None
    return TrialResult(m, series, time.perf_counter() - t0)


def run_task(task: TrialTask) -> list[TrialResult]:
    """Run every trial of ``task`` (the function every executor calls)."""
    return [_run_one(c, task.store_series, task.engine) for c in task.configs]


@dataclass
class Done:
    """One finished task: its ``value`` (what ``fn`` returned) or the ``error`` it raised.

    ``error`` is set when the task could not complete at all (a worker process died, a
    Dask worker was lost); ``fn`` itself records a trial's own exceptions in its result.
    """

    task: Any
    value: Any = None
    error: str | None = None


class Executor(Protocol):
    """Runs ``fn`` over ``tasks`` and yields a :class:`Done` as each one finishes."""

    workers: int

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]: ...

    def close(self, cancel: bool = False) -> None: ...


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]


class SerialExecutor:
    """Runs tasks one after another in this process (debugging, tests, ``--workers 1``)."""

    workers = 1

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]:
        for t in tasks:
            try:
                v = fn(t)
            except Exception as exc:
                yield Done(t, error=_reason(exc))
            else:
                yield Done(t, v)

    def close(self, cancel: bool = False) -> None:
        return None


def _ignore_sigint() -> None:  # pragma: no cover - runs in the worker processes
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """A pool of ``workers`` local processes (default ``os.cpu_count()``).

    If a worker process dies (e.g. a segfault in compiled code), the tasks in flight are
    returned as errors ("worker process died"; any of them may be the culprit), a fresh
    pool is started, and the remaining tasks go on.
    """

    def __init__(self, workers: int | None = None) -> None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise ExecutorError(f"--workers {n}: expected a positive number of processes")
        self.workers = n
        self._pool: ProcessPoolExecutor | None = None
        self._futures: dict[Future, Any] = {}

    def _new_pool(self, n_tasks: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=min(self.workers, n_tasks), initializer=_ignore_sigint
        )

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]:
        tasks = list(tasks)
        if self.workers == 1 or len(tasks) <= 1:
            yield from SerialExecutor().run(fn, tasks)
            return
        self._pool = self._new_pool(len(tasks))
        pending = list(reversed(tasks))
        limit = 2 * self.workers  # queued tasks; a cancel then loses little

        def fill() -> None:
            while pending and len(self._futures) < limit:
                t = pending.pop()
                assert self._pool is not None
                self._futures[self._pool.submit(fn, t)] = t

        fill()
        while self._futures:
            done, _ = wait(list(self._futures), return_when=FIRST_COMPLETED)
            broken = False
            for f in done:
                t = self._futures.pop(f)
                try:
                    yield Done(t, f.result())
                except BrokenProcessPool as exc:
                    broken = True
                    yield Done(t, error=f"worker process died ({_reason(exc)})")
                except Exception as exc:
                    yield Done(t, error=_reason(exc))
            if broken:
                for t in list(self._futures.values()):
                    yield Done(t, error="worker process died while this task was in flight")
                self._futures.clear()
                old, self._pool = self._pool, None
                if old is not None:
                    old.shutdown(wait=False, cancel_futures=True)
                if pending:
                    self._pool = self._new_pool(len(pending))
            fill()
        self.close()

    def close(self, cancel: bool = False) -> None:
        pool, self._pool = self._pool, None
        self._futures = {}
        if pool is None:
            return
        if cancel:
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:  # only the workers this executor started
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(timeout=5)
        else:
            pool.shutdown(wait=True)


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise ExecutorError(
            "--executor dask needs the optional extra: pip install 'scararepro[distributed]' "
            f"({exc})"
        ) from None
    return distributed


class DaskExecutor:
    """Tasks on a Dask distributed cluster at ``address`` (or a private LocalCluster)."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        distributed = _import_distributed()
        self._cluster = None
        try:
            if address is None:
                self._cluster = distributed.LocalCluster(
                    n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                    processes=True, host="127.0.0.1", dashboard_address=None,
                )  # fmt: skip
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(address, timeout=10)
        except (OSError, TimeoutError, ValueError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise ExecutorError(f"--address {address}: cannot connect to Dask ({msg})") from None
        self._futures: list = []
        self.workers = len(self._client.scheduler_info().get("workers", {})) or 1

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]:
        distributed = _import_distributed()
        tasks = list(tasks)
        self._futures = self._client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(self._futures)}
        for fut in distributed.as_completed(self._futures):
            t = tasks[index[fut.key]]
            try:
                yield Done(t, fut.result())
            except Exception as exc:  # KilledWorker, lost connection, ...
                yield Done(t, error=_reason(exc))

    def close(self, cancel: bool = False) -> None:
        if cancel and self._futures:
            self._client.cancel(self._futures)
        self._futures = []
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(kind: str, *, workers: int | None = None, address: str | None = None):
    """``local`` (processes, or in-process when ``workers == 1``) or ``dask``."""
    if kind == "local":
        if address is not None:
            raise ExecutorError("--address is only used with --executor dask")
        return LocalExecutor(workers)
    if kind == "dask":
        return DaskExecutor(address, workers)
    raise ExecutorError(f"--executor {kind!r}: expected local or dask")
