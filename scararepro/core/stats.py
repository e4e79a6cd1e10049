"""Pure statistics for sweeps: t-intervals, paired tests, effect sizes, Holm, equivalence.

Everything here is a function of arrays (or of a tidy DataFrame) and returns plain values;
nothing is read or written. Tests and intervals come from ``scipy.stats``.

Rule used for "similar accuracy" (:func:`paired_test`, ``equivalent``): two variants run on
the same seeds are *similar* when the per-pair relative difference ``y_i / x_i - 1`` is
shown to lie within ``+-margin`` (default 5 %) by two one-sided t-tests (TOST) at level
``alpha = 0.05``, i.e. when the 90 % t-interval of its mean lies inside ``(-margin, +margin)``.

Examples
--------
>>> ci = mean_ci([1.0, 2.0, 3.0])
>>> round(ci.mean, 6), round(ci.low, 4), round(ci.high, 4)
(2.0, -0.4841, 4.4841)
>>> [round(p, 3) for p in holm([0.01, 0.04, 0.03, 0.005])]
[0.03, 0.06, 0.06, 0.02]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import combinations

import numpy as np
from scipy import stats as st

#: Equivalence margin on the relative paired difference (fraction, 0.05 = 5 %).
EQUIVALENCE_MARGIN = 0.05
#: Level of the two one-sided tests (TOST): equivalent iff the 1 - 2 alpha CI is inside.
EQUIVALENCE_ALPHA = 0.05


@dataclass(frozen=True)
class MeanCI:
    """Sample mean with a two-sided t-interval at ``level`` (``nan`` bounds if n < 2)."""

    mean: float
    low: float
    high: float
    n: int
    sd: float
    level: float

    @property
    def half_width(self) -> float:
        return 0.5 * (self.high - self.low)


def mean_ci(x: Sequence[float] | np.ndarray, level: float = 0.95) -> MeanCI:
    """Mean of ``x`` and its t-interval ``mean +- t_{(1+level)/2, n-1} s / sqrt(n)``."""
    a = np.asarray(x, dtype=float)
    n = int(a.size)
    if n == 0:
        nan = float("nan")
        return MeanCI(nan, nan, nan, 0, nan, level)
    m = float(a.mean())
    if n < 2:
        return MeanCI(m, float("nan"), float("nan"), 1, float("nan"), level)
    # Far from 1 in magnitude, the standard deviation on values scaled to at most 1: the
    # squares of differences of about 1e-200 underflow to 0 unscaled (sd = 0, a zero-width
    # interval around values that do differ), those of 1e200 overflow. Near 1 it is numpy's
    # own, to the last bit.
    scale = float(np.max(np.abs(a)))
    if math.isfinite(scale) and (0.0 < scale < 1e-100 or scale > 1e100):
        sd = float((a / scale).std(ddof=1)) * scale
    else:
        sd = float(a.std(ddof=1))
    h = float(st.t.ppf(0.5 + level / 2.0, n - 1)) * sd / math.sqrt(n)
    return MeanCI(m, m - h, m + h, n, sd, level)


#: Resamples of :func:`bootstrap_mean_ci` and the seed of its generator (deterministic).
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
#: How :func:`bootstrap_mean_ci` is named in captions.
BOOTSTRAP_METHOD = (
    f"bootstrap percentile interval of the mean ({BOOTSTRAP_RESAMPLES} resamples, "
    f"seed {BOOTSTRAP_SEED})"
)


def bootstrap_mean_ci(
    x: Sequence[float] | np.ndarray,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> MeanCI:
    """Mean of ``x`` and its bootstrap percentile interval (``nan`` bounds if n < 2).

    The bounds are quantiles of means of resamples of ``x``, so they lie within
    ``[min(x), max(x)]``: an interval for a quantity that cannot be negative (IAE, ITAE)
    never goes below 0, unlike the t-interval of :func:`mean_ci`. Deterministic: the
    generator is seeded with ``seed``.

    >>> ci = bootstrap_mean_ci([0.1, 0.2, 0.1, 40.0])
    >>> bool(0.0 <= ci.low <= ci.mean <= ci.high <= 40.0)
    True
    """
    a = np.asarray(x, dtype=float)
    n = int(a.size)
    t = mean_ci(a, level)
    if n < 2:
        return t
    rng = np.random.default_rng(seed)
    means = a[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    lo, hi = np.quantile(means, [0.5 - level / 2.0, 0.5 + level / 2.0])
    return MeanCI(t.mean, float(lo), float(hi), n, t.sd, level)


def _unit_scaled(d: np.ndarray) -> np.ndarray:
    """``d`` (non-empty) times the power of two that brings ``max |d|`` into ``[0.5, 1)``.

    Exact (a power of two), so a scale-free statistic of the differences (``t``, ``d_z``,
    signed ranks) is the same number, but the squares of tiny differences (1e-200) do not
    underflow to a zero spread, nor those of huge ones overflow. All zero, inf or nan leave
    ``d`` as it is (``frexp`` gives them the exponent 0).
    """
    return np.ldexp(d, -math.frexp(float(np.max(np.abs(d))))[1])


def cohen_dz(d: Sequence[float] | np.ndarray) -> float:
    """Cohen's ``d_z = mean(d) / sd(d)`` of paired differences (``nan`` if n < 2 or every
    difference is the same: no spread)."""
    a = np.asarray(d, dtype=float)
    if a.size == 0 or a.min() == a.max():  # n < 2, or n >= 2 without spread
        return float("nan")
    a = _unit_scaled(a)
    return float(a.mean()) / float(a.std(ddof=1))


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm step-down adjusted p-values (family-wise error), in the input order.

    ``nan`` entries are kept as ``nan`` and do not count towards the family size.
    """
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(~np.isnan(p))
    m = idx.size
    if m == 0:
        return out.tolist()
    order = idx[np.argsort(p[idx], kind="stable")]
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def tost_p(d: Sequence[float] | np.ndarray, margin: float) -> float:
    """p-value of two one-sided t-tests of ``-margin < mean(d) < margin`` (max of the two).

    With zero spread the answer is exact: 0 if ``|mean| < margin`` else 1.
    """
    a = np.asarray(d, dtype=float)
    n = a.size
    if n < 2:
        return float("nan")
    m = float(a.mean())
    se = float(a.std(ddof=1)) / math.sqrt(n)
    if se == 0.0:
        return 0.0 if abs(m) < margin else 1.0
    p_low = float(st.t.sf((m + margin) / se, n - 1))  # H0: mean <= -margin
    p_high = float(st.t.cdf((m - margin) / se, n - 1))  # H0: mean >= +margin
    return max(p_low, p_high)


@dataclass(frozen=True)
class PairedTest:
    """``y`` against ``x`` on the same pairs (differences ``d = y - x``)."""

    n: int
    mean_x: float
    mean_y: float
    mean_diff: float
    diff_low: float
    diff_high: float
    t: float
    p_t: float
    p_wilcoxon: float
    d_z: float
    rel_mean: float
    rel_low: float
    rel_high: float
    p_tost: float
    margin: float

    @property
    def equivalent(self) -> bool:
        """The "similar accuracy" rule: TOST on the relative difference at alpha = 0.05."""
        return bool(self.p_tost < EQUIVALENCE_ALPHA)

    def as_dict(self) -> dict:
        return {**asdict(self), "equivalent": self.equivalent}


def paired_test(
    x: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    *,
    level: float = 0.95,
    margin: float = EQUIVALENCE_MARGIN,
) -> PairedTest:
    """Paired t-test and Wilcoxon signed-rank of ``y - x``, ``d_z``, and TOST on ``y/x - 1``.

    ``x`` and ``y`` are aligned pairs (same seeds). The relative difference needs ``x > 0``
    (errors such as IAE); pairs with ``x <= 0`` are left out of the relative part only.
    Identical samples give ``p_t = p_wilcoxon = 1``.

    Differences without spread are decided exactly, not by a computed ``sd > 0``: all zero
    (no effect) is ``t = 0, p_t = 1``; every pair the same non-zero difference (the same
    sign on every pair, nothing to tell it from) is ``t = +-inf`` with the sign of the
    difference, ``p_t = 0``, the limit of the t-test as the spread goes to 0. Otherwise the
    t-test runs on the differences scaled by a power of two (:func:`_unit_scaled`), the same
    ``t`` as ``scipy.stats.ttest_rel``, so that differences such as ``(1e-200, -1e-200)``,
    whose squares underflow, are a zero mean with a spread (``t = 0``, ``p_t = 1``).
    """
    a = np.asarray(x, dtype=float)
    b = np.asarray(y, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples need equal 1-d shapes, got {a.shape} and {b.shape}")
    d = b - a
    n = int(d.size)
    ci = mean_ci(d, level)
    if n >= 2 and np.any(d != 0):
        ds = _unit_scaled(d)
        if d.min() != d.max():  # a spread: ttest_rel(b, a) is the one-sample test of d
            tt = st.ttest_1samp(ds, 0.0)
            t, p_t = float(tt.statistic), float(tt.pvalue)
        else:  # the same non-zero difference on every pair: infinitely significant
            t, p_t = math.copysign(math.inf, ci.mean), 0.0
        p_w = float(st.wilcoxon(ds).pvalue)
    elif n >= 2:
        t, p_t, p_w = 0.0, 1.0, 1.0
    else:
        t = p_t = p_w = float("nan")
    pos = a > 0
    rel = b[pos] / a[pos] - 1.0
    rci = mean_ci(rel, level)
    return PairedTest(
        n=n, mean_x=float(a.mean()) if n else math.nan, mean_y=float(b.mean()) if n else math.nan,
        mean_diff=ci.mean, diff_low=ci.low, diff_high=ci.high, t=t, p_t=p_t, p_wilcoxon=p_w,
        d_z=cohen_dz(d), rel_mean=rci.mean, rel_low=rci.low, rel_high=rci.high,
        p_tost=tost_p(rel, margin), margin=margin,
    )  # fmt: skip


@dataclass(frozen=True)
class Comparison:
    """One pair of levels ``a`` vs ``b`` of a factor, with Holm-adjusted p-values."""

    a: str
    b: str
    test: PairedTest
    p_t_holm: float
    p_wilcoxon_holm: float


def paired_frame(df, factor: str, value: str, pair_on: Sequence[str]):
    """Wide table: one row per pairing key (``pair_on``), one column per level of ``factor``.

    Rows where some level is missing are dropped (a diverged trial removes its pair).
    """
    wide = df.pivot_table(index=list(pair_on), columns=factor, values=value, aggfunc="first")
    return wide.dropna(axis=0, how="any")


def pairwise(
    df, factor: str, value: str, pair_on: Sequence[str], *, margin: float = EQUIVALENCE_MARGIN
) -> list[Comparison]:
    """All pairwise paired comparisons of the levels of ``factor`` (Holm over the family).

    ``df`` is tidy (one row per trial); ``pair_on`` are the columns that identify a pair
    (the seed and every other swept key). Levels are compared in sorted order, ``b - a``.
    """
    wide = paired_frame(df, factor, value, pair_on)
    levels = sorted(wide.columns, key=str)
    tests = [
        (str(a), str(b), paired_test(wide[a].to_numpy(), wide[b].to_numpy(), margin=margin))
        for a, b in combinations(levels, 2)
    ]
    ht = holm([t.p_t for _, _, t in tests])
    hw = holm([t.p_wilcoxon for _, _, t in tests])
    return [Comparison(a, b, t, ht[i], hw[i]) for i, (a, b, t) in enumerate(tests)]
