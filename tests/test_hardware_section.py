"""The hardware study's verdict rule (docs/model.md 6.1) applied as written, on small tables
whose answer is known by construction, and on a tiny real run of the study."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scararepro.report import hardware_section as hs
from scararepro.report.reference import load_reference

ROOT = Path(__file__).resolve().parents[1]


def _table(points: dict[str, dict[str, float]], n=6, scatter=1e-3, status=None) -> pd.DataFrame:
    """One row per (point, saturation, seed): IAE = level * (1 + scatter * noise)."""
    rng = np.random.default_rng(0)
    rows = []
    for label, levels in points.items():
        for seed in range(n):
            w = rng.standard_normal()
            for sat, level in levels.items():
                rows.append({
                    "notes": label, "saturation": sat, "seed": seed,
                    "status": (status or {}).get((label, sat, seed), "ok"),
                    "IAE": level * (1 + scatter * w), "chatter_pct_u1": 5.0 + (sat == "sat"),
                    "chatter_pct_u2": 1.0,
                })  # fmt: skip
    return pd.DataFrame(rows)


IDEAL = {"sat": 36.8, "tanh": 37.5, "sin_atan": 37.8}


def test_the_paper_order_holds_only_where_both_intervals_clear_one():
    df = _table({
        hs.IDEAL: IDEAL,
        "paper-like": {"sat": 48.3, "tanh": 42.5, "sin_atan": 44.3},  # 1.09 and 0.96
        "sat worst, tanh not best": {"sat": 48.0, "tanh": 45.0, "sin_atan": 44.0},
    })  # fmt: skip
    pts = {p.label: p for p in hs.analyse(df)}
    assert pts[hs.IDEAL].paper_order is False
    assert pts["paper-like"].paper_order is True
    assert pts["paper-like"].rho_sat.mean == pytest.approx(48.3 / 44.3, rel=1e-3)
    assert pts["sat worst, tanh not best"].paper_order is False
    assert pts["sat worst, tanh not best"].sat_costs_accuracy is True
    text = " ".join(hs.answer(list(pts.values()), hs.paper_ratios(load_reference())))
    assert "holds at 1 of the 3 judged points: paper-like" in text


def test_scatter_wider_than_the_effect_gives_no_order():
    """The same means with replicate scatter of 30 %: the intervals straddle 1."""
    df = _table({hs.IDEAL: IDEAL, "noisy": {"sat": 48.3, "tanh": 42.5, "sin_atan": 44.3}},
                scatter=0.3)  # fmt: skip
    # independent noise per saturation, so that pairing does not cancel it
    rng = np.random.default_rng(1)
    df.loc[df["notes"] == "noisy", "IAE"] *= 1 + 0.3 * rng.standard_normal(
        (df["notes"] == "noisy").sum()
    )
    pts = {p.label: p for p in hs.analyse(df)}
    assert pts["noisy"].paper_order is False
    text = " ".join(hs.answer(list(pts.values()), (1.091, 0.960)))
    assert text.startswith("No tested effect produces the paper's order")


def test_lost_tracking_gives_no_verdict():
    df = _table({hs.IDEAL: IDEAL, "unstable": {"sat": 48.3, "tanh": 42.5, "sin_atan": 11 * 37.8}})
    pts = {p.label: p for p in hs.analyse(df)}
    assert pts["unstable"].tracking_lost and pts["unstable"].lost["sin_atan"] == 6
    assert pts["unstable"].paper_order is None
    # a diverged trial counts as lost too
    df2 = _table({hs.IDEAL: IDEAL, "one diverged": {"sat": 48.3, "tanh": 42.5, "sin_atan": 44.3}},
                 status={("one diverged", "tanh", 3): "diverged"})  # fmt: skip
    pts2 = {p.label: p for p in hs.analyse(df2)}
    assert pts2["one diverged"].lost == {"sat": 0, "tanh": 1, "sin_atan": 0}
    assert pts2["one diverged"].paper_order is None


def test_paper_ratios_come_from_the_packaged_table():
    ref = load_reference()
    t2 = ref["table2"]
    rs, rt = hs.paper_ratios(ref)
    assert rs == t2["sat"]["IAE"] / t2["sin_atan"]["IAE"] and rt < 1 < rs


def test_a_tiny_real_run_goes_through_the_report_path(tmp_path):
    """Two points of the real study (ideal, a 20 Hz lag), 2 replicates, T = 2 s: the table
    the sweep stores is read by render(), and the verdict is the rule's on those numbers."""
    from scararepro.report import hardware_section
    from scararepro.sweeps.executors import SerialExecutor
    from scararepro.sweeps.run import run_sweep
    from scararepro.sweeps.spec import load_sweep

    spec = tmp_path / "hw.yaml"
    spec.write_text(
        f"base: {ROOT / 'configs/paper/exp2-saturations.yaml'}\n"
        "defaults:\n  plant: {noise: {q_std: 1.0e-5}}\n  timing: {T: 2.0}\n"
        "sweep:\n  name: study-hardware-realism\n  zip:\n"
        "    notes: [ideal plant, lag 20 Hz]\n    plant.actuator.bandwidth: [null, 20]\n"
        "  replicates: 3\n  base_seed: 0\n"
    )
    sw = load_sweep(spec)
    run_sweep(sw, tmp_path / "runs", executor=SerialExecutor(), engine="auto")
    df = hardware_section.load_study(tmp_path / "runs")
    assert df is not None and len(df) == 2 * 3 * 3
    pts = hardware_section.analyse(df)
    ours = pts[1]
    wide = df[df["notes"] == "lag 20 Hz"].pivot_table(
        index="seed", columns="saturation", values="IAE"
    )
    r = (wide["sat"] / wide["sin_atan"]).to_numpy()
    assert ours.rho_sat.mean == pytest.approx(r.mean(), rel=1e-12)
    assert ours.paper_order is bool(ours.rho_sat.low > 1 and ours.rho_tanh.high < 1)
    html = hardware_section.render(tmp_path / "runs", load_reference())
    assert "lag 20 Hz" in html and "Rule (docs/model.md 6.1" in html
    # the generic Sweeps section lists every labelled case (null-valued keys included)
    from scararepro.report import sweep_section

    gen = sweep_section.render(tmp_path / "runs", tmp_path / "fig")
    assert "Labelled cases" in gen and 'href="#hardware-study"' in gen
    assert gen.count("/ ideal plant</td>") == 3 and gen.count("/ lag 20 Hz</td>") == 3


def test_render_draws_the_figure_with_the_papers_ratios(tmp_path):
    """render(..., fig_dir) adds the study's figure: files saved, inline SVG, a caption
    naming the paper's ratios from the packaged table (never retyped)."""
    ref = load_reference()
    df = _table({hs.IDEAL: IDEAL, "paper-like": {"sat": 48.3, "tanh": 42.5, "sin_atan": 44.3}})
    runs = tmp_path / "runs" / hs.STUDY
    runs.mkdir(parents=True)
    rs, rt = hs.paper_ratios(ref)
    pts = hs.analyse(df)
    html = hs.figure_html(pts, (rs, rt), tmp_path / "fig")
    for ext in ("svg", "png", "pdf"):
        assert (tmp_path / "fig" / f"{hs.FIGURE_ID}.{ext}").stat().st_size > 0
    assert html.count("<svg") == 1 and f"({rs:.3f} and {rt:.3f}" in html
    # the drawn rows are the analysed points: means at the ratios, no verdict hollow
    rows = hs.ratio_rows(pts)
    assert [r.label for r in rows] == [p.label for p in pts]
    assert rows[1].ratios["sat"][0] == pts[1].rho_sat.mean and rows[1].verdict
