"""The paper's figures as functions ``(data, ax=None) -> Figure``; the caller saves them.

Every function draws on ``ax`` when given (one Axes, or a sequence of the Axes the figure
needs) and otherwise on a new :class:`matplotlib.figure.Figure` that is not registered with
pyplot (so nothing needs closing and no global state changes). Angles and errors are drawn
in the trial's metrics ``units`` (``deg`` or ``rad``); the stored series are in rad.

Long series are drawn with at most :data:`MAX_POINTS` vertices per line: each bucket of
samples keeps its minimum and maximum, so the envelope of a chattering control signal is
kept (see :func:`decimate`). Histograms use every sample.

Examples
--------
>>> from scararepro.core.saturation import SATURATIONS
>>> fig = fig_saturations(SATURATIONS)
>>> [line.get_label() for line in fig.axes[0].get_lines()]
['sat', 'tanh', 'sin_atan']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

#: Largest number of vertices drawn per line (min/max decimation above it).
MAX_POINTS = 4000
#: Bins of the error histograms (Figs. 8, 13).
HIST_BINS = 60
#: Half-width of Fig. 2's abscissa, in units of the saturation's argument ``b2 r``.
SAT_X_RANGE = 4.0
#: Percentiles [%] of a histogram's samples that bound its x-range (tails counted apart).
HIST_PERCENTILES = (1.0, 99.0)
#: The range is narrowed further to Tukey's far-out fences, quartiles -+ this many IQRs:
#: an initial transient longer than 1 % of the run would otherwise still set the range.
HIST_FENCE_IQR = 3.0
#: Unit of the control actions u: the paper's "normalized command signals" (docs/model.md 2.3).
U_UNIT = "normalised command"
#: Unit of the compensation delta_hat (eq. 19), an acceleration-level mismatch (docs/model.md 2.1).
DELTA_UNIT = "rad/s²"

_RAD_TO = {"rad": 1.0, "deg": 180.0 / np.pi}
_REF_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.0}


@dataclass(frozen=True)
class Variant:
    """One trial's series, as a figure reads it.

    Attributes
    ----------
    trial : the trial's name, used as its label.
    series : columns of :data:`scararepro.core.scenario.SERIES_COLUMNS` (angles and errors in rad,
        tip positions in m); ``delta_hat1/2`` and ``x, y, x_ref, y_ref`` may be absent.
    units : ``"deg"`` or ``"rad"``, the unit in which angles and errors are drawn.
    status : ``"ok"`` or ``"diverged"``.
    diverged_at : time of divergence [s], if any.
    source : ``"sim"`` or ``"log"``.
    saturation, controller : its ``saturation.kind`` and ``controller.kind`` (the colour and
        line style come from them, :func:`variant_style`).
    """

    trial: str
    series: pd.DataFrame
    units: str = "deg"
    status: str = "ok"
    diverged_at: float | None = None
    source: str = "sim"
    saturation: str | None = None
    controller: str | None = None

    @property
    def label(self) -> str:
        """Legend text: the name, marked when logged or diverged (mathtext-safe)."""
        s = self.trial
        if self.source != "sim":
            s += f" [{self.source}]"
        if self.status != "ok":
            at = f" at {self.diverged_at:g} s" if self.diverged_at is not None else ""
            s += f" (diverged{at})"
        return safe_text(s)

    @property
    def scale(self) -> float:
        """Factor from the stored rad to :attr:`units`."""
        return _RAD_TO[self.units]

    def col(self, name: str) -> np.ndarray:
        return self.series[name].to_numpy(dtype=float)


def safe_text(s: str) -> str:
    """Text that matplotlib draws literally: ``$`` escaped, no leading ``_``.

    >>> safe_text("_a$b")
    ' _a\\\\$b'
    """
    s = s.replace("$", r"\$")
    return " " + s if s.startswith("_") else s


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS):
    """Keep at most ``max_points`` samples: the min and max of each bucket, in time order.

    >>> t = np.arange(10.0); y = np.array([0, 5, 0, 0, 0, 0, -3, 0, 0, 0.0])
    >>> tt, yy = decimate(t, y, 4)
    >>> bool(len(tt) <= 4 and yy.max() == 5 and yy.min() == -3)
    True
    """
    n = len(t)
    if n <= max_points:
        return t, y
    buckets = max(1, max_points // 2)
    edges = np.linspace(0, n, buckets + 1).astype(int)
    keep = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if hi <= lo:
            continue
        seg = y[lo:hi]
        i, j = lo + int(np.argmin(seg)), lo + int(np.argmax(seg))
        keep.extend(sorted({i, j}))
    idx = np.asarray(keep)
    return t[idx], y[idx]


def _stride(n: int, max_points: int = MAX_POINTS) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / max_points))))


def _axes(ax, nrows: int, ncols: int, figsize: tuple[float, float], **kw) -> tuple[Figure, list]:
    """The figure and a flat list of ``nrows * ncols`` Axes (new ones if ``ax`` is None)."""
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        axs = fig.subplots(nrows, ncols, squeeze=False, **kw)
        return fig, list(np.asarray(axs).ravel())
    axs = [ax] if isinstance(ax, Axes) else list(np.asarray(ax, dtype=object).ravel())
    if len(axs) != nrows * ncols:
        raise ValueError(f"expected {nrows * ncols} Axes, got {len(axs)}")
    return axs[0].figure, axs


def _color(i: int) -> str:
    return f"C{i % 10}"


#: Colours of the two signals of the control figure (not a variant's colour).
SIGNAL_COLOURS = ("0.25", "C9")
#: Line styles, by position in a registry.
LINESTYLES = ("-", "--", "-.", ":")
#: Colour of each registered controller is ``C{CONTROLLER_COLOUR_OFFSET + position}``, after
#: the saturations' ``C{position}``, so that no colour means two variants.
CONTROLLER_COLOUR_OFFSET = 3


def variant_style(saturation: str | None = None, controller: str | None = None) -> dict:
    """Colour and line style of a variant, from its position in the registries.

    A saturation has colour ``C{position}`` and line style ``LINESTYLES[position]`` in
    every figure (Fig. 2, Figs. 9-13, the sweep plots); a controller (given alone) has
    ``C{3 + position}`` and its own line style. Unregistered names get grey.

    >>> variant_style("sin_atan"), variant_style(controller="grnn")
    ({'color': 'C2', 'linestyle': '-.'}, {'color': 'C4', 'linestyle': '--'})
    """
    from scararepro.core.controllers import CONTROLLERS
    from scararepro.core.saturation import SATURATIONS

    if saturation is not None:
        names = list(SATURATIONS)
        if saturation not in names:
            return {"color": "0.4", "linestyle": "-"}
        i = names.index(saturation)
        return {"color": _color(i), "linestyle": LINESTYLES[i % len(LINESTYLES)]}
    names = list(CONTROLLERS)
    if controller not in names:
        return {"color": "0.4", "linestyle": "-"}
    i = names.index(controller)
    return {
        "color": _color(CONTROLLER_COLOUR_OFFSET + i),
        "linestyle": LINESTYLES[i % len(LINESTYLES)],
    }


def styles(variants: Sequence[Variant]) -> list[dict]:
    """The style of each variant: by saturation where the saturations differ, else by
    controller where those differ, else by position."""
    sats = {v.saturation for v in variants}
    ctrls = {v.controller for v in variants}
    if len(sats) > 1 and None not in sats:
        return [variant_style(v.saturation) for v in variants]
    if len(ctrls) > 1 and None not in ctrls:
        return [variant_style(controller=v.controller) for v in variants]
    return [{"color": _color(i), "linestyle": "-"} for i in range(len(variants))]


def _legend_below(fig: Figure, axs: Sequence[Axes], ncols: int = 3) -> None:
    """One figure legend below the axes (outside every data area), from all of ``axs``."""
    handles, labels = [], []
    for a in axs:
        for h, lab in zip(*a.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(ncols, len(labels)),
                   frameon=False)  # fmt: skip


@dataclass(frozen=True)
class HistRange:
    """The x-range of one histogram and the samples it leaves out.

    Attributes
    ----------
    low, high : bounds of the drawn range, in the data's unit.
    below, above : samples below ``low`` and above ``high`` (not drawn).
    n : all samples.
    """

    low: float
    high: float
    below: int
    above: int
    n: int


def hist_range(
    x: np.ndarray,
    percentiles: tuple[float, float] = HIST_PERCENTILES,
    fence_iqr: float = HIST_FENCE_IQR,
) -> HistRange:
    """A robust x-range of the finite samples of ``x``, and the tails outside it.

    The ``percentiles`` range, narrowed to ``[Q1 - k IQR, Q3 + k IQR]`` (``k = fence_iqr``)
    when the interquartile range is positive. A range of zero width (constant data) is
    widened by 1 % of the value (or by 1).

    >>> r = hist_range(np.r_[np.linspace(-1, 1, 98), -50.0, 50.0])
    >>> (r.below, r.above, r.n)
    (1, 1, 100)
    """
    a = np.asarray(x, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return HistRange(-1.0, 1.0, 0, 0, 0)
    lo, hi = (float(v) for v in np.percentile(a, percentiles))
    q1, q3 = (float(v) for v in np.percentile(a, (25.0, 75.0)))
    if q3 > q1:
        lo = max(lo, q1 - fence_iqr * (q3 - q1))
        hi = min(hi, q3 + fence_iqr * (q3 - q1))
    if hi <= lo:
        pad = 0.01 * abs(lo) or 1.0
        lo, hi = lo - pad, hi + pad
    return HistRange(lo, hi, int((a < lo).sum()), int((a > hi).sum()), int(a.size))


def fig_saturations(
    sats: Mapping[str, Callable[[np.ndarray], np.ndarray]], ax=None, x_range: float = SAT_X_RANGE
) -> Figure:
    """Fig. 2: the saturation functions ``s(x)`` on ``[-x_range, x_range]``, one line each."""
    fig, (a,) = _axes(ax, 1, 1, (5.5, 3.5))
    x = np.linspace(-x_range, x_range, 801)
    for name, fn in sats.items():
        a.plot(x, fn(x), label=safe_text(name), **variant_style(name))
    a.set_xlabel("x = b2 r [-]")
    a.set_ylabel("s(x) [-]")
    a.set_title("Saturation functions")
    a.grid(True, alpha=0.3)
    if ax is None:
        _legend_below(fig, [a])
    else:
        a.legend(loc="lower right")  # the lower right quadrant is empty: s is odd, increasing
    return fig


def fig_tip_path(variants: Sequence[Variant], ax=None, against: str | None = None) -> Figure:
    """Figs. 4, 9: Cartesian tip path ``(x, y)`` [m] of each variant and the reference.

    With ``against`` (the name of a variant, the table's ratio reference) a second panel
    draws, against time, each other variant's tip distance from the reference point
    ``d = ||p - p_ref||`` [mm] minus that of ``against`` (:func:`difference`): below zero,
    the variant's tip is nearer the reference than the base's.
    """
    base = _base(variants, against)
    if base is None:
        fig, (a,) = _axes(ax, 1, 1, (5.5, 5.0))
    else:
        fig, (a, d) = _axes(ax, 2, 1, (5.5, 7.2), height_ratios=(3.2, 1.4))
    for v, sty in zip(variants, styles(variants), strict=True):
        s = _stride(len(v.series))
        a.plot(v.col("x")[s], v.col("y")[s], linewidth=1.0, label=v.label, **sty)
    if variants:
        v = variants[0]
        s = _stride(len(v.series))
        a.plot(v.col("x_ref")[s], v.col("y_ref")[s], label="reference", **_REF_STYLE)
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("Tip path")
    a.grid(True, alpha=0.3)
    if base is not None:
        _difference_panel(d, variants, base, tip_distance_mm, f"d - d({base.trial}) [mm]")
        d.set_title(safe_text(f"Tip distance from the reference, minus {base.trial}'s"))
        d.set_xlabel("t [s]")
    _legend_below(fig, [a], ncols=2)
    return fig


def fig_joint_tracking(
    variants: Sequence[Variant], ax=None, joints: int = 2, against: str | None = None
) -> Figure:
    """Figs. 5, 10: ``q1``, ``q2`` (solid) per variant and the reference (dashed); one
    panel per joint (``joints`` of them: an n-joint arm's figure has n).

    With ``against`` (a variant's name) one more panel per joint, below them, draws each
    other variant's ``q_i - q_i`` of ``against`` [units] (:func:`difference`).
    """
    base = _base(variants, against)
    rows = joints if base is None else 2 * joints
    fig, axs = _axes(ax, rows, 1, (5.5, 2.5 * joints + (1.9 * joints if base else 0)),
                     sharex=True)  # fmt: skip
    units = variants[0].units if variants else "rad"
    for j, a in enumerate(axs[:joints]):
        for v, sty in zip(variants, styles(variants), strict=True):
            t, y = decimate(v.col("t"), v.col(f"q{j + 1}") * v.scale)
            a.plot(t, y, linewidth=1.0, label=v.label, **sty)
        if variants:
            v = variants[0]
            t, y = decimate(v.col("t"), v.col(f"q{j + 1}_ref") * v.scale)
            a.plot(t, y, label="reference", **_REF_STYLE)
        a.set_ylabel(f"q{j + 1} [{units}]")
        a.set_title(f"Joint q{j + 1}")
        a.grid(True, alpha=0.3)
    if base is not None:
        for j, a in enumerate(axs[joints:]):
            col = f"q{j + 1}"

            def joint(v: Variant, c: str = col) -> np.ndarray:
                return v.col(c) * v.scale

            _difference_panel(a, variants, base, joint, f"Δq{j + 1} [{units}]")
            a.set_title(safe_text(f"q{j + 1} minus q{j + 1} of {base.trial}"))
    axs[-1].set_xlabel("t [s]")
    _legend_below(fig, axs[:1], ncols=2)
    return fig


def fig_error_norm(
    variants: Sequence[Variant], ax=None, joints: int = 2, against: str | None = None
) -> Figure:
    """Figs. 6, 11: the error norm ``||e|| = sqrt(e1^2 + e2^2)`` (``+ ... + en^2`` on an
    n-joint arm) against time, per variant.

    With ``against`` (a variant's name, the table's ratio reference) two panels follow:
    each other variant's ``||e|| - ||e||`` of ``against`` [units], and its running IAE
    ratio ``IAE(t) / IAE_against(t)`` [-] (:func:`running_iae_ratio`), whose value at the
    end is the table's IAE ratio; the 2-3 % differences of Table 2 show there.
    """
    base = _base(variants, against)
    if base is None:
        fig, axs = _axes(ax, 1, 1, (5.5, 3.8))
    else:
        fig, axs = _axes(ax, 3, 1, (5.5, 7.6), sharex=True, height_ratios=(2.0, 1.3, 1.3))
    a = axs[0]
    units = variants[0].units if variants else "rad"
    for v, sty in zip(variants, styles(variants), strict=True):
        t, y = decimate(v.col("t"), error_norm_of(v, joints))
        a.plot(t, y, linewidth=1.0, label=v.label, **sty)
    a.set_ylabel(f"||e|| [{units}]")
    a.set_title("Error norm")
    a.grid(True, alpha=0.3)
    if base is not None:

        def norm(v: Variant) -> np.ndarray:
            return error_norm_of(v, joints)

        _difference_panel(axs[1], variants, base, norm, f"Δ||e|| [{units}]")
        axs[1].set_title(safe_text(f"||e|| minus ||e|| of {base.trial}"))
        r = axs[2]
        for v, sty in zip(variants, styles(variants), strict=True):
            if v is base:
                continue
            t, y = running_iae_ratio(v, base, joints)
            t, y = decimate(t, y)
            r.plot(t, y, linewidth=1.0, label=v.label, **sty)
        r.axhline(1.0, **_ZERO_STYLE)
        r.set_ylabel("IAE(t) ratio [-]")
        r.set_title(safe_text(f"Running IAE(t) / IAE(t) of {base.trial}"))
        r.grid(True, alpha=0.3)
        _robust_ylim(r, [np.asarray(ln.get_ydata(), float) for ln in r.get_lines()[:-1]])
    axs[-1].set_xlabel("t [s]")
    _legend_below(fig, axs[:1], ncols=2)
    return fig


# ------------------------------------------------------------------ differences to a base
#: Style of the zero (or one) line of a difference (or ratio) panel.
_ZERO_STYLE: dict[str, Any] = {"color": "black", "linewidth": 0.8, "linestyle": "-",
                               "zorder": 1.5}  # fmt: skip
#: A running ratio is drawn from the first sample at which the base's running IAE exceeds
#: this fraction of its final value (before, both integrals are ~0 and the ratio is noise).
RATIO_START_FRACTION = 1e-3
#: Percentiles [%] of a difference panel's samples that set its y-range (a few samples
#: of the initial transient would otherwise flatten the rest of the run to a line).
DIFF_PERCENTILES = (0.5, 99.5)


def _base(variants: Sequence[Variant], against: str | None) -> Variant | None:
    """The variant named ``against`` if it finished and there is another to compare."""
    if against is None or len(variants) < 2:
        return None
    return next((v for v in variants if v.trial == against and v.status == "ok"), None)


def error_norm_of(v: Variant, joints: int = 2) -> np.ndarray:
    """``||e||`` of a variant per sample, in its units."""
    if joints == 2:
        return np.hypot(v.col("e1"), v.col("e2")) * v.scale
    return np.sqrt(sum(v.col(f"e{j}") ** 2 for j in range(1, joints + 1))) * v.scale


def tip_distance_mm(v: Variant) -> np.ndarray:
    """Distance of the tip from the reference point at the same time [mm]."""
    return 1000.0 * np.hypot(v.col("x") - v.col("x_ref"), v.col("y") - v.col("y_ref"))


def difference(
    v: Variant, base: Variant, f: Callable[[Variant], np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, f(v)(t) - f(base)(t))`` on ``v``'s samples within ``base``'s time span.

    On one time grid (the trials of one experiment) the samples are subtracted as they
    are; otherwise ``f(base)`` is interpolated linearly onto ``v``'s times (a log at
    100 Hz against its 1 kHz twin).

    >>> import pandas as pd
    >>> a = Variant("a", pd.DataFrame({"t": [0.0, 1.0, 2.0], "q1": [1.0, 2.0, 3.0]}))
    >>> b = Variant("b", pd.DataFrame({"t": [0.0, 2.0], "q1": [0.0, 2.0]}))
    >>> difference(a, b, lambda v: v.col("q1"))[1].tolist()
    [1.0, 1.0, 1.0]
    """
    t, tb = v.col("t"), base.col("t")
    y, yb = f(v), f(base)
    if len(t) == len(tb) and np.array_equal(t, tb):
        return t, y - yb
    keep = (t >= tb[0]) & (t <= tb[-1])
    return t[keep], y[keep] - np.interp(t[keep], tb, yb)


def running_iae_ratio(v: Variant, base: Variant, joints: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``(t, IAE_v(t) / IAE_base(t))`` (:func:`scararepro.core.metrics.running_iae`).

    Drawn from where the base's running IAE first exceeds :data:`RATIO_START_FRACTION` of
    its final value. On one time grid the last value is the ratio of the two trials' IAE.
    """
    from scararepro.core.metrics import running_iae

    cols = [f"e{j}" for j in range(1, joints + 1)]

    def run(x: Variant) -> np.ndarray:
        return running_iae(x.col("t"), np.column_stack([x.col(c) for c in cols]))

    t, tb = v.col("t"), base.col("t")
    iv, ib = run(v), run(base)
    if not (len(t) == len(tb) and np.array_equal(t, tb)):
        keep = (t >= tb[0]) & (t <= tb[-1])
        t, iv, ib = t[keep], iv[keep], np.interp(t[keep], tb, ib)
    start = ib > RATIO_START_FRACTION * (ib[-1] if len(ib) else 0.0)
    if not np.any(start):
        return t[:0], iv[:0]
    k = int(np.argmax(start))
    return t[k:], iv[k:] / ib[k:]


def _robust_ylim(a: Axes, ys: Sequence[np.ndarray]) -> None:
    """Bound ``a``'s y-range by :data:`DIFF_PERCENTILES` of the drawn samples (and 0/1)."""
    vals = np.concatenate([np.asarray(y, float) for y in ys]) if ys else np.zeros(0)
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return
    lo, hi = (float(x) for x in np.percentile(vals, DIFF_PERCENTILES))
    ref = [ln for ln in a.get_lines() if str(ln.get_label()).startswith("_")]
    for ln in ref:  # the zero/one line stays in view
        y0 = float(np.asarray(ln.get_ydata(), float)[0])
        lo, hi = min(lo, y0), max(hi, y0)
    pad = 0.08 * (hi - lo) or 0.01 * abs(hi) or 1e-12
    a.set_ylim(lo - pad, hi + pad)


def _difference_panel(
    a: Axes, variants: Sequence[Variant], base: Variant,
    f: Callable[[Variant], np.ndarray], ylabel: str,
) -> None:  # fmt: skip
    """Each variant other than ``base``: ``f(v) - f(base)`` against time, and a zero line."""
    for v, sty in zip(variants, styles(variants), strict=True):
        if v is base:
            continue
        t, y = difference(v, base, f)
        t, y = decimate(t, y)
        a.plot(t, y, linewidth=1.0, label=v.label, **sty)
    a.axhline(0.0, **_ZERO_STYLE)
    a.set_ylabel(ylabel)
    a.grid(True, alpha=0.3)
    _robust_ylim(a, [np.asarray(ln.get_ydata(), float) for ln in a.get_lines()[:-1]])


def fig_control(variant: Variant, ax=None) -> Figure:
    """Figs. 7, 12: control actions ``u1``, ``u2`` and the neural compensation ``delta_hat``.

    One panel per joint: ``u_i`` [:data:`U_UNIT`] on the left axis and, when the series has
    it, ``delta_hat_i`` [:data:`DELTA_UNIT`] on a twin right axis (the two are different
    quantities). The legend sits below the panels.
    """
    fig, axs = _axes(ax, 2, 1, (5.5, 5.0), sharex=True)
    drawn: list[Axes] = []
    for j, a in enumerate(axs):
        i = j + 1
        t, u = decimate(variant.col("t"), variant.col(f"u{i}"))
        a.plot(t, u, color=SIGNAL_COLOURS[0], linewidth=0.8, label="u_i (left axis)")
        a.set_ylabel(f"u{i} [{U_UNIT}]", color=SIGNAL_COLOURS[0])
        drawn.append(a)
        if f"delta_hat{i}" in variant.series:
            b = a.twinx()
            t, d = decimate(variant.col("t"), variant.col(f"delta_hat{i}"))
            b.plot(t, d, color=SIGNAL_COLOURS[1], linewidth=1.0, label="delta_hat_i (right axis)")
            b.set_ylabel(f"delta_hat{i} [{DELTA_UNIT}]", color=SIGNAL_COLOURS[1])
            drawn.append(b)
        a.set_title(f"Joint {i}: {variant.label}")
        a.grid(True, alpha=0.3)
    axs[-1].set_xlabel("t [s]")
    _legend_below(fig, drawn, ncols=2)
    return fig


def fig_error_hist(variants: Sequence[Variant], ax=None, bins: int = HIST_BINS) -> Figure:
    """Figs. 8, 13: histograms of ``e1`` and ``e2`` over the whole run, variant x joint grid.

    Each panel spans a robust range of its samples (:func:`hist_range`: the
    :data:`HIST_PERCENTILES` range within Tukey's far-out fences),
    so that a large initial error does not squeeze the distribution into one bin; the
    samples outside are not drawn (:func:`hist_tails` counts them, for the caption).
    """
    n = max(1, len(variants))
    fig, axs = _axes(ax, n, 2, (5.5, 2.0 * n + 0.6))
    colours = [sty["color"] for sty in styles(variants)]
    for r, v in enumerate(variants):
        for j in range(2):
            a = axs[2 * r + j]
            e = v.col(f"e{j + 1}") * v.scale
            hr = hist_range(e)
            a.hist(e, bins=bins, range=(hr.low, hr.high), histtype="stepfilled",
                   color=colours[r], alpha=0.8)  # fmt: skip
            a.set_xlim(hr.low, hr.high)
            a.set_title(f"{v.label}: e{j + 1}")
            a.set_xlabel(f"e{j + 1} [{v.units}]")
            a.set_ylabel("samples [count]")
            a.grid(True, alpha=0.3)
    return fig


def hist_tails(variants: Sequence[Variant]) -> list[tuple[str, str, HistRange]]:
    """``(trial, "e1" | "e2", range)`` of every panel of :func:`fig_error_hist`."""
    return [
        (v.trial, f"e{j}", hist_range(v.col(f"e{j}") * v.scale)) for v in variants for j in (1, 2)
    ]


#: Styles of a logged trial and of its simulation twin in :func:`fig_log_vs_sim` (the twin
#: takes its variant's colour from the registries; the log is drawn black and dashed).
LOG_STYLE = {"color": "black", "linestyle": "--"}


def fig_log_vs_sim(log: Variant, sim: Variant, ax=None) -> Figure:
    """A logged trial over its simulation twin: ``q``, ``e`` and ``u`` of both, and each
    difference ``log - twin``; one column per joint, six rows (q, Δq, e, Δe, u, Δu).

    Angles and errors in the log's units, u in :data:`U_UNIT`. The twin is interpolated
    linearly onto the log's sample times for the differences (:func:`difference`), over
    the time both cover.
    """
    fig, axs = _axes(ax, 6, 2, (5.5, 10.0), sharex=True)
    twin_style = styles([sim])[0] if sim.saturation is None else variant_style(sim.saturation)
    scale = log.scale

    def getter(col: str, k: float):
        return lambda v: v.col(col) * k

    rows = (
        ("q", f"[{log.units}]", scale),
        ("e", f"[{log.units}]", scale),
        ("u", "[norm.]", 1.0),
    )
    for j in range(2):
        for r, (name, unit, k) in enumerate(rows):
            col = f"{name}{j + 1}"
            a, d = axs[2 * (2 * r) + j], axs[2 * (2 * r + 1) + j]
            for v, sty, lw in ((sim, twin_style, 1.0), (log, LOG_STYLE, 1.0)):
                t, y = decimate(v.col("t"), v.col(col) * k)
                a.plot(t, y, linewidth=lw, label=v.label, **sty)
            a.set_ylabel(f"{col} {unit}")
            a.set_title(f"{col}")
            a.grid(True, alpha=0.3)
            t, y = difference(log, sim, getter(col, k))
            t, y = decimate(t, y)
            d.plot(t, y, color="C7", linewidth=1.0, label="log - twin")
            d.axhline(0.0, **_ZERO_STYLE)
            d.set_ylabel(f"Δ{col} {unit}")
            d.set_title(f"{col} log - twin")
            d.grid(True, alpha=0.3)
            _robust_ylim(d, [np.asarray(d.get_lines()[0].get_ydata(), float)])
    axs[-2].set_xlabel("t [s]")
    axs[-1].set_xlabel("t [s]")
    _legend_below(fig, [axs[0], axs[2]], ncols=3)
    return fig


@dataclass(frozen=True)
class RatioRow:
    """One plant of the hardware study, as :func:`fig_hardware_ratios` draws it.

    Attributes
    ----------
    label : the plant (the study point's notes).
    ratios : per saturation (``sat``, ``tanh``), ``(mean, low, high)`` of its paired IAE
        ratio to sin(atan) with the interval bounds (NaN bounds: no interval).
    verdict : the plant gives a verdict (no lost trial, at least two pairs).
    """

    label: str
    ratios: Mapping[str, tuple[float, float, float]]
    verdict: bool = True


def hardware_ratio_range(
    rows: Sequence[RatioRow], paper: Mapping[str, float]
) -> tuple[float, float]:
    """The x-range of :func:`fig_hardware_ratios`: every interval and mean of the plants with
    a verdict, the paper's ratios and 1, padded by 8 %; a plant without a verdict (tracking
    lost: ratios far from 1) would otherwise squeeze the rest. Markers outside it are drawn
    as triangles at its edge.

    >>> r = [RatioRow("a", {"sat": (1.02, 1.01, 1.03)}),
    ...      RatioRow("b", {"sat": (9.0, 8, 10)}, False)]
    >>> [round(x, 4) for x in hardware_ratio_range(r, {"sat": 1.091})]
    [0.9927, 1.0983]
    """
    vals = [1.0, *paper.values()]
    for r in rows:
        if r.verdict:
            vals += [v for tr in r.ratios.values() for v in tr if np.isfinite(v)]
    lo, hi = min(vals), max(vals)
    pad = 0.08 * (hi - lo) or 0.01
    return lo - pad, hi + pad


def fig_hardware_ratios(
    rows: Sequence[RatioRow], paper: Mapping[str, float], base: str = "sin_atan", ax=None
) -> Figure:
    """The hardware study: each plant's paired IAE ratios ``IAE(s) / IAE(base)`` [-] with
    their intervals, one marker per saturation ``s`` (its registry colour), the paper's
    ratios as vertical lines of the same colour (``paper``: by saturation) and 1 in black.

    Plants without a verdict (tracking lost, or fewer than two pairs) are drawn hollow.
    """
    n = max(1, len(rows))
    fig, (a,) = _axes(ax, 1, 1, (5.5, 1.8 + 0.24 * n))
    sats = list(paper)
    offs = np.linspace(-0.18, 0.18, len(sats)) if len(sats) > 1 else np.zeros(1)
    y = np.arange(len(rows))[::-1].astype(float)
    x_lo, x_hi = hardware_ratio_range(rows, paper)
    for s_name, off in zip(sats, offs, strict=True):
        sty = variant_style(s_name)
        for yi, r in zip(y, rows, strict=True):
            m, lo, hi = r.ratios.get(s_name, (np.nan, np.nan, np.nan))
            if not np.isfinite(m):
                continue
            face = sty["color"] if r.verdict else "white"
            if m < x_lo or m > x_hi:  # outside the range: a triangle at the edge
                a.plot([x_lo if m < x_lo else x_hi], [yi + off], linestyle="none",
                       marker="<" if m < x_lo else ">", markersize=6, color=sty["color"],
                       markerfacecolor=face, clip_on=False)  # fmt: skip
                continue
            if np.isfinite(lo) and np.isfinite(hi):
                a.plot([max(lo, x_lo), min(hi, x_hi)], [yi + off, yi + off],
                       color=sty["color"], linewidth=1.4)  # fmt: skip
            a.plot([m], [yi + off], marker="o", markersize=4.5, linestyle="none",
                   color=sty["color"], markerfacecolor=face)  # fmt: skip
        a.axvline(paper[s_name], color=sty["color"], linestyle=sty["linestyle"], linewidth=1.2,
                  label=safe_text(f"{s_name} / {base}: paper {paper[s_name]:.3f}"))  # fmt: skip
        a.plot([], [], marker="o", linestyle="-", color=sty["color"],
               label=safe_text(f"{s_name} / {base}: ours, 95 % interval"))  # fmt: skip
    a.axvline(1.0, color="black", linewidth=0.8, zorder=1.5)
    a.set_yticks(y, [safe_text(r.label) for r in rows])
    a.set_xlim(x_lo, x_hi)
    a.set_ylim(-0.7, len(rows) - 0.3)
    a.set_xlabel(f"IAE / IAE({base}) [-]")
    a.set_ylabel("plant")
    a.set_title("Hardware study: paired IAE ratios per plant")
    a.grid(True, axis="x", alpha=0.3)
    _legend_below(fig, [a], ncols=2)
    return fig
