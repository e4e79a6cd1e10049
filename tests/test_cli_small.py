"""Small things a careful reader of the CLI notices (issue 25, item 7): units on every
figure ("n/a" for one not stored), no ``<bool>`` metavar, each command's own --set."""

from __future__ import annotations

import re

import pytest
from conftest import REPO

EXP2 = REPO / "scararepro" / "data" / "configs" / "paper" / "exp2-saturations.yaml"
COMMANDS = ("run", "report", "compare", "export", "observe", "sweep", "init", "reproduce")


def _help(cli, *cmd):
    res = cli(*cmd, "-h")
    assert res.exit_code == 0, res.stderr
    return res.stdout


@pytest.mark.parametrize("cmd", [(), *((c,) for c in COMMANDS)])
def test_no_help_shows_a_bool_metavar(cli, cmd):
    out = _help(cli, *cmd)
    assert "<bool>" not in out
    assert "--help" in out or "-h" in out


def test_each_command_has_its_own_set_help(cli):
    def text(cmd):
        return " ".join(_help(cli, cmd).replace("│", " ").split())

    run, sweep, observe = text("run"), text("sweep"), text("observe")
    assert "it wins over the file's defaults and trials." in run
    assert "sweep varies" not in run and "spec" not in run
    assert "the spec's defaults; a key the sweep varies is refused" in sweep
    assert "to the config of --config or of --run's manifest" in observe
    assert "sweep varies" not in observe


def test_every_figure_of_a_run_has_its_unit(cli, tmp_path):
    res = cli("run", EXP2, "--set", "timing.T=1.5", "-t", "sat", "--out", tmp_path)
    assert res.exit_code == 0, res.stderr
    (line,) = [x for x in res.stdout.splitlines() if x.startswith("sat:")]
    assert re.search(r"IAE [0-9.]+ deg·s, ITAE [0-9.]+ deg·s², max\|e1\| [0-9.]+ deg, "
                     r"max\|e2\| [0-9.]+ deg, chatter u1 [0-9.e+-]+ %$", line), line  # fmt: skip


def test_a_figure_not_stored_is_na():
    from scararepro.cli.console import _num

    assert _num(None, 3, "%") == "n/a" and _num(float("nan"), 3, "deg") == "n/a"
    assert _num(2.8647, 3, "deg") == "2.86 deg"


def test_an_empty_chatter_window_is_na_in_the_cli_and_the_report(cli, tmp_path):
    """T = chatter_skip (1 s): the window holds only the last sample. The CLI line says n/a
    (it said 1.56e-13 %), metrics.json stores null, the report's metrics table n/a."""
    import json

    from scararepro.report.build import build_report

    res = cli("run", EXP2, "--set", "timing.T=1.0", "-t", "sat", "--tag", "short",
              "--out", tmp_path / "runs")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    (line,) = [x for x in res.stdout.splitlines() if x.startswith("sat:")]
    assert line.endswith("chatter u1 n/a"), line
    m = json.loads((tmp_path / "runs/exp2-saturations@short/sat/metrics.json").read_text())
    assert m["chatter_pct_u1"] is None and m["IAE"] > 0
    page = build_report(tmp_path / "runs", tmp_path / "rep", pdf=False).read_text()
    row = re.search(r"<tr[^>]*>\s*<td>sat</td>.*?</tr>", page, flags=re.S)
    assert row and row.group(0).count(">n/a<") == 2, row  # chatter u1 and u2


def test_the_lock_file_stays_after_a_clean_exit_and_blocks_nothing(cli, tmp_path):
    """Issue 25.7, answered in docs/cli.md: .lock stays on purpose (unlinking it would break
    the exclusion), holds the last writer's pid, and no lock once that process is done."""
    import os
    import subprocess
    import sys

    from scararepro.results.storage import LOCK

    res = cli("run", EXP2, "--set", "timing.T=0.2", "-t", "sat", "--out", tmp_path, "-q")
    assert res.exit_code == 0, res.stderr
    lock = tmp_path / "exp2-saturations" / LOCK
    assert lock.read_text() == f"{os.getpid()}\n"  # the in-process writer's pid
    # another process takes the exclusive lock at once: nothing holds it
    code = ("import sys; from pathlib import Path; from scararepro.results.storage import "
            "results_lock\nwith results_lock(Path(sys.argv[1])): print('locked')")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code, str(lock.parent)], capture_output=True,
                         text=True, timeout=60, check=False)  # fmt: skip
    assert out.returncode == 0 and out.stdout == "locked\n", out.stderr
    doc = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    assert "The file itself stays after a clean exit, on purpose" in doc
