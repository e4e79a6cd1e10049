"""Signals (issue 11): no orphan workers, no hang on Ctrl-C, no traceback at start-up.

Most tests run ``python -m scararepro sweep`` in a subprocess and signal it. They are
timing dependent by nature, so each asserts a generous bound; the repeated versions are
slow and run only with ``SCARAREPRO_SLOW_TESTS=1``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from test_sweep import write_spec

from scararepro.sweeps.executors import STOP_TIMEOUT_S, LocalExecutor

psutil = pytest.importorskip("psutil")
pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
slow = pytest.mark.skipif(
    not os.environ.get("SCARAREPRO_SLOW_TESTS"), reason="slow: set SCARAREPRO_SLOW_TESTS=1"
)

REPO = Path(__file__).resolve().parents[1]
#: 40 trials of 2 s on the reference loop: ~7 s on 2 workers, longer than any signal delay
SPEC = {"grid": {"saturation.kind": ["tanh", "sat"]}, "replicates": 20}
DEFAULTS = {"timing": {"T": 2.0, "Ts": 0.001}, "plant": {"noise": {"q_std": 1e-4}}}
EXIT_BOUND_S = 10.0  # Ctrl-C ends a sweep within this (a few seconds; generous when loaded)
GONE_BOUND_S = 5.0  # workers are gone this long after their parent was killed


def _default_sigint() -> None:  # pragma: no cover - runs in the child before exec
    # a background job may have SIGINT ignored, which the child would inherit
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_sweep(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, Path]:
    """``python -m scararepro sweep`` on a tiny spec; stdout/stderr go to files."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    spec = write_spec(tmp_path / "s.yaml", SPEC, defaults=DEFAULTS)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "scararepro", "sweep", str(spec), "--out", str(tmp_path / "r")]
    cmd += ["--engine", "reference", "--no-progress", *args]
    out = (tmp_path / "stdout").open("wb")
    err = (tmp_path / "stderr").open("wb")
    # files, not pipes: an orphan worker holding a pipe would block the reader forever
    p = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, preexec_fn=_default_sigint)
    out.close()
    err.close()
    return p, tmp_path / "stderr"


def wait_workers(p: subprocess.Popen, n: int, timeout: float = 60.0) -> list:
    """The ``n`` child processes of ``p`` once they exist (the sweep is running)."""
    parent = psutil.Process(p.pid)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kids = parent.children(recursive=True)
        if len(kids) >= n:
            return kids
        if p.poll() is not None:
            break
        time.sleep(0.05)
    p.kill()
    pytest.fail(f"the sweep did not start {n} workers within {timeout} s (exit {p.poll()})")


def alive(procs: list) -> list:
    """Those of ``procs`` still running (a zombie nobody reaped has ended)."""
    out = []
    for q in procs:
        try:
            if q.is_running() and q.status() != psutil.STATUS_ZOMBIE:
                out.append(q)
        except psutil.NoSuchProcess:
            pass
    return out


def wait_gone(procs: list, timeout: float) -> list:
    deadline = time.monotonic() + timeout
    while alive(procs) and time.monotonic() < deadline:
        time.sleep(0.05)
    return alive(procs)


def kill_all(procs: list) -> None:
    for q in alive(procs):
        q.kill()


def test_sigkill_of_a_sweep_leaves_no_worker(tmp_path):
    p, _ = start_sweep(tmp_path, "--workers", "2")
    workers = wait_workers(p, 2)
    time.sleep(0.5)  # in the middle of trials
    p.kill()
    p.wait(timeout=10)
    t0 = time.monotonic()
    left = wait_gone(workers, GONE_BOUND_S)
    kill_all(left)
    assert not left, f"{len(left)} workers outlived their SIGKILLed parent"
    assert time.monotonic() - t0 < GONE_BOUND_S


def interrupt_sweep(tmp_path: Path, delay: float) -> float:
    """SIGINT a running sweep ``delay`` s after its workers exist; check it ends well.

    Returns
    -------
    float
        Seconds from the signal to the exit.
    """
    p, stderr = start_sweep(tmp_path, "--workers", "2")
    workers = wait_workers(p, 2)
    time.sleep(delay)
    workers = list({q.pid: q for q in [*workers, *alive(workers)]}.values())
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        code = p.wait(timeout=EXIT_BOUND_S)
    except subprocess.TimeoutExpired:
        p.kill()
        kill_all(workers)
        pytest.fail(f"Ctrl-C {delay:.2f} s into the sweep: no exit within {EXIT_BOUND_S} s")
    took = time.monotonic() - t0
    err = stderr.read_text()
    left = wait_gone(workers, GONE_BOUND_S)
    kill_all(left)
    assert code == 130, (delay, code, err)
    assert "Traceback" not in err and "interrupted" in err, err
    assert not left, f"{len(left)} workers left after Ctrl-C"
    (path,) = (tmp_path / "r").glob("*/sweep.parquet")
    table = pd.read_parquet(path)  # readable, with what finished
    assert len(table) < 40 and set(table["status"]) <= {"ok"}
    return took


def test_ctrl_c_ends_a_sweep_within_a_bound(tmp_path):
    rng = random.Random(11)
    for i in range(3):
        interrupt_sweep(tmp_path / str(i), rng.uniform(0.0, 2.0))


@slow
def test_ctrl_c_ends_a_sweep_within_a_bound_repeated(tmp_path):
    rng = random.Random(12)
    took = [interrupt_sweep(tmp_path / str(i), rng.uniform(0.0, 2.0)) for i in range(10)]
    print(f"Ctrl-C to exit: max {max(took):.2f} s, median {sorted(took)[5]:.2f} s")
    assert max(took) < EXIT_BOUND_S


def cpu_seconds(pid: int) -> float:
    stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(stat[11]) + int(stat[12])) / os.sysconf("SC_CLK_TCK")


def interrupt_start(tmp_path: Path, cpu: float) -> None:
    """SIGINT the CLI once it has used ``cpu`` s of CPU (i.e. is importing), not before.

    CPU time, not wall time, so a loaded machine does not move the signal into the
    interpreter's own start-up (``site``), which no package code can cover.
    """
    p, stderr = start_sweep(tmp_path, "--workers", "2")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            if cpu_seconds(p.pid) >= cpu:
                break
        except (OSError, ValueError):
            break
        time.sleep(0.002)
    p.send_signal(signal.SIGINT)
    try:
        code = p.wait(timeout=EXIT_BOUND_S)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"Ctrl-C at {cpu:.2f} s CPU: no exit within {EXIT_BOUND_S} s")
    err = stderr.read_text()
    assert code == 130, (cpu, code, err)
    assert "Traceback" not in err and err.count("\n") == 1 and "interrupted" in err, err


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc")
def test_ctrl_c_at_start_up_is_one_line(tmp_path):
    rng = random.Random(13)
    for i in range(4):
        interrupt_start(tmp_path / str(i), rng.uniform(0.06, 0.4))


@slow
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc")
def test_ctrl_c_at_start_up_is_one_line_repeated(tmp_path):
    rng = random.Random(14)
    for i in range(20):
        interrupt_start(tmp_path / str(i), rng.uniform(0.06, 0.6))


# --- in-process: the executor's own bounds


def _sleep(s: float) -> float:
    time.sleep(s)
    return s


def new_children(before: set[int]) -> list:
    """Child processes of this one not in ``before`` (others: a resource tracker, ...)."""
    return [q for q in alive(psutil.Process().children()) if q.pid not in before]


def child_pids() -> set[int]:
    return {q.pid for q in psutil.Process().children()}


def test_cancel_returns_at_once_and_stops_every_worker():
    before = child_pids()
    ex = LocalExecutor(2)
    run = ex.run(_sleep, [0.01, 60.0, 60.0, 60.0])
    first = next(run)  # the short task; two long ones are now running
    assert first.value == 0.01
    workers = new_children(before)
    assert len(workers) == 2
    t0 = time.monotonic()
    ex.close(cancel=True)  # what run_sweep does on Ctrl-C
    assert time.monotonic() - t0 < 2 * STOP_TIMEOUT_S + 1
    assert not wait_gone(workers, 1.0)
    run.close()  # the suspended generator then finishes quietly
    assert new_children(before) == []


def test_interrupt_inside_run_stops_the_workers():
    before = child_pids()
    ex = LocalExecutor(2)
    run = ex.run(_sleep, [60.0, 60.0, 60.0])

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 1.0)  # arrives while run() waits on its workers
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            next(run)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert time.monotonic() - t0 < 1.0 + 2 * STOP_TIMEOUT_S + 1
    assert new_children(before) == []


def test_workers_ignore_sigint():
    before = child_pids()
    ex = LocalExecutor(2)

    def ctrl_c_to_workers(signum, frame):  # a terminal's Ctrl-C reaches the whole group
        for q in new_children(before):
            q.send_signal(signal.SIGINT)

    old = signal.signal(signal.SIGALRM, ctrl_c_to_workers)
    signal.setitimer(signal.ITIMER_REAL, 0.5)
    try:
        done = list(ex.run(_sleep, [1.5, 1.5]))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert [d.error for d in done] == [None, None]


CANCEL_BIG = """
import sys, time
from scararepro.sweeps.executors import LocalExecutor

def big(i):
    return b"x" * (8 << 20)  # larger than a pipe buffer: a reply is in flight at any time

if __name__ == "__main__":
    ex = LocalExecutor(2)
    t0 = time.monotonic()
    for done in ex.run(big, range(1000)):
        if time.monotonic() - t0 > float(sys.argv[1]):
            break
    ex.close(cancel=True)
"""


def test_cancel_with_replies_in_flight_exits(tmp_path):
    # concurrent.futures hung here every time (manager thread in recv of a cut reply)
    script = tmp_path / "cancel_big.py"
    script.write_text(CANCEL_BIG, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    for delay in (0.3, 0.7):
        p = subprocess.Popen([sys.executable, str(script), str(delay)], env=env)
        try:
            assert p.wait(timeout=EXIT_BOUND_S) == 0
        except subprocess.TimeoutExpired:
            kids = psutil.Process(p.pid).children(recursive=True)
            p.kill()
            kill_all(kids)
            pytest.fail(f"cancel {delay} s in: no exit within {EXIT_BOUND_S} s")
