"""Where sweep trials run: in this process, on local processes, or on a Dask cluster.

Every executor runs the same picklable task function (a sweep's
:func:`scararepro.sweeps.run.run_task`) on the same task payloads, so a sweep gives
bit-identical metrics whichever executor runs it. Nothing here knows what a trial is.
An executor yields results as they complete (order is not kept; the sweep table is
sorted by trial index afterwards).

* :class:`LocalExecutor` — ``workers`` local processes (default ``os.cpu_count()``), one
  task at a time each over a pipe; ``workers=1`` runs in this process. Workers ignore
  SIGINT, so Ctrl-C reaches only the parent, which terminates the workers it started
  (within a few seconds; no helper thread to wait for). Workers die with their parent
  whatever kills it (``PR_SET_PDEATHSIG`` on Linux, plus a re-parenting check).
* :class:`DaskExecutor` — a ``distributed.Client`` on ``address`` (``tcp://HOST:PORT``),
  or on a private ``LocalCluster`` when no address is given. Needs the optional extra
  ``pip install 'scararepro[distributed]'`` and scararepro importable on the workers.
  A cluster that cannot go on (scheduler unreachable, lost or silent; no worker for
  ``timeout`` seconds) raises :class:`ClusterLost`, one line naming the address; the sweep
  keeps what finished and a rerun resumes. distributed's own log lines are kept out of
  the terminal unless asked for (``library_logs``; the CLI's ``-v``).

A trial that raises is returned with status ``error`` and the reason; it never stops the
sweep. With ``engine="auto"`` each trial runs on the compiled loop
(:func:`scararepro.core.engine.run`) when it supports the config, else on the reference
:func:`scararepro.core.sim.simulate`; the table's ``engine`` column says which. (The compiled
loop matches the reference to ~1e-12 relative, see ``scararepro.core.engine``.) Parallelism is
over trials (processes or Dask workers), not inside one.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as mp_wait
from multiprocessing.process import BaseProcess
from typing import Any, Protocol


class ExecutorError(Exception):
    """An executor that cannot start (missing extra, bad address). ``str()`` is one line."""


class ClusterLost(Exception):
    """The Dask cluster cannot go on; ``str()`` is one line naming its address and what happened.

    Raised when the scheduler cannot be reached at start, when the connection to it is lost
    or it stops answering, and when it has had no worker for the executor's ``timeout``
    (none ever, or every one lost). Tasks already finished were yielded; the others are
    not run, so a rerun of the sweep resumes where this one stopped.
    """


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


#: seconds a worker waits between checks that its parent is still alive (fallback of
#: ``PR_SET_PDEATHSIG``, and the only guard off Linux)
PARENT_POLL_S = 0.5
#: seconds :meth:`LocalExecutor.close` waits for a worker to exit before killing it
STOP_TIMEOUT_S = 2.0
#: seconds each step of :meth:`DaskExecutor.close` may take
DASK_CLOSE_TIMEOUT_S = 5.0
#: default seconds a Dask sweep waits for a scheduler that does not answer (at start or
#: during the sweep) and for a worker while the cluster has none (``--dask-timeout``)
DASK_TIMEOUT_S = 30.0
#: seconds between two looks for finished tasks while none is ready
DASK_POLL_S = 0.1
#: seconds between two health checks of the cluster (a call to the scheduler)
DASK_CHECK_S = 1.0
#: times a finished task's result that cannot be fetched is waited for again (its worker
#: died; distributed runs it again) before it is an error of that task
DASK_REFETCH = 3
#: loggers of distributed and its stack silenced unless ``library_logs`` is asked for
_LIBRARY_LOGGERS = ("distributed", "tornado", "bokeh", "asyncio")
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _die_with_parent(parent_pid: int | None) -> None:  # pragma: no cover - in the workers
    """Make this worker process exit when its parent does, whatever kills the parent.

    On Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker as soon as
    the parent dies. It fires when the *thread* that started the worker exits, so it is
    used only for workers started from the parent's main thread. Everywhere, a daemon
    thread also checks every :data:`PARENT_POLL_S` seconds whether this process was
    re-parented (to init or a subreaper) and then exits.

    Parameters
    ----------
    parent_pid : the pid of the parent, when the worker was started from its main thread
        and is its direct child (start methods ``fork`` and ``spawn``); else ``None``
        (only the re-parenting check runs).
    """
    if parent_pid is not None and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the watcher below still runs
            pass
    ppid = os.getppid()
    if parent_pid is not None and ppid != parent_pid:
        os._exit(1)  # the parent died before prctl took effect

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != ppid:
                os._exit(1)

    threading.Thread(target=watch, name="scararepro-parent-watch", daemon=True).start()


def _worker_main(conn: Connection, parent_pid: int | None) -> None:  # pragma: no cover
    """Worker loop: receive ``(fn, task)``, send back ``(True, value)`` or ``(False, reason)``.

    Ctrl-C reaches only the parent (SIGINT is ignored here; the parent blocks it while it
    starts a worker, so none arrives before this point). ``None`` or a closed pipe ends
    the loop.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    _die_with_parent(parent_pid)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if msg is None:
            return
        fn, task = msg
        try:
            reply: tuple[bool, Any] = (True, fn(task))
        except Exception as exc:
            reply = (False, _reason(exc))
        try:
            conn.send(reply)  # pickled whole before anything is written
        except (EOFError, OSError):
            return
        except Exception as exc:  # an unpicklable result
            conn.send((False, f"result cannot be sent back: {_reason(exc)}"))


def _death(proc: BaseProcess, when: str) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            how = f"killed by {signal.Signals(-code).name}"
        except ValueError:
            how = f"killed by signal {-code}"
    else:
        how = f"exit code {code}"
    return f"worker process died ({how}) {when}"


@dataclass(eq=False)
class _Worker:
    proc: BaseProcess
    conn: Connection
    task: Any = None
    busy: bool = False


class LocalExecutor:
    """A pool of ``workers`` local processes (default ``os.cpu_count()``).

    Each worker runs one task at a time over its own pipe; the parent waits on the pipes
    and the process sentinels only (no helper threads), so Ctrl-C and :meth:`close` end
    the pool within :data:`STOP_TIMEOUT_S` seconds or so, and workers die with their parent
    (see :func:`_die_with_parent`), even when it is killed with SIGKILL.

    If a worker process dies (e.g. a segfault in compiled code), the task it was running
    is returned as an error ("worker process died (...)"), a new worker takes its place,
    and the remaining tasks go on.

    Parameters
    ----------
    workers : number of processes; 1 runs the tasks in this process.
    mp_context : a :mod:`multiprocessing` context or start method name (default: the
        platform's default).
    """

    def __init__(self, workers: int | None = None, mp_context: Any = None) -> None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise ExecutorError(f"--workers {n}: expected a positive number of processes")
        self.workers = n
        if mp_context is None or isinstance(mp_context, str):
            mp_context = multiprocessing.get_context(mp_context)
        self._ctx = mp_context
        self._live: list[_Worker] = []

    def _start(self) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        direct = (
            self._ctx.get_start_method() in ("fork", "spawn")
            and threading.current_thread() is threading.main_thread()
        )
        proc = self._ctx.Process(
            target=_worker_main, args=(child, os.getpid() if direct else None),
            name="scararepro-worker", daemon=True,
        )  # fmt: skip
        # block SIGINT while starting: the worker starts with it blocked and ignores it
        # before unblocking; here a Ctrl-C is delivered right after the start
        block = hasattr(signal, "pthread_sigmask")
        if block:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            proc.start()
        finally:
            if block:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
            child.close()  # so the parent sees EOF when the worker dies
        w = _Worker(proc, parent)
        self._live.append(w)
        return w

    def _retire(self, w: _Worker) -> None:
        if w in self._live:
            self._live.remove(w)
        w.proc.join(timeout=STOP_TIMEOUT_S)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join(timeout=STOP_TIMEOUT_S)
        w.conn.close()

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]:
        """Run ``fn(task)`` for every task on the worker processes.

        Parameters
        ----------
        fn : a picklable (module-level) function.
        tasks : picklable payloads.

        Yields
        ------
        Done
            One per task, in the order they finish.
        """
        tasks = list(tasks)
        if self.workers == 1 or len(tasks) <= 1:
            yield from SerialExecutor().run(fn, tasks)
            return
        pending = deque(tasks)
        finished = False
        try:
            for _ in range(min(self.workers, len(tasks))):
                self._start()
            while True:
                for w in list(self._live):  # every idle worker gets the next task
                    if pending and not w.busy:
                        yield from self._assign(w, fn, pending)
                busy = [w for w in self._live if w.busy]
                if not busy:
                    if pending:  # a worker died idle and was replaced
                        continue
                    break
                ready = set(mp_wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
                for w in busy:
                    if w.conn not in ready and w.proc.sentinel not in ready:
                        continue
                    try:
                        ok, value = w.conn.recv() if w.conn.poll() else (None, None)
                    except (EOFError, OSError):  # died, possibly in the middle of a reply
                        ok = None
                    task, w.task, w.busy = w.task, None, False
                    if ok is None:
                        self._retire(w)
                        yield Done(task, error=_death(w.proc, "while this task was in flight"))
                        if pending:
                            self._start()
                        continue
                    # the next task goes out before the caller handles this result
                    yield from self._assign(w, fn, pending)
                    yield Done(task, value) if ok else Done(task, error=value)
            finished = True
        finally:
            self.close(cancel=not finished)

    def _assign(self, w: _Worker, fn: Callable[[Any], Any], pending: deque) -> list[Done]:
        """Send the next pending task to idle ``w``; if ``w`` died idle, that task's error."""
        if not pending or w.busy:
            return []
        task = pending.popleft()
        try:
            w.conn.send((fn, task))
        except (EOFError, OSError):
            self._retire(w)
            if pending:
                self._start()
            return [Done(task, error=_death(w.proc, "before it could take this task"))]
        w.task, w.busy = task, True
        return []

    def close(self, cancel: bool = False) -> None:
        """Stop every worker this executor started; return within a few seconds.

        Parameters
        ----------
        cancel : terminate the workers at once (tasks in flight are lost); else ask idle
            workers to exit and wait :data:`STOP_TIMEOUT_S` s before killing them.
        """
        live, self._live = self._live, []
        for w in live:
            if cancel or w.busy:
                w.proc.terminate()
            else:
                try:
                    w.conn.send(None)
                except (EOFError, OSError):
                    pass
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for w in live:
            w.proc.join(timeout=max(0.0, deadline - time.monotonic()))
        for w in live:
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(timeout=STOP_TIMEOUT_S)
            w.conn.close()


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:
        raise ExecutorError(
            "--executor dask needs the optional extra: pip install 'scararepro[distributed]' "
            f"({exc})"
        ) from None
    return distributed


def silence_library_logs() -> dict[str, int]:
    """Raise the level of distributed's loggers above CRITICAL; returns the old levels.

    Every logger under :data:`_LIBRARY_LOGGERS` that exists gets the level (its children
    created later inherit it), so neither its records nor its children's reach a handler.
    It stays so for the rest of the process: a lost cluster's leftovers are reported when
    they are collected, long after the executor is closed ("Task exception was never
    retrieved" from asyncio). :func:`restore_levels` undoes it (tests).
    """
    import logging

    old: dict[str, int] = {}
    names = list(logging.root.manager.loggerDict)
    for name in (*_LIBRARY_LOGGERS, *names):
        if name in old or not any(name == p or name.startswith(p + ".") for p in _LIBRARY_LOGGERS):
            continue
        logger = logging.getLogger(name)
        old[name] = logger.level
        logger.setLevel(logging.CRITICAL + 1)
    return old


def restore_levels(old: dict[str, int]) -> None:
    """Give the loggers named in ``old`` their level back (see :func:`silence_library_logs`)."""
    import logging

    for name, level in old.items():
        logging.getLogger(name).setLevel(level)


class DaskExecutor:
    """Tasks on a Dask distributed cluster at ``address`` (or a private LocalCluster).

    Every wait on the cluster is bounded by ``timeout`` seconds; past it
    :class:`ClusterLost` is raised (one line naming the address):

    * the scheduler cannot be reached at start (``Client(address, timeout=timeout)``);
    * the connection to the scheduler is lost during the sweep (at once: distributed cancels
      every task of a client that lost its scheduler) or the scheduler does not answer a
      check for ``timeout`` s;
    * the scheduler has had no worker for ``timeout`` s, none ever or every one lost (its
      tasks would wait forever).

    Parameters
    ----------
    address : ``tcp://HOST:PORT`` of a running scheduler; ``None`` starts a private
        ``LocalCluster`` of ``workers`` processes.
    workers : processes of the private cluster (default ``os.cpu_count()``).
    timeout : seconds of each bounded wait above (default :data:`DASK_TIMEOUT_S`).
    library_logs : let distributed's own log lines through (``-v``); by default they are
        silenced from here on (:func:`silence_library_logs`), and so are a private
        cluster's workers'.
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        *,
        timeout: float = DASK_TIMEOUT_S,
        library_logs: bool = False,
    ) -> None:
        if not timeout > 0:
            raise ExecutorError(f"--dask-timeout {timeout}: expected a positive number of seconds")
        distributed = _import_distributed()
        self.timeout = float(timeout)
        if not library_logs:
            silence_library_logs()
        self._cluster = None
        self._client = None
        self._futures: list = []
        self._health: dict[str, Any] = {}
        self._refetch: dict[Any, int] = {}
        try:
            if address is None:
                import logging

                # no dashboard, and its HTTP server on a free port: with the default
                # (8787) a second cluster on the machine warned "Port 8787 is already in use"
                self._cluster = distributed.LocalCluster(
                    n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                    processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                    scheduler_kwargs={"dashboard": False},
                    silence_logs=logging.WARNING if library_logs else logging.CRITICAL + 1,
                )  # fmt: skip
                self.address = str(self._cluster.scheduler_address)
                self._client = distributed.Client(self._cluster, timeout=self.timeout)
            else:
                self.address = address
                self._client = distributed.Client(address, timeout=self.timeout)
        except ValueError as exc:  # a malformed address: bad input
            self.close()
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise ExecutorError(
                f"--address {address}: not a Dask scheduler address ({msg})"
            ) from None
        except (OSError, TimeoutError) as exc:
            self.close()
            msg = " ".join(str(exc).split()) or type(exc).__name__
            if address is None:
                raise ClusterLost(f"cannot start a local Dask cluster ({msg})") from None
            why = "" if msg.startswith("Timed out trying to connect") else f": {msg}"
            raise ClusterLost(
                f"cannot reach the Dask scheduler at {address} within {self.timeout:g} s "
                f"(--dask-timeout){why}"
            ) from None
        self._start_workers = len(self._client.scheduler_info().get("workers", {}))
        self.workers = self._start_workers or 1

    # ----------------------------------------------------------------- running
    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Done]:
        """Run ``fn(task)`` for every task on the cluster; yield each as it finishes.

        Raises
        ------
        ClusterLost
            The scheduler was lost or silent, or had no worker, for ``timeout`` s (see the
            class); the tasks not yielded yet are not run.
        """
        distributed = _import_distributed()
        tasks = list(tasks)
        if not tasks:
            return
        assert self._client is not None
        self._futures = self._client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(self._futures)}
        pending = distributed.as_completed(self._futures)
        now = time.monotonic()
        self._health = {
            "answer": now, "worker": now, "check": now, "seen_worker": self._start_workers > 0,
        }  # fmt: skip
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            for fut in batch:
                done = self._done(fut, tasks[index[fut.key]])
                if done is None:  # its result was lost with a worker: it is run again
                    pending.add(fut)
                    continue
                h = self._health  # a result: the scheduler and a worker were there
                h["answer"] = h["worker"] = time.monotonic()
                h["seen_worker"] = True
                yield done
            self._check()
            if not batch:
                time.sleep(DASK_POLL_S)

    def _lost(self) -> ClusterLost:
        return ClusterLost(f"lost the Dask scheduler at {self.address}")

    def _done(self, fut: Any, task: Any) -> Done | None:
        """The :class:`Done` of finished future ``fut``, or ``None`` to wait for it again.

        ``None`` when its result cannot be fetched (within ``timeout``, or the connection
        broke): the worker that held it died and distributed runs the task again. After
        :data:`DASK_REFETCH` such tries it is an error of that task. :class:`ClusterLost`
        if the scheduler is gone (distributed cancels every future of a client that lost
        it).
        """
        from asyncio import CancelledError

        assert self._client is not None
        try:
            return Done(task, fut.result(timeout=self.timeout))
        except CancelledError as exc:
            if self._client.status != "running" or "connection-lost" in str(exc):
                raise self._lost() from None
            return Done(task, error=_reason(exc))
        except (TimeoutError, OSError) as exc:  # OSError: CommClosedError, ...
            if self._client.status != "running":
                raise self._lost() from None
            tries = self._refetch[fut.key] = self._refetch.get(fut.key, 0) + 1
            if tries <= DASK_REFETCH:
                return None
            return Done(task, error=f"result not received ({_reason(exc)})")
        except Exception as exc:  # KilledWorker (a task that kills workers), ...
            if self._client.status != "running":
                raise self._lost() from None
            return Done(task, error=_reason(exc))

    def _check(self) -> None:
        """At most every :data:`DASK_CHECK_S` s: is the scheduler there, answering, with a
        worker? Raises :class:`ClusterLost` when not, for ``timeout`` s."""
        h = self._health
        now = time.monotonic()
        if now - h["check"] < DASK_CHECK_S:
            return
        h["check"] = now
        client = self._client
        assert client is not None
        if client.status != "running":
            raise self._lost()
        try:  # one call, bounded: a hung scheduler does not hang the sweep
            info = client.sync(
                client.scheduler.identity, n_workers=0,
                callback_timeout=min(self.timeout, DASK_CLOSE_TIMEOUT_S),
            )  # fmt: skip
        except Exception:  # OSError, TimeoutError, CommClosedError, ...
            if client.status != "running":
                raise self._lost() from None
            if time.monotonic() - h["answer"] >= self.timeout:
                raise ClusterLost(
                    f"the Dask scheduler at {self.address} did not answer for "
                    f"{self.timeout:g} s (--dask-timeout)"
                ) from None
            return
        now = h["answer"] = time.monotonic()
        if int(info.get("n_workers", len(info.get("workers", {})))) > 0:
            h["worker"], h["seen_worker"] = now, True
        elif now - h["worker"] >= self.timeout:
            if h["seen_worker"]:
                what = f"lost every Dask worker of the scheduler at {self.address}"
            else:
                what = f"the Dask scheduler at {self.address} has no worker"
            raise ClusterLost(f"{what} (none for {self.timeout:g} s, --dask-timeout)")

    def close(self, cancel: bool = False) -> None:
        """Cancel (optionally) what is left, close the client and a private cluster.

        Every step is bounded (:data:`DASK_CLOSE_TIMEOUT_S` each), so Ctrl-C ends a Dask
        sweep within seconds even when the scheduler does not answer; a client that lost
        its scheduler is closed without asking it anything.

        Parameters
        ----------
        cancel : cancel the tasks not finished yet (else they are only released).
        """
        futures, self._futures = self._futures, []
        client, self._client = self._client, None
        if client is not None:
            lost = client.status != "running"
            if cancel and futures and not lost:
                # Client.cancel waits for the scheduler without a timeout: in a thread
                t = threading.Thread(
                    target=client.cancel, args=(futures,), kwargs={"force": True},
                    name="scararepro-dask-cancel", daemon=True,
                )  # fmt: skip
                t.start()
                t.join(DASK_CLOSE_TIMEOUT_S)
            del futures
            try:
                client.close(timeout=1.0 if lost else DASK_CLOSE_TIMEOUT_S)
            except Exception:  # a timeout or a lost scheduler: nothing more to do here
                pass
        if self._cluster is not None:
            cluster, self._cluster = self._cluster, None
            try:
                cluster.close(timeout=DASK_CLOSE_TIMEOUT_S)
            except Exception:
                pass


def make_executor(
    kind: str,
    *,
    workers: int | None = None,
    address: str | None = None,
    timeout: float | None = None,
    library_logs: bool = False,
):
    """``local`` (processes, or in-process when ``workers == 1``) or ``dask``.

    ``timeout`` and ``library_logs`` are the Dask executor's (see :class:`DaskExecutor`;
    ``timeout`` ``None`` is :data:`DASK_TIMEOUT_S`). Raises :class:`ExecutorError` for bad
    options and :class:`ClusterLost` for a Dask scheduler that cannot be reached.
    """
    if kind == "local":
        if address is not None:
            raise ExecutorError("--address is only used with --executor dask")
        if timeout is not None:
            raise ExecutorError("--dask-timeout is only used with --executor dask")
        return LocalExecutor(workers)
    if kind == "dask":
        return DaskExecutor(
            address, workers, timeout=DASK_TIMEOUT_S if timeout is None else timeout,
            library_logs=library_logs,
        )  # fmt: skip
    raise ExecutorError(f"--executor {kind!r}: expected local or dask")
