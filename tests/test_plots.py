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
