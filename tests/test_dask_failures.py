"""A Dask cluster that fails under a sweep, on real processes (issue 26).

Four scenarios, each a real ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1
(ports chosen by the OS) and ``python -m scararepro sweep --executor dask`` in a
subprocess: the scheduler killed mid-sweep, every worker killed mid-sweep, a scheduler
with no worker, and no scheduler at all. Each test checks what the user saw: one line
naming the address, what happened and how many trials are stored, exit code 3, no
traceback, within the bounded wait (``--dask-timeout``); then a rerun on the local
executor completes the sweep, resuming from the stored trials, to the table of a local run,
cell for cell.

The scenarios run at the same time (one module fixture; a Python process starts in ~2 s of
CPU, ~15 s of wall time on a 2-core machine shared by many jobs, so one after the other
they would take a minute more). Every process gets its own session and is killed with its
group when the module ends, whatever happened; a scenario still running after
:data:`HANG_S` is a hang and fails its test. The stand-in tests of the same logic (no
processes, no waiting) are in tests/test_executors.py.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest
from test_sweep import write_spec

from scararepro.cli.console import EXIT_CLUSTER
from scararepro.sweeps.executors import DASK_CHECK_S, SerialExecutor
from scararepro.sweeps.run import SWEEP_TABLE, run_sweep
from scararepro.sweeps.spec import load_sweep

pytest.importorskip("distributed")
pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups")

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable
#: 8 trials of 0.3 s on the reference loop (~0.1 s of CPU each), series stored (a folder
#: appears per trial); the cluster is broken once the first folder is there, most of the
#: trials still to run (~0.3 s of work left on 2 workers of an idle machine, 6x the
#: 50 ms it takes to notice the folder and kill)
SPEC = {"grid": {"saturation.kind": ["tanh", "sat"]}, "replicates": 4, "store_series": True}
DEFAULTS = {"timing": {"T": 0.3, "Ts": 0.001}, "plant": {"noise": {"q_std": 1e-4}}}
N_TRIALS = 8
NAME = "tiny-sweep"
#: --dask-timeout of these sweeps [s]: 2 s was too short for a scheduler on a 2-core machine
#: at load 7-10 (it missed its answer before the test broke anything)
TIMEOUT_S = 5.0
#: [s] a Python process's start (imports) and exit on a loaded 2-core machine (~15 s measured
#: at load 15 on 2 cores, ~2 s idle); the bounds below are the documented wait plus this
SLACK_S = 30.0
#: [s] a sweep or a cluster process still waiting after this is a hang: the test fails
HANG_S = 120.0
RESUME = "run the same command again to resume"


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO)}


class Procs:
    """Processes started in their own session, killed with their group by :meth:`close`."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.procs: list[subprocess.Popen] = []
        folder.mkdir(parents=True, exist_ok=True)

    def popen(self, cmd: list[str], log: str) -> subprocess.Popen:
        with (self.folder / log).open("wb") as f:  # files, not pipes: nothing blocks
            p = subprocess.Popen(
                cmd, stdout=f, stderr=subprocess.STDOUT, env=_env(), start_new_session=True,
                cwd=self.folder,
            )  # fmt: skip
        self.procs.append(p)
        return p

    @staticmethod
    def kill(p: subprocess.Popen) -> None:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(timeout=HANG_S)

    def close(self) -> None:
        for p in self.procs:
            self.kill(p)


class Cluster(Procs):
    """A scheduler and ``workers`` workers (no nanny: a killed worker stays dead)."""

    def __init__(self, folder: Path, workers: int) -> None:
        super().__init__(folder)
        self.file = folder / "scheduler.json"
        self.scheduler = self.popen(
            [PY, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(self.file),
             # an orphan (pytest itself killed) ends by itself, its workers with it
             "--idle-timeout", f"{2 * HANG_S:g}s"], "scheduler.log",
        )  # fmt: skip
        self.workers = [
            self.popen(
                [
                    PY,
                    "-m",
                    "dask",
                    "worker",
                    "--scheduler-file",
                    str(self.file),
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--local-directory",
                    str(folder / f"w{i}"),
                ],
                f"worker{i}.log",
            )  # fmt: skip
            for i in range(workers)
        ]

    def address(self) -> str | None:
        """The scheduler's address once every worker is registered with it, else ``None``."""
        for p in self.procs:
            if p.poll() is not None:
                logs = {f.name: f.read_text()[-2000:] for f in self.folder.glob("*.log")}
                pytest.fail(f"a Dask process ended while the cluster started: {logs}")
        try:
            address = json.loads(self.file.read_text())["address"]
        except (OSError, ValueError, KeyError):  # not written yet, or half written
            return None
        for i in range(len(self.workers)):
            if "Registered to:" not in (self.folder / f"worker{i}.log").read_text():
                return None
        return address


@dataclass
class Scenario:
    """One sweep on one cluster, broken as ``breaks`` says; what the user saw at the end."""

    folder: Path
    breaks: str  # "scheduler" | "workers" (killed once a trial is stored) | "" (as it is)
    cluster: Cluster | None  # None: a free port that nobody listens on
    spec: Path
    address: str | None = None
    sweep: subprocess.Popen | None = None
    broken_at: float | None = None  # when it was broken (or started, if nothing is broken)
    ended_at: float | None = None
    code: int | None = None
    out: str = ""

    @property
    def took(self) -> float:
        """Seconds from the failure to the sweep's exit."""
        assert self.broken_at is not None and self.ended_at is not None
        return self.ended_at - self.broken_at

    def start_sweep(self, procs: Procs) -> None:
        cmd = [PY, "-m", "scararepro", "sweep", str(self.spec), "--out",
               str(self.folder / "runs"), "--executor", "dask", "--address", str(self.address),
               "--dask-timeout", str(TIMEOUT_S), "--engine", "reference",
               "--no-progress"]  # fmt: skip
        self.sweep = procs.popen(cmd, f"sweep-{self.folder.name}.log")
        if not self.breaks:
            self.broken_at = time.monotonic()

    def step(self, procs: Procs) -> bool:
        """Advance by one look; ``True`` once the sweep has ended."""
        if self.sweep is None:
            assert self.cluster is not None
            self.address = self.cluster.address()
            if self.address is not None:
                self.start_sweep(procs)
            return False
        if self.broken_at is None and any((self.folder / "runs" / NAME).glob("*/metrics.json")):
            assert self.cluster is not None  # a trial is stored, the others still to run
            for p in (
                [self.cluster.scheduler] if self.breaks == "scheduler" else self.cluster.workers
            ):
                self.cluster.kill(p)
            self.broken_at = time.monotonic()
        if self.sweep.poll() is None:
            return False
        self.ended_at, self.code = time.monotonic(), self.sweep.returncode
        self.out = (procs.folder / f"sweep-{self.folder.name}.log").read_text()
        return True


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory):
    """Run the four scenarios at once (a thread watches and breaks them) while the local
    run that is every rerun's oracle runs here; ``(scenarios by name, its table)``. Every
    process is killed at the end of the module."""
    d = tmp_path_factory.mktemp("dask")
    procs = Procs(d / "sweeps")
    made: dict[str, Scenario] = {}
    failed: list[BaseException] = []

    def watch() -> None:
        try:
            running = set(made)
            deadline = time.monotonic() + 2 * HANG_S  # the start of a cluster, then a sweep
            while running and time.monotonic() < deadline:
                running = {n for n in running if not made[n].step(procs)}
                time.sleep(0.05)
        except BaseException as exc:  # pytest.fail of a cluster that did not start, ...
            failed.append(exc)

    try:
        for name, workers, breaks in (
            ("scheduler killed", 1, "scheduler"), ("workers killed", 2, "workers"),
            ("no workers", 0, ""), ("unreachable", None, ""),
        ):  # fmt: skip
            folder = d / name.replace(" ", "-")
            folder.mkdir()
            spec = write_spec(folder / "s.yaml", SPEC, defaults=DEFAULTS)
            cluster = None if workers is None else Cluster(folder / "cluster", workers)
            made[name] = sc = Scenario(folder, breaks, cluster, spec)
            if cluster is None:
                with socket.socket() as s:
                    s.bind(("127.0.0.1", 0))
                    sc.address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
                sc.start_sweep(procs)
        watcher = threading.Thread(target=watch, name="dask-scenarios", daemon=True)
        watcher.start()
        sw = load_sweep(write_spec(d / "local.yaml", SPEC, defaults=DEFAULTS))
        run_sweep(sw, d / "local", executor=SerialExecutor(), engine="reference")
        table = pd.read_parquet(d / "local" / NAME / SWEEP_TABLE)
        watcher.join(2 * HANG_S + 10)
        if failed:
            raise failed[0]
        yield made, table  # a scenario still running is a hang: its test fails on ended_at
    finally:
        procs.close()
        for sc in made.values():
            if sc.cluster is not None:
                sc.cluster.close()


def ended(sc: Scenario, what: str) -> int:
    """The one line and exit 3 of ``sc``; returns N of "N of 8 trials are stored"."""
    assert sc.sweep is not None, "the cluster did not start"
    assert sc.ended_at is not None, f"the sweep hung: {sc.out}"
    assert sc.broken_at is not None, f"the sweep ended before it was broken: {sc.out}"
    assert "Traceback" not in sc.out and "distributed." not in sc.out, sc.out
    assert sc.code == EXIT_CLUSTER == 3, sc.out
    m = re.fullmatch(
        rf"error: {re.escape(what)}; (\d) of {N_TRIALS} trials are stored; {RESUME}\n", sc.out
    )
    assert m, sc.out
    n = int(m.group(1))
    df = pd.read_parquet(sc.folder / "runs" / NAME / SWEEP_TABLE)
    assert n == len(df) and set(df["status"]) <= {"ok"}  # as the line says; no error rows
    return n


def rerun(cli, sc: Scenario, stored: int, local_table) -> None:
    """A local rerun skips the ``stored`` trials and ends with the local run's table."""
    r = cli("sweep", sc.spec, "--out", sc.folder / "runs", "--workers", "1", "--engine",
            "reference", "--no-progress")  # fmt: skip
    assert r.exit_code == 0, r.stderr
    if stored:
        assert f"{stored} of {N_TRIALS} trials already stored (skipped)" in r.stderr
    df = pd.read_parquet(sc.folder / "runs" / NAME / SWEEP_TABLE)
    pd.testing.assert_frame_equal(df, local_table, check_exact=True)


def test_scheduler_killed_mid_sweep(scenarios, cli):
    made, local_table = scenarios
    sc = made["scheduler killed"]
    n = ended(sc, f"lost the Dask scheduler at {sc.address}")
    assert 1 <= n < N_TRIALS
    assert sc.took < SLACK_S, sc.took  # noticed at once (distributed cancels the futures)
    rerun(cli, sc, n, local_table)


def test_every_worker_killed_mid_sweep(scenarios, cli):
    made, local_table = scenarios
    sc = made["workers killed"]
    n = ended(
        sc,
        f"lost every Dask worker of the scheduler at {sc.address} "
        f"(none for {TIMEOUT_S:g} s, --dask-timeout)",
    )  # fmt: skip
    assert 1 <= n < N_TRIALS
    # it waited for a worker to come back (the last seen a check, or less, before the kill)
    assert TIMEOUT_S - DASK_CHECK_S - 0.5 <= sc.took < TIMEOUT_S + DASK_CHECK_S + SLACK_S, sc.took
    rerun(cli, sc, n, local_table)


def test_scheduler_without_workers(scenarios, cli):
    made, local_table = scenarios
    sc = made["no workers"]
    n = ended(
        sc,
        f"the Dask scheduler at {sc.address} has no worker (none for {TIMEOUT_S:g} s, "
        "--dask-timeout)",
    )  # fmt: skip
    assert n == 0
    # timed from the sweep's start, its Python start-up included (23-25 s in all, measured at
    # load 16 on 2 cores with the four scenarios starting together): only "it ended by itself";
    # the wait itself is timed in test_executors (a stand-in, 0.2 s) and after a kill above
    assert TIMEOUT_S <= sc.took < HANG_S, sc.took
    rerun(cli, sc, 0, local_table)


def test_unreachable_scheduler(scenarios):
    sc = scenarios[0]["unreachable"]
    assert sc.ended_at is not None, f"the sweep hung: {sc.out}"
    assert sc.code == EXIT_CLUSTER and "Traceback" not in sc.out, sc.out
    assert sc.out == (
        f"error: cannot reach the Dask scheduler at {sc.address} within {TIMEOUT_S:g} s "
        "(--dask-timeout); nothing was run; run the same command again once it is up\n"
    )
    assert TIMEOUT_S <= sc.took < HANG_S, sc.took  # from the sweep's start, as above
    assert not (sc.folder / "runs" / NAME).exists()  # nothing written
