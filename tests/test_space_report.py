"""The report's unknowns section and the verdict table's "over the declared space" column,
on a stored design study with a known answer (synthetic table, no simulation)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from scararepro.report import space_section
from scararepro.report.reference import load_claims, load_reference
from scararepro.results.storage import write_json, write_parquet

VARIANTS = ("nonadaptive_smc", "grnn_smc", "mlp_smc", "sat", "tanh", "sin_atan")
N = 64


def fake_study(runs: Path) -> pd.DataFrame:
    """A stored design study where Table 1's order holds exactly where b1 < 50 (log-uniform
    on [25, 100]: half of the space) and Table 2's claim never holds (sat best)."""
    u = qmc.Sobol(2, seed=3).random(N)
    b1 = np.exp(np.log(25) + u[:, 0] * np.log(4))
    b2 = np.exp(np.log(2) + u[:, 1] * np.log(10))
    rows = []
    for i in range(N):
        good = b1[i] < 50
        iae = {
            "nonadaptive_smc": 100.0,
            "grnn_smc": 70.0 if good else 90.0 + b2[i],
            "mlp_smc": 80.0 if good else 85.0,
            "sat": 60.0, "tanh": 70.0, "sin_atan": 71.0,
        }  # fmt: skip
        for v in VARIANTS:
            rows.append({
                "trial_index": len(rows), "trial": f"{v} d{i}", "variant": v, "replicate": 0,
                "seed": 0, "status": "ok", "IAE": iae[v], "ITAE": 25 * iae[v],
                "chatter_pct_u1": 8.0, "chatter_pct_u2": 1.0 + 20 * u[i, 1],
                "design_point": i, "unknown:b1": b1[i], "unknown:b2": b2[i],
            })  # fmt: skip
    df = pd.DataFrame(rows)
    sdir = runs / "study-unknowns"
    sdir.mkdir(parents=True)
    write_parquet(sdir / "sweep.parquet", df)
    spec = {"design": {"method": "sobol", "n": N, "seed": 3, "unknowns": "packaged"}}
    write_json(sdir / "manifest.json", {
        "schema_version": 1, "kind": "sweep", "experiment": "study-unknowns",
        "table": "sweep.parquet",
        "complete": True, "trials": [],
        "sweep": {"spec": spec, "swept_keys": [], "variants": list(VARIANTS)},
    })  # fmt: skip
    return df


def test_shares_and_regions_are_the_known_ones(tmp_path):
    fake_study(tmp_path / "runs")
    res = space_section.analyse(tmp_path / "runs", load_reference(), load_claims())
    assert res is not None and res.n_points == N
    by = {c.claim: c for c in res.claims}
    t1 = by["table1-order"].share
    assert (t1.k, t1.n) == (32, 64)  # Sobol' balance: exactly half below the log midpoint
    assert t1.low < 0.5 < t1.high
    assert by["table2-similar"].share.k == 0  # sat is the best here: must fail everywhere
    # chattering of joint 2 in [5, 20] % where 1 + 20 u2 is: u2 in [0.2, 0.95]
    ch = by["chattering"].share
    assert ch.value == pytest.approx(0.75, abs=0.03)
    # the failing region of Table 1 is b1's upper range, and b1 is the influential unknown
    region = by["table1-order"].region[0]
    assert region["unknown"] == "b1" and region["fail_share"][0] == 0.0
    assert region["fail_share"][-1] == 1.0
    assert by["table1-order"].top[0] == "b1"
    # no design point gives both orders as printed (sat is the best, not the worst)
    assert res.orders_hold.sum() == 0


def test_the_report_shows_the_section_and_the_summary_column(tmp_path):
    from scararepro.report.build import build_report

    fake_study(tmp_path / "runs")
    index = build_report(tmp_path / "runs", tmp_path / "reports", pdf=False)
    html = index.read_text(encoding="utf-8")
    summary = html[html.index('id="summary"') : html.index('id="saturations"')]
    row = re.search(r'<tr><td><a href="#claim-table1-order">.*?</tr>', summary, re.S)
    assert row is not None
    assert "holds on 50 % of the declared space [37 %, 63 %]" in row.group(0)
    row2 = re.search(r'<tr><td><a href="#claim-table2-similar">.*?</tr>', summary, re.S)
    assert row2 is not None and "holds on 0 % of the declared space" in row2.group(0)
    # each decisive ratio over the space: GRNN/MLP is below 1 exactly where b1 < 50
    grnn_mlp = re.search(r"<tr><td>IAE\(grnn_smc\) / IAE\(mlp_smc\)</td>.*?</tr>", html)
    assert grnn_mlp is not None and "50 % [37 %, 63 %]" in grnn_mlp.group(0)
    # a claim without a decisive quantity at a point says so
    assert "not mapped" in summary
    sec = html[html.index('id="unknowns"') :]
    assert "Is there a reasonable setting that gives the paper" in sec
    assert "0 of 64" in sec
    for i in range(1, 5):
        assert f'id="unknowns-map-{i}"' in sec
        assert (tmp_path / "reports" / "figures" / f"unknowns-map-{i}.svg").is_file()
    # the paper's ratio is marked on the map of the first claim (from reference-values.yaml)
    ref = load_reference()
    want = ref["table1"]["grnn_smc"]["IAE"] / ref["table1"]["nonadaptive_smc"]["IAE"]
    assert f"the paper&#x27;s own ratio {want:.4g}" in sec
    # the generic sweep section points at this section rather than treating it as a grid
    sweeps = html[html.index('id="sweeps"') :]
    assert 'href="#unknowns"' in sweeps
    # the report did not write into the checkout
    assert not (Path(__file__).resolve().parents[1] / "runs" / "study-unknowns-test").exists()


def test_no_study_is_said_not_run(tmp_path):
    (tmp_path / "runs").mkdir()
    assert space_section.analyse(tmp_path / "runs", load_reference(), load_claims()) is None
    assert "was not run" in space_section.render(None, tmp_path / "fig")
    assert space_section.summary_texts(None) == {}


def test_a_stored_refinement_is_shown(tmp_path):
    fake_study(tmp_path / "runs")
    doc = {"status": "ok", "method": "Nelder-Mead", "start_design_point": 3,
           "start_distance": 0.2, "best_distance": 0.1, "moved": ["b1"], "evaluations": 5,
           "budget": 5, "best_values": {"b1": 40.0, "b2": 3.0}, "best_orders_as_printed": False,
           "best_ratios": {"IAE:grnn/smc": 0.7, "IAE:mlp/smc": 0.8, "IAE:sat/sin_atan": 0.85,
                           "IAE:tanh/sin_atan": 0.99}}  # fmt: skip
    (tmp_path / "runs/study-unknowns/refine.json").write_text(json.dumps(doc), encoding="utf-8")
    res = space_section.analyse(tmp_path / "runs", load_reference(), load_claims())
    html = space_section.render(res, tmp_path / "fig")
    assert "5 evaluations of a budget of 5" in html and "0.2 → <strong>0.1</strong>" in html
    assert "b1 = 40" in html
