"""Structure tests of the paper's figures (scararepro.report.plots): axes, lines, labels, data.

The series are synthetic, so each test knows what every line must hold (oracles), and
no simulation is needed. Figures are plain matplotlib Figures (not registered with
pyplot), so there is nothing to close.
"""

from __future__ import annotations

import re

import matplotlib
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

from scararepro.core.saturation import SATURATIONS
from scararepro.core.scenario import SERIES_COLUMNS
from scararepro.report import figures, plots

DEG = 180.0 / np.pi


def series(n: int = 500, shift: float = 0.0, T: float = 2.0) -> pd.DataFrame:
    """A synthetic stored series: every column of SERIES_COLUMNS, angles in rad."""
    t = np.linspace(0.0, T, n)
    cols = {c: np.zeros(n) for c in SERIES_COLUMNS}
    cols["t"] = t
    cols["q1_ref"], cols["q2_ref"] = 0.5 * np.sin(t), 1.2 + 0.4 * np.sin(2 * t)
    cols["e1"], cols["e2"] = 0.01 * np.cos(3 * t) + shift, -0.02 * np.exp(-t)
    cols["q1"], cols["q2"] = cols["q1_ref"] + cols["e1"], cols["q2_ref"] + cols["e2"]
    cols["u1"], cols["u2"] = np.sin(5 * t), np.cos(5 * t)
    cols["delta_hat1"], cols["delta_hat2"] = 0.1 * t, -0.1 * t
    cols["x"], cols["y"] = np.cos(t), np.sin(t)
    cols["x_ref"], cols["y_ref"] = 1.01 * np.cos(t), 1.01 * np.sin(t)
    return pd.DataFrame(cols)


@pytest.fixture
def variants() -> list[plots.Variant]:
    return [
        plots.Variant("nonadaptive_smc", series(shift=0.0)),
        plots.Variant("grnn_smc", series(shift=0.001)),
        plots.Variant("mlp_smc", series(shift=0.002), status="diverged", diverged_at=1.5),
    ]


def labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines()]


def test_fig_saturations_draws_each_registered_function_exactly():
    fig = plots.fig_saturations(SATURATIONS)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert labels(ax) == list(SATURATIONS)
    for line in ax.get_lines():
        x, y = line.get_xdata(), line.get_ydata()
        assert x.min() == -plots.SAT_X_RANGE and x.max() == plots.SAT_X_RANGE
        np.testing.assert_array_equal(y, SATURATIONS[line.get_label()](x))
    assert ax.get_xlabel() and ax.get_ylabel()


def test_fig_tip_path_one_line_per_variant_plus_dashed_reference(variants):
    fig = plots.fig_tip_path(variants)
    (ax,) = fig.axes
    lines = ax.get_lines()
    assert len(lines) == len(variants) + 1
    assert labels(ax)[:3] == [v.label for v in variants]
    assert labels(ax)[-1] == "reference" and lines[-1].get_linestyle() == "--"
    assert all(ln.get_linestyle() == "-" for ln in lines[:-1])
    np.testing.assert_array_equal(lines[0].get_xdata(), variants[0].series["x"])
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"


def test_fig_joint_tracking_two_panels_in_degrees(variants):
    fig = plots.fig_joint_tracking(variants)
    assert len(fig.axes) == 2
    for j, ax in enumerate(fig.axes):
        lines = ax.get_lines()
        assert len(lines) == 4 and lines[-1].get_linestyle() == "--"
        assert ax.get_ylabel() == f"q{j + 1} [deg]"
        # below MAX_POINTS the data is drawn unchanged; rad -> deg conversion is exact
        np.testing.assert_allclose(
            lines[1].get_ydata(), variants[1].series[f"q{j + 1}"] * DEG, rtol=1e-15
        )
        np.testing.assert_allclose(
            lines[-1].get_ydata(), variants[0].series[f"q{j + 1}_ref"] * DEG, rtol=1e-15
        )
    assert fig.axes[1].get_xlabel() == "t [s]"


def test_fig_error_norm_is_the_norm_in_the_run_units(variants):
    fig = plots.fig_error_norm(variants)
    (ax,) = fig.axes
    assert len(ax.get_lines()) == 3
    s = variants[2].series
    np.testing.assert_allclose(
        ax.get_lines()[2].get_ydata(), np.hypot(s["e1"], s["e2"]) * DEG, rtol=1e-14
    )
    assert "diverged at 1.5 s" in labels(ax)[2]
    rad = plots.fig_error_norm([plots.Variant("a", s, units="rad")])
    assert rad.axes[0].get_ylabel() == "||e|| [rad]"
    np.testing.assert_allclose(rad.axes[0].get_lines()[0].get_ydata(), np.hypot(s["e1"], s["e2"]))


def test_fig_control_u_and_delta_hat_per_joint(variants):
    fig = plots.fig_control(variants[1])
    assert len(fig.axes) == 4  # u1, u2 and a twin axis for delta_hat on each (other unit)
    for j, ax in enumerate(fig.axes[:2]):
        assert labels(ax) == ["u_i (left axis)"]
        assert ax.get_ylabel() == f"u{j + 1} [{plots.U_UNIT}]"
        assert "grnn_smc" in ax.get_title()
    for j, ax in enumerate(fig.axes[2:]):
        assert labels(ax) == ["delta_hat_i (right axis)"]
        assert ax.get_ylabel() == f"delta_hat{j + 1} [{plots.DELTA_UNIT}]"
    # a log without an observer has no delta_hat: only u is drawn
    no_dh = variants[0].series.drop(columns=["delta_hat1", "delta_hat2"])
    fig = plots.fig_control(plots.Variant("log", no_dh, source="log"))
    assert [len(ax.get_lines()) for ax in fig.axes] == [1, 1]
    assert "[log]" in fig.axes[0].get_title()


def test_fig_error_hist_grid_variant_by_joint_counts_every_sample(variants):
    fig = plots.fig_error_hist(variants)
    assert len(fig.axes) == 2 * len(variants)
    for r, v in enumerate(variants):
        for j in range(2):
            ax = fig.axes[2 * r + j]
            assert len(ax.patches) == 1  # one stepfilled histogram
            assert ax.get_title() == f"{v.label}: e{j + 1}"
            assert ax.get_xlabel() == f"e{j + 1} [deg]"
            # the histogram's extent is the robust range of the data, in degrees
            xs = ax.patches[0].get_path().vertices[:, 0]
            hr = plots.hist_range(v.series[f"e{j + 1}"].to_numpy() * DEG)
            np.testing.assert_allclose([xs.min(), xs.max()], [hr.low, hr.high], rtol=1e-12)
            assert ax.get_xlim() == pytest.approx((hr.low, hr.high))


def test_plot_functions_draw_on_given_axes(variants):
    fig = Figure()
    axs = fig.subplots(2, 1)
    assert plots.fig_joint_tracking(variants, ax=axs) is fig
    assert len(axs[0].get_lines()) == 4
    with pytest.raises(ValueError, match="expected 2 Axes"):
        plots.fig_control(variants[0], ax=axs[0])
    other = Figure().subplots()
    assert plots.fig_error_norm(variants, ax=other) is other.figure


def test_labels_are_drawn_literally():
    assert plots.safe_text("a$b$") == r"a\$b\$"  # no mathtext
    assert not plots.safe_text("_hidden").startswith("_")  # legend would skip it
    v = plots.Variant("_x$", series(), source="log")
    fig = plots.fig_error_norm([v])
    leg = [t.get_text() for t in fig.legends[0].get_texts()]
    assert leg == [v.label]


def test_decimate_keeps_extremes_and_order():
    rng = np.random.default_rng(0)
    t = np.arange(100_000) * 1e-3
    y = rng.standard_normal(t.size)
    tt, yy = plots.decimate(t, y, 1000)
    assert len(tt) <= 1000
    assert np.all(np.diff(tt) > 0)
    assert yy.max() == y.max() and yy.min() == y.min()
    t2, y2 = plots.decimate(t[:50], y[:50], 1000)
    np.testing.assert_array_equal(t2, t[:50])
    np.testing.assert_array_equal(y2, y[:50])


# ------------------------------------------------------------------ readability (issue 12)
def all_figures(variants) -> dict[str, Figure]:
    return {
        "fig02": plots.fig_saturations(SATURATIONS),
        "tip": plots.fig_tip_path(variants),
        "joints": plots.fig_joint_tracking(variants),
        "norm": plots.fig_error_norm(variants),
        "control": plots.fig_control(variants[1]),
        "hist": plots.fig_error_hist(variants),
    }


def test_legends_are_outside_every_data_area(variants):
    """No legend box overlaps an Axes box, so no legend can hide a line (Figs. 5, 7, 12)."""
    with matplotlib.rc_context(figures.RC):
        for name, fig in all_figures(variants).items():
            fig.draw_without_rendering()  # constrained layout places the outside legends
            legends = [*fig.legends, *(a.get_legend() for a in fig.axes if a.get_legend())]
            for leg in legends:
                lb = leg.get_window_extent()
                for a in fig.axes:
                    ab = a.get_window_extent()
                    assert not lb.overlaps(ab), f"{name}: legend over the data of {a.get_title()}"


def test_every_axis_has_a_unit(variants):
    """Each drawn axis label ends in [unit]; '[-]' marks a unit-free quantity."""
    for name, fig in all_figures(variants).items():
        for a in fig.axes:
            for label in (a.get_xlabel(), a.get_ylabel()):
                if label:
                    assert re.search(r"\[[^\]]+\]$", label), f"{name}: {label!r} has no unit"
            assert a.get_ylabel(), f"{name}: an axis without a label"
        assert fig.axes[-1].get_xlabel() or name == "control"


def test_figure_text_is_at_least_the_body_size(variants):
    """Every text of every figure is >= the report's 10 pt body text at natural size."""
    with matplotlib.rc_context(figures.RC):
        for name, fig in all_figures(variants).items():
            fig.draw_without_rendering()
            sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_text().strip()]
            assert sizes and min(sizes) >= figures.BODY_PT, (name, min(sizes))


def test_histogram_range_is_robust_to_the_initial_transient():
    """A large initial error must not squeeze the distribution into one or two bins."""
    t = np.linspace(0.0, 10.0, 10_001)
    s = series(n=t.size, T=10.0)
    # 0.5 rad at the start, decaying over ~5 % of the run (longer than the 1 % tail a
    # percentile range drops), then an 0.002 rad oscillation: the shape of Figs. 8 and 13
    s["e1"] = 0.5 * np.exp(-t / 0.1) + 0.002 * np.sin(7 * t)
    fig = plots.fig_error_hist([plots.Variant("v", s)])
    ax = fig.axes[0]
    heights = np.asarray(np.histogram(s["e1"] * DEG, bins=plots.HIST_BINS,
                                      range=ax.get_xlim())[0])  # fmt: skip
    assert (heights > 0).sum() > plots.HIST_BINS // 2  # most bins hold samples
    assert heights.max() < 0.2 * heights.sum()
    r = plots.hist_range(s["e1"].to_numpy() * DEG)
    assert r.low == pytest.approx(ax.get_xlim()[0]) and r.high == pytest.approx(ax.get_xlim()[1])
    # the tails are counted exactly, and the 1-99 % rule alone would not have been enough
    e = s["e1"].to_numpy() * DEG
    assert (r.below, r.above, r.n) == ((e < r.low).sum(), (e > r.high).sum(), e.size)
    assert r.above > 0.01 * r.n and r.high < np.percentile(e, 99.0)
    tails = plots.hist_tails([plots.Variant("v", s)])
    assert [(trial, e) for trial, e, _ in tails] == [("v", "e1"), ("v", "e2")]


# ------------------------------------------------------------------ differences (issue 25.4)
@pytest.fixture
def saturations() -> list[plots.Variant]:
    """Exp. 2's three variants; sin_atan is the ratio reference (Table 2)."""
    return [
        plots.Variant("sat", series(shift=0.003), saturation="sat"),
        plots.Variant("tanh", series(shift=-0.001), saturation="tanh"),
        plots.Variant("sin_atan", series(shift=0.0), saturation="sin_atan"),
    ]


def diff_figures(v) -> dict[str, Figure]:
    return {
        "tip": plots.fig_tip_path(v, against="sin_atan"),
        "joints": plots.fig_joint_tracking(v, against="sin_atan"),
        "norm": plots.fig_error_norm(v, against="sin_atan"),
        "log_sim": plots.fig_log_vs_sim(plots.Variant("log", v[0].series, source="log"), v[2]),
    }


def test_error_norm_difference_and_running_iae_ratio_panels(saturations):
    from scararepro.core import metrics

    fig = plots.fig_error_norm(saturations, against="sin_atan")
    norm, diff, ratio = fig.axes
    assert len(norm.get_lines()) == 3  # every variant in the top panel
    assert labels(diff)[:2] == ["sat", "tanh"] and labels(ratio)[:2] == ["sat", "tanh"]
    base = saturations[2].series
    for k, v in enumerate(saturations[:2]):
        s = v.series
        want = (np.hypot(s["e1"], s["e2"]) - np.hypot(base["e1"], base["e2"])) * DEG
        np.testing.assert_allclose(diff.get_lines()[k].get_ydata(), want, rtol=1e-12, atol=1e-15)
        # the running ratio ends at the table's IAE ratio, IAE from core.metrics (eq. 48)
        t = s["t"].to_numpy()
        iae_v = metrics.iae(t, s[["e1", "e2"]].to_numpy())
        iae_b = metrics.iae(t, base[["e1", "e2"]].to_numpy())
        assert ratio.get_lines()[k].get_ydata()[-1] == pytest.approx(iae_v / iae_b, rel=1e-12)
        assert diff.get_lines()[k].get_color() == plots.variant_style(v.saturation)["color"]
    assert diff.get_ylabel() == "Δ||e|| [deg]" and ratio.get_ylabel() == "IAE(t) ratio [-]"
    # the zero and one lines
    assert diff.get_lines()[-1].get_ydata()[0] == 0 and ratio.get_lines()[-1].get_ydata()[0] == 1


def test_no_difference_panels_without_a_finished_base(saturations):
    """The base diverged, is absent, or is alone: the paper's single panel, nothing else."""
    diverged = [*saturations[:2], plots.Variant("sin_atan", series(), status="diverged")]
    for vs, against in ((diverged, "sin_atan"), (saturations, "nope"),
                        (saturations[2:], "sin_atan"), (saturations, None)):  # fmt: skip
        assert len(plots.fig_error_norm(vs, against=against).axes) == 1
        assert len(plots.fig_joint_tracking(vs, against=against).axes) == 2
        assert len(plots.fig_tip_path(vs, against=against).axes) == 1


def test_joint_and_tip_difference_panels_subtract_the_base(saturations):
    fig = plots.fig_joint_tracking(saturations, against="sin_atan")
    assert len(fig.axes) == 4
    b = saturations[2].series
    for j in (1, 2):
        ax = fig.axes[1 + j]
        assert ax.get_ylabel() == f"Δq{j} [deg]"
        np.testing.assert_allclose(
            ax.get_lines()[0].get_ydata(),
            (saturations[0].series[f"q{j}"] - b[f"q{j}"]) * DEG, rtol=1e-12, atol=1e-15,
        )  # fmt: skip
    tip = plots.fig_tip_path(saturations, against="sin_atan")
    assert len(tip.axes) == 2 and tip.axes[1].get_ylabel() == "d - d(sin_atan) [mm]"
    assert tip.axes[1].get_xlabel() == "t [s]"


def test_difference_interpolates_another_time_grid():
    """A log at 100 Hz against a twin at 1 kHz: the twin is interpolated onto the log's
    times, exactly for a linear signal; only the time both cover is drawn."""
    t = np.linspace(0.0, 2.0, 2001)
    twin = plots.Variant("twin", pd.DataFrame({"t": t, "q1": 3.0 * t}))
    tl = np.arange(0.0, 2.5, 0.01)
    log = plots.Variant("log", pd.DataFrame({"t": tl, "q1": 3.0 * tl + 0.25}))
    tt, d = plots.difference(log, twin, lambda v: v.col("q1"))
    assert tt[0] == 0.0 and tt[-1] <= 2.0 and len(tt) == 201
    np.testing.assert_allclose(d, 0.25, rtol=1e-12)


def test_running_iae_ends_at_iae():
    from scararepro.core import metrics

    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 5, 400))
    e = rng.standard_normal((400, 2))
    r = metrics.running_iae(t, e)
    assert r[0] == 0.0 and np.all(np.diff(r) >= 0)
    assert r[-1] == pytest.approx(metrics.iae(t, e), rel=1e-12)


def test_log_vs_sim_overlays_q_e_u_and_their_differences(saturations):
    sim = saturations[2]
    s = sim.series.iloc[::10].reset_index(drop=True).copy()  # 10x coarser, as a log
    s["q1"] += 0.01
    s["u2"] -= 0.5
    log = plots.Variant("logged", s, source="log")
    fig = plots.fig_log_vs_sim(log, sim)
    assert len(fig.axes) == 12
    ylab = [a.get_ylabel() for a in fig.axes]
    assert ylab[:4] == ["q1 [deg]", "q2 [deg]", "Δq1 [deg]", "Δq2 [deg]"]
    assert ylab[-2:] == ["Δu1 [norm.]", "Δu2 [norm.]"]
    assert labels(fig.axes[0])[:2] == ["sin_atan", "logged [log]"]
    # the differences hold exactly what was added; every other one is zero
    np.testing.assert_allclose(fig.axes[2].get_lines()[0].get_ydata(), 0.01 * DEG, rtol=1e-9)
    np.testing.assert_allclose(fig.axes[11].get_lines()[0].get_ydata(), -0.5, rtol=1e-9)
    np.testing.assert_allclose(fig.axes[3].get_lines()[0].get_ydata(), 0.0, atol=1e-12)


def test_hardware_ratios_marks_ours_with_intervals_and_the_papers():
    rows = [
        plots.RatioRow("ideal", {"sat": (0.97, 0.96, 0.98), "tanh": (0.99, 0.985, 0.995)}),
        plots.RatioRow("lost", {"sat": (9.0, 8.0, 10.0), "tanh": (0.2, 0.1, 0.3)}, verdict=False),
    ]
    paper = {"sat": 1.09, "tanh": 0.96}
    fig = plots.fig_hardware_ratios(rows, paper)
    (a,) = fig.axes
    lines = a.get_lines()
    vlines = [ln for ln in lines if len(ln.get_xdata()) == 2 and ln.get_xdata()[0] ==
              ln.get_xdata()[1] and tuple(ln.get_ydata()) == (0, 1)]  # fmt: skip
    assert sorted(float(ln.get_xdata()[0]) for ln in vlines) == [0.96, 1.0, 1.09]
    dots = [ln for ln in lines if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    assert sorted(float(ln.get_xdata()[0]) for ln in dots) == [0.97, 0.99]
    bars = [ln for ln in lines if ln.get_marker() in ("None", "") and len(ln.get_xdata()) == 2
            and ln.get_ydata()[0] == ln.get_ydata()[1]]  # fmt: skip
    assert sorted(tuple(float(x) for x in ln.get_xdata()) for ln in bars) == [
        (0.96, 0.98), (0.985, 0.995)]  # fmt: skip
    # the lost plant's ratios lie outside the range: hollow triangles at its edges
    tri = [ln for ln in lines if ln.get_marker() in ("<", ">")]
    lo, hi = a.get_xlim()
    assert {ln.get_marker() for ln in tri} == {"<", ">"}
    assert all(ln.get_markerfacecolor() == "white" for ln in tri)
    assert sorted(float(ln.get_xdata()[0]) for ln in tri) == pytest.approx([lo, hi])
    assert [t.get_text() for t in a.get_yticklabels()] == ["ideal", "lost"]


def test_difference_figures_are_readable(saturations):
    """The new figures keep the house rules: units on every axis, legends outside the data,
    text at least the body size."""
    with matplotlib.rc_context(figures.RC):
        for name, fig in diff_figures(saturations).items():
            fig.draw_without_rendering()
            for a in fig.axes:
                for label in (a.get_xlabel(), a.get_ylabel()):
                    if label:
                        assert re.search(r"\[[^\]]+\]$", label), f"{name}: {label!r}"
            legends = [*fig.legends, *(a.get_legend() for a in fig.axes if a.get_legend())]
            for leg in legends:
                for a in fig.axes:
                    assert not leg.get_window_extent().overlaps(a.get_window_extent()), name
            sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_text().strip()]
            assert min(sizes) >= figures.BODY_PT, name
