"""report_sweep.render on synthetic sweep tables whose verdicts are known by construction."""

from __future__ import annotations

import html
import re

import numpy as np
import pandas as pd
import pytest

from scararepro.report.sweep_section import render
from scararepro.results.storage import write_json, write_parquet

N_REP = 30  # replicates per level (the report's minimum for a conclusive comparison)


def fake_sweep(
    root, name="sat-study", *, tanh_factor=1.01, sat_factor=1.20, b2=(2.0, 5.0), by_variant=False
):
    """A sweep table: IAE = base(seed, b2) * factor(saturation) * (1 + small noise).

    ``by_variant``: each saturation is its own base trial (as in the paper configs).
    With noise sd 0.5 %, tanh at +1 % of sin_atan is within +-5 % (equivalent), sat at
    +20 % is not; sin_atan vs tanh at +8 % in one b2 value breaks similarity only there.
    """
    rng = np.random.default_rng(0)
    rows, i = [], 0
    for b in b2:
        for s in range(N_REP):
            base = 10.0 + b + rng.normal(0.0, 1.0)
            for sat, f in (
                ("sin_atan", 1.0),
                ("tanh", tanh_factor(b) if callable(tanh_factor) else tanh_factor),
                ("sat", sat_factor),
            ):
                rows.append({
                    "trial_index": i, "trial": f"grnn b2={b} kind={sat} #{s}",
                    "variant": sat if by_variant else "grnn",
                    "replicate": s, "seed": s, "saturation.kind": sat, "controller.gains.b2": b,
                    "status": "ok", "reason": None, "diverged_at": None, "config_hash": f"h{i}",
                    "controller": "grnn", "saturation": sat, "units": "deg",
                    "IAE": base * f * (1.0 + rng.normal(0.0, 0.005)),
                })  # fmt: skip
                i += 1
    d = root / name
    write_parquet(d / "sweep.parquet", pd.DataFrame(rows))
    write_json(d / "manifest.json", {
        "schema_version": 1, "experiment": name, "kind": "sweep", "table": "sweep.parquet",
        "description": "synthetic <b>test</b>", "trials": [], "complete": True,
        "sweep": {"swept_keys": ["saturation.kind", "controller.gains.b2"]},
    })  # fmt: skip
    return d


def sentences(h: str) -> list[str]:
    found = re.findall(r"<p>(.*?)</p>", h, flags=re.S)
    return [html.unescape(re.sub(r"<[^>]+>", "", p)) for p in found]


@pytest.mark.parametrize("by_variant", [False, True])
def test_verdicts_follow_the_constructed_effects(tmp_path, by_variant):
    fake_sweep(tmp_path / "runs", by_variant=by_variant)
    h = render(tmp_path / "runs", tmp_path / "fig")
    text = " ".join(sentences(h))
    assert "tanh vs sin_atan: similar accuracy holds over the whole sweep" in text
    assert "sin_atan vs sat: similar accuracy is not shown" in text
    assert "Lowest mean IAE: sin_atan" in text and "highest: sat" in text
    # sat at +20 %: sin_atan / sat - 1 = 1/1.2 - 1 = -16.7 %, far beyond noise
    m = re.search(r"sin_atan vs sat: similar accuracy is not shown over the whole sweep "
                  r"\(relative difference ([-+0-9.]+)", text)  # fmt: skip
    # per-pair noise sd is 0.5 % * sqrt(2); the mean of 60 pairs is within 0.3 % of the truth
    assert m and float(m.group(1)) == pytest.approx(100 * (1 / 1.2 - 1), abs=0.3)
    assert "Caution" not in text  # 30 replicates per level


def test_similarity_range_over_b2(tmp_path):
    # tanh is +1 % at b2 = 2 and +8 % at b2 = 5: similar only at b2 = 2
    fake_sweep(tmp_path / "runs", tanh_factor=lambda b: 1.01 if b == 2.0 else 1.08)
    text = " ".join(sentences(render(tmp_path / "runs", tmp_path / "fig")))
    m = re.search(r"tanh vs sin_atan: .*?value: over controller.gains.b2 it holds ([^.;]*)", text)
    assert m and m.group(1).startswith("only at 2 (of 2 to 5"), text


def test_structure_escaping_and_determinism(tmp_path):
    fake_sweep(tmp_path / "runs", name="<script>x")
    a = render(tmp_path / "runs", tmp_path / "fig")
    b = render(tmp_path / "runs", tmp_path / "fig2")
    assert a == b  # no dates, fixed svg hash salt
    assert "<script>" not in a and "&lt;script&gt;" in a and "&lt;b&gt;test" in a
    assert a.count("<svg") == 1  # one numeric swept key (b2) -> one band figure
    assert len(re.findall(r"<table", a)) == 3  # summary, per-level, pairwise
    assert sorted(p.suffix for p in (tmp_path / "fig").iterdir()) == [".pdf", ".png", ".svg"]


def test_band_figure_has_one_line_per_variant(tmp_path):
    from scararepro.report.sweep_section import _band_figure

    df = pd.read_parquet(fake_sweep(tmp_path / "runs") / "sweep.parquet")
    fig = _band_figure(df, "controller.gains.b2", ["variant", "saturation.kind"], "t")
    ax = fig.axes[0]
    assert len(ax.lines) == 3 and len(ax.collections) == 3  # mean lines + CI bands
    assert ax.get_xlabel() == "controller.gains.b2 [s/rad]" and ax.get_ylabel().startswith("IAE")


def test_no_sweeps_and_other_experiments_are_ignored(tmp_path):
    write_json(tmp_path / "runs" / "exp" / "manifest.json", {"schema_version": 1, "trials": []})
    assert "No sweep results" in render(tmp_path / "runs", tmp_path / "fig")


def test_real_sweep_renders_and_the_report_loader_accepts_it(tmp_path):
    """End to end on a tiny real sweep; report.load_results must leave it alone."""
    from test_sweep import write_spec

    from scararepro.sweeps.executors import SerialExecutor
    from scararepro.sweeps.run import run_sweep
    from scararepro.sweeps.spec import load_sweep

    for store in (False, True):
        sub = f"runs{int(store)}"
        f = write_spec(tmp_path / "s.yaml", {
            "grid": {"saturation.kind": ["tanh", "sin_atan"]}, "replicates": 3,
            "store_series": store,
        })  # fmt: skip
        run_sweep(load_sweep(f), tmp_path / sub, executor=SerialExecutor(), engine="reference")
        h = render(tmp_path / sub, tmp_path / "fig")
        assert "Saturation comparison" in h and "Caution: 3 replicates" in h
        report = pytest.importorskip("scararepro.report.build")
        paper, other = report.load_results(tmp_path / sub)
        assert paper == {} and other == []  # sweeps are the Sweeps section's, not "Other runs"


def test_weight_drift_table_for_fault_sweeps(tmp_path):
    """A sweep over faults.* with weight norms gets the median-drift table per level."""
    rows = []
    for i, (sat, rate) in enumerate([(s, r) for s in ("sat", "sin_atan") for r in (0.01, 0.05)]):
        for rep in range(3):
            rows.append({
                "trial_index": 10 * i + rep, "trial": f"{sat}-{rate}-{rep}", "variant": sat,
                "replicate": rep, "seed": rep, "faults.rate": rate, "status": "ok",
                "reason": None, "diverged_at": None, "config_hash": f"h{i}{rep}",
                "controller": "grnn", "saturation": sat, "units": "deg", "IAE": 1.0 + rep,
                "w_norm_a_max": 100.0 * rate + rep, "w_norm_b_max": 2.0,
            })  # fmt: skip
    d = tmp_path / "faults"
    write_parquet(d / "sweep.parquet", pd.DataFrame(rows))
    write_json(d / "manifest.json", {
        "schema_version": 1, "experiment": "faults", "kind": "sweep", "table": "sweep.parquet",
        "trials": [], "complete": True, "sweep": {"swept_keys": ["faults.rate"]},
    })  # fmt: skip
    h = render(tmp_path, tmp_path / "fig")
    assert "Weight drift" in h
    # median over replicates 0, 1, 2 of 100 * 0.05 + rep = 6
    assert "<td>sat / 0.05</td><td>3</td><td>0</td><td>6</td><td>2</td>" in h


def test_robust_comparison_pairs_across_zipped_parameters(tmp_path):
    """controller.robust.* keys zipped with the kind are levels, not pairing conditions."""
    rows, i = [], 0
    for kind, sigma in (("none", 0.0), ("sigma", 0.05)):
        for rep in range(4):
            rows.append({
                "trial_index": i, "trial": f"{kind}-{rep}", "variant": "grnn_smc",
                "replicate": rep, "seed": rep, "controller.robust.kind": kind,
                "controller.robust.sigma": sigma, "status": "ok", "reason": None,
                "diverged_at": None, "config_hash": f"h{i}", "controller": "grnn",
                "saturation": "sin_atan", "units": "deg",
                "IAE": (10.0 + rep) * (1.5 if kind == "sigma" else 1.0),
                "w_norm_a_max": 1.0, "w_norm_b_max": 1.0,
            })  # fmt: skip
            i += 1
    d = tmp_path / "robust"
    write_parquet(d / "sweep.parquet", pd.DataFrame(rows))
    write_json(d / "manifest.json", {
        "schema_version": 1, "experiment": "robust", "kind": "sweep", "table": "sweep.parquet",
        "trials": [], "complete": True,
        "sweep": {"swept_keys": ["controller.robust.kind", "controller.robust.sigma"]},
    })  # fmt: skip
    h = render(tmp_path, tmp_path / "fig")
    assert "Robust adaptation comparison" in h
    assert "Pairs are matched on seed;" in h
    assert "sigma vs none" in html.unescape(h) and "+50.00" in html.unescape(h)


def test_pooled_similarity_that_fails_at_some_values_is_not_called_whole_sweep(tmp_path):
    """Pooled over b2, tanh is +3 % (similar); at b2 = 5 it is +6 % (not): the sentence must
    not say "over the whole sweep" and must name where it holds (the faults-study bug)."""
    fake_sweep(tmp_path / "runs", tanh_factor=lambda b: 1.00 if b == 2.0 else 1.06)
    text = " ".join(sentences(render(tmp_path / "runs", tmp_path / "fig")))
    s = text[text.index("tanh vs sin_atan: ") :].split(" d_z")[0]
    assert "holds pooled over the sweep" in s and "but not at every value" in s, s
    assert "over the whole sweep" not in s, s
    assert "over controller.gains.b2 it holds only at 2 (of 2 to 5)" in s, s


def test_iae_intervals_never_go_below_zero(tmp_path):
    """A skewed IAE sample (one large value) has a t-interval below 0; the report's
    bootstrap interval, in the tables and the band figure, stays >= 0."""
    from scararepro.core.stats import bootstrap_mean_ci, mean_ci
    from scararepro.report.sweep_section import _band_figure

    x = [0.1, 0.2, 0.1, 0.15, 40.0]
    assert mean_ci(x).low < 0 <= bootstrap_mean_ci(x).low
    d = fake_sweep(tmp_path / "runs")
    df = pd.read_parquet(d / "sweep.parquet")
    df.loc[df["seed"] < 27, "IAE"] *= 1e-3  # 3 of 30 replicates carry nearly all the IAE
    df.to_parquet(d / "sweep.parquet")
    h = render(tmp_path / "runs", tmp_path / "fig")
    cells = re.findall(r"<td>([-0-9.e+]+) \[([-0-9.e+]+), ([-0-9.e+]+)\]</td>", h)
    assert cells and all(float(lo) >= 0 for _, lo, _ in cells), cells
    assert "bootstrap" in h
    fig = _band_figure(df, "controller.gains.b2", ["variant"], "t")
    for band in fig.axes[0].collections:
        ys = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
        assert ys.min() >= 0
    # the same sample under a t-band would have crossed zero
    g = df[(df["controller.gains.b2"] == 2.0) & (df["saturation.kind"] == "sat")]
    assert mean_ci(g["IAE"].to_numpy(float)).low < 0
