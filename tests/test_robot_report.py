"""The report for n joints (issue 23), as built and as a browser renders it: a 7-joint Panda
run (the shipped example, 0.3 s) and a small robots sweep (the saturations, the controllers,
4 conditions). Every per-joint section has 7 joints, not the SR-800's 2: the condition (47)
audit, the runs table, the joint-tracking panels, the sweep's chattering comparison."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from scararepro.report import build as report  # noqa: E402
from scararepro.results.storage import read_metrics  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "configs" / "examples" / "panda.yaml"
N = 7


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    from typer.testing import CliRunner

    from scararepro.cli.app import app

    tmp = tmp_path_factory.mktemp("robot-report")
    runs = tmp / "runs"
    cli = CliRunner()
    res = cli.invoke(app, ["run", str(PANDA), "--out", str(runs), "--quiet", "--set",
                           "timing.T=0.3", "--set", "plant.payload.change.time=0.15"])  # fmt: skip
    assert res.exit_code == 0, res.output
    spec = {
        "base": str(PANDA),
        "defaults": {"timing": {"T": 0.3}, "plant": {
            "noise": {"q_std": 1e-4, "dq_std": 1e-3},
            "payload": {"mass": 0.5, "change": {"time": 0.15, "mass": 1.0}}}},
        "sweep": {"name": "study-robots-mini", "variants": ["nonadaptive_smc", "grnn_smc"],
                  "grid": {"saturation.kind": ["sat", "sin_atan"],
                           "controller.gains.b2": [2.0, 5.0],
                           "plant.payload.change.mass": [1.0, 2.0]},
                  "replicates": 1, "unit": "condition"},
    }  # fmt: skip
    path = tmp / "mini.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False), encoding="utf-8")
    res = cli.invoke(app, ["sweep", str(path), "--out", str(runs)])
    assert res.exit_code == 0, res.output
    out = tmp / "reports"  # the name test_browser's probe page expects
    report.build_report(runs, out, pdf=False)
    return out


def _section(html: str, start: str, end: str) -> str:
    i = html.index(start)
    return html[i : html.index(end, i)]


def test_condition_47_has_a_row_per_joint(built):
    html = (built / "index.html").read_text(encoding="utf-8")
    table = _section(html, 'id="audit-47"', "</table>")
    for trial in ("nonadaptive_smc", "grnn_smc", "mlp_smc"):
        joints = re.findall(rf"panda/{trial}</td><td class=\"num\">(\d+)</td>", table)
        assert joints == [str(j) for j in range(1, N + 1)], (trial, joints)


def test_the_runs_table_and_the_figures_have_n_joints(built):
    html = (built / "index.html").read_text(encoding="utf-8")
    runs = _section(html, 'id="other-runs"', "</table>")
    assert f"max|e{N}|" in runs and f"max|e{N + 1}|" not in runs
    assert f"chatter u{N} %" in runs
    svg = next(p for p in (built / "figures").glob("fig*.svg") if "Joint q1" in p.read_text())
    text = svg.read_text(encoding="utf-8")
    assert all(f"Joint q{j}" in text for j in range(1, N + 1)) and f"Joint q{N + 1}" not in text


def test_the_sweeps_chattering_comparison_has_n_joints(built):
    html = (built / "index.html").read_text(encoding="utf-8")
    sec = _section(html, "<h4>Chattering comparison</h4>", "<h4>Controller comparison</h4>")
    rows = re.findall(r"<tr><td>(\d+)</td><td>(\w+) vs (\w+)</td><td>(\d+)</td>", sec)
    assert [int(r[0]) for r in rows] == list(range(1, N + 1))  # one pair, two saturations
    assert all(r[1:] == ("sin_atan", "sat", "8") for r in rows)  # variant x b2 x mass
    assert "Paper claim: the chattering of sat" in sec
    assert "Saturation comparison" in html and "Controller comparison" in html


def test_the_n_joint_report_renders_without_sideways_scroll(built):
    """Chromium at 400 and 1400 px (test_browser's probe): the 7-joint tables stay in their
    scroll boxes and every figure renders."""
    tb = pytest.importorskip("test_browser")
    if not Path(tb.CHROMIUM).exists():
        pytest.skip("chromium not installed")
    n_svg = (built / "index.html").read_text(encoding="utf-8").count("<svg")
    for width in tb.WIDTHS:
        m = tb.probe(built, width)
        assert m["scrollWidth"] <= m["innerWidth"] == width, m
        assert m["tables"] > 0 and m["tablesOutsideBox"] == 0
        assert len(m["figureSizes"]) == n_svg and all(w > 0 and h > 0 for w, h in
                                                      m["figureSizes"])  # fmt: skip


def test_the_run_line_of_an_n_joint_arm_names_every_joint(cli, tmp_path):
    """``scararepro run``'s line per trial: e1 and e2 as on the SR-800, plus the largest
    error over all 6 joints of the UR5 (the SR-800's line has no such part)."""
    ur5 = ROOT / "configs" / "examples" / "ur5.yaml"
    res = cli("run", ur5, "--out", tmp_path / "runs", "--set", "timing.T=0.05", "-k", "grnn")
    assert res.exit_code == 0, res.stderr
    line = next(s for s in res.stdout.splitlines() if s.startswith("grnn_smc: ok"))
    m = read_metrics(tmp_path / "runs" / "ur5" / "grnn_smc")  # what computed it
    assert (m["engine"], m["plant_engine"]) == ("numba", "mujoco")
    assert "max|e2|" in line and "max|e| over 6 joints 2.86 deg" in line  # e(0) = 0.05 rad
    sr = ROOT / "configs" / "paper" / "exp1-controllers.yaml"
    res = cli("run", sr, "--out", tmp_path / "runs", "--set", "timing.T=0.05", "-k", "grnn")
    assert res.exit_code == 0 and "grnn_smc: ok" in res.stdout and "max|e| over" not in res.stdout


@pytest.mark.parametrize(("arm", "n"), [("panda", 7), ("ur5", 6)])
def test_the_robots_studies_expand_as_documented_and_stay_out_of_reproduce(arm, n):
    """configs/studies/robots/*.yaml: 3 controllers x 3 saturations x 3 b2 x 3 payload
    steps x 2 replicates = 162 trials, unit the condition, on the n-joint example; not in the
    folder `make reproduce` reads (it needs the robots extra)."""
    from scararepro.cli.reproduce import make_plan
    from scararepro.sweeps.spec import load_sweep

    sw = load_sweep(ROOT / "configs" / "studies" / "robots" / f"{arm}.yaml")
    assert len(sw.trials) == 162 and sw.spec.analysis_unit == "condition"
    assert {t.config.saturation.kind for t in sw.trials} == {"sat", "tanh", "sin_atan"}
    assert {t.config.controller.kind for t in sw.trials} == {"smc", "grnn", "mlp"}
    assert all(len(t.config.trajectory.vectors(n).centre) == n for t in sw.trials[:3])
    assert all("robots" not in str(p) for p in make_plan(ROOT).study_files)
