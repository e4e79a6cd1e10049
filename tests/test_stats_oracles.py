"""stats.py against independent values: scipy.stats' own tests, definitions written out
here, n = 2 and zero-spread samples, and the degrees of freedom of TOST."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as st

from scararepro.core.stats import cohen_dz, holm, mean_ci, paired_test, tost_p

# Same formulas evaluated by another route (scipy's t distribution vs ours): agreement to
# ~1e-15 relative; 1e-12 allows for the ppf/sf root-finding differing in the last bits.
REL = 1e-12


@pytest.mark.parametrize("level", [0.9, 0.95, 0.99])
@pytest.mark.parametrize("x", [[1.0, 4.0], [2.0, 3.5, 9.0], [-1.0, 0.5, 0.25, 3.0, 7.0]])
def test_mean_ci_equals_scipy_t_interval_including_n_2(x, level):
    ci = mean_ci(x, level)
    a = np.asarray(x)
    lo, hi = st.t.interval(level, len(a) - 1, loc=a.mean(), scale=st.sem(a))
    assert ci.low == pytest.approx(lo, rel=REL) and ci.high == pytest.approx(hi, rel=REL)
    assert ci.sd == pytest.approx(a.std(ddof=1), rel=REL) and ci.n == len(a)
    assert ci.half_width == pytest.approx((hi - lo) / 2, rel=REL)


def test_mean_ci_n_2_by_hand():
    # x = (1, 4): mean 2.5, s = 3/sqrt(2), se = 1.5; t_{0.975, 1} = tan(pi (0.975 - 1/2))
    # (the t distribution with 1 df is Cauchy) = 12.7062...
    h = math.tan(math.pi * 0.475) * 1.5
    ci = mean_ci([1.0, 4.0])
    assert (ci.low, ci.high) == (pytest.approx(2.5 - h, rel=REL), pytest.approx(2.5 + h, rel=REL))


def test_mean_ci_zero_spread_is_a_point():
    ci = mean_ci([3.0, 3.0, 3.0])
    assert (ci.mean, ci.low, ci.high, ci.sd) == (3.0, 3.0, 3.0, 0.0)


def _tost_scipy(d, margin):
    """TOST as the max of two one-sided one-sample t-tests (scipy, df = n - 1)."""
    lo = st.ttest_1samp(d, -margin, alternative="greater").pvalue
    hi = st.ttest_1samp(d, margin, alternative="less").pvalue
    return max(lo, hi)


@pytest.mark.parametrize(
    "d",
    [[0.01, 0.03], [0.02, -0.01, 0.04], [0.06, 0.01, 0.02, 0.09], [-0.2, 0.1]],
)
@pytest.mark.parametrize("margin", [0.05, 0.1])
def test_tost_p_equals_two_one_sided_scipy_tests(d, margin):
    assert tost_p(d, margin) == pytest.approx(_tost_scipy(np.asarray(d), margin), rel=REL)


def test_tost_uses_n_minus_1_degrees_of_freedom():
    # n = 2: the df is 1 (Cauchy). d = (0, 0.02), margin 0.05: mean 0.01, se 0.01,
    # p = P(T_1 > (0.01 + 0.05)/0.01) = 1/2 - atan(6)/pi for the lower test, and the upper
    # test P(T_1 < (0.01 - 0.05)/0.01) = 1/2 - atan(4)/pi is the larger of the two.
    p = tost_p([0.0, 0.02], 0.05)
    assert p == pytest.approx(0.5 - math.atan(4.0) / math.pi, rel=REL)
    # with n + 1 = 3 df instead the p-value would be ~0.014, not 0.078
    assert abs(p - st.t.cdf(-4.0, 3)) > 0.05


def test_tost_zero_spread_is_exact():
    assert tost_p([0.01, 0.01, 0.01], 0.05) == 0.0
    assert tost_p([0.07, 0.07], 0.05) == 1.0
    assert tost_p([-0.07, -0.07], 0.05) == 1.0
    assert math.isnan(tost_p([0.01], 0.05))


@pytest.mark.parametrize(
    "pair",
    [
        ([1.0, 2.0], [1.5, 2.2]),
        ([3.0, 1.0, 2.0], [3.3, 1.4, 2.1]),
        ([10.0, 11.0, 9.0, 12.0, 10.5], [10.4, 10.9, 9.6, 12.8, 10.2]),
    ],
)
def test_paired_test_equals_scipy_including_n_2(pair):
    x, y = (np.asarray(v) for v in pair)
    r = paired_test(x, y)
    tt = st.ttest_rel(y, x)
    assert r.n == len(x)
    assert r.t == pytest.approx(tt.statistic, rel=REL) and r.p_t == pytest.approx(
        tt.pvalue, rel=REL
    )
    assert r.p_wilcoxon == pytest.approx(st.wilcoxon(y - x).pvalue, rel=REL)
    d = y - x
    lo, hi = st.t.interval(0.95, len(d) - 1, loc=d.mean(), scale=st.sem(d))
    assert (r.diff_low, r.diff_high) == (pytest.approx(lo, rel=REL), pytest.approx(hi, rel=REL))
    assert r.d_z == pytest.approx(d.mean() / d.std(ddof=1), rel=REL)
    assert r.p_tost == pytest.approx(_tost_scipy(y / x - 1, 0.05), rel=REL)
    assert r.mean_x == pytest.approx(x.mean()) and r.mean_y == pytest.approx(y.mean())


def test_paired_test_zero_spread_branches():
    # relative difference exactly 0.1 on every pair: zero spread, outside the 5 % margin
    r = paired_test([1.0, 2.0, 4.0], [1.1, 2.2, 4.4])
    assert r.rel_mean == pytest.approx(0.1, rel=1e-12) and r.p_tost == 1.0
    assert r.p_t == pytest.approx(st.ttest_rel([1.1, 2.2, 4.4], [1.0, 2.0, 4.0]).pvalue, rel=REL)
    # constant non-zero difference d = -0.5: t = -inf and p_t = 0, the limit of scipy's
    # p as the spread goes to 0 (checked on a spread of 1e-9)
    c = paired_test([1.0, 2.0, 4.0], [0.5, 1.5, 3.5])
    assert c.t == -math.inf and c.p_t == 0.0 and math.isnan(c.d_z)
    assert c.p_wilcoxon == pytest.approx(st.wilcoxon([-0.5, -0.5, -0.5]).pvalue, rel=REL)
    assert st.ttest_rel([0.5, 1.5 + 1e-9, 3.5], [1.0, 2.0, 4.0]).pvalue < 1e-6
    # relative difference within 1e-3 and zero spread: exactly equivalent
    e = paired_test([1.0, 2.0], [1.001, 2.002])
    assert e.p_tost == 0.0 and e.equivalent


def test_paired_test_n_1_is_all_nan():
    r = paired_test([1.0], [2.0])
    assert math.isnan(r.t) and math.isnan(r.p_t) and math.isnan(r.diff_low)


@pytest.mark.parametrize("d", [[0.3, 0.5], [1.0, -2.0, 4.0], [0.1, 0.2, 0.2, 0.4, 0.0]])
def test_cohen_dz_is_mean_over_sample_sd(d):
    a = np.asarray(d)
    sd = math.sqrt(sum((v - a.mean()) ** 2 for v in a) / (len(a) - 1))  # ddof = 1 by hand
    assert cohen_dz(d) == pytest.approx(a.mean() / sd, rel=REL)
    # d_z is the one-sample t statistic over sqrt(n)
    assert cohen_dz(d) == pytest.approx(st.ttest_1samp(a, 0.0).statistic / math.sqrt(len(a)))


def _holm_by_definition(p):
    """Holm (1979): adj_(i) = max_{j <= i} min(1, (m - j + 1) p_(j)), ranks from 1."""
    p = np.asarray(p, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adj = np.empty(m)
    for i in range(m):
        adj[order[i]] = max(min(1.0, (m - j) * p[order[j]]) for j in range(i + 1))
    return adj


@pytest.mark.parametrize("seed", range(5))
def test_holm_equals_its_definition(seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 0.3, size=int(rng.integers(1, 9)))
    np.testing.assert_allclose(holm(p.tolist()), _holm_by_definition(p), rtol=1e-15)


def test_holm_single_and_ties():
    assert holm([0.2]) == [0.2]  # a family of one is not adjusted
    # ties: 3 * 0.01 and 2 * 0.01, the second carried up to 0.03 by the monotone max
    assert holm([0.01, 0.01, 0.5]) == pytest.approx([0.03, 0.03, 0.5])
