"""stats.py against scipy.stats and hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst
from scipy import stats as st

from scararepro.core.stats import cohen_dz, holm, mean_ci, paired_test, pairwise, tost_p

RNG = np.random.default_rng(12345)


def test_mean_ci_matches_scipy_t_interval():
    x = RNG.normal(3.0, 0.7, 31)
    ci = mean_ci(x, 0.95)
    lo, hi = st.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=st.sem(x))
    # same formula, different evaluation order: agreement to a few ulps of the values
    assert ci.low == pytest.approx(lo, rel=1e-12) and ci.high == pytest.approx(hi, rel=1e-12)
    assert ci.n == 31 and ci.mean == pytest.approx(x.mean(), rel=1e-15)


def test_mean_ci_degenerate_sizes():
    assert math.isnan(mean_ci([]).mean)
    one = mean_ci([2.5])
    assert one.mean == 2.5 and math.isnan(one.low) and math.isnan(one.high)


@pytest.mark.parametrize("scale", [1e-200, 1.0, 1e200])
def test_mean_ci_scale_invariant(scale):
    # Unit: the values themselves. The sd of [1, 2, 3] is exactly 1; scaled by 1e-200 the
    # unscaled squares underflow (the sd came out 0 before the scaling), by 1e200 they
    # overflow. Both must give scale * 1 to a few ulps.
    ci = mean_ci(np.array([1.0, 2.0, 3.0]) * scale)
    assert ci.sd == pytest.approx(scale, rel=1e-14)
    assert ci.low < ci.mean < ci.high


def test_cohen_dz_known_value():
    # d = [1, 2, 3]: mean 2, sample sd 1 -> d_z = 2 exactly
    assert cohen_dz([1.0, 2.0, 3.0]) == pytest.approx(2.0, rel=1e-15)
    assert math.isnan(cohen_dz([1.0, 1.0]))


def test_paired_test_matches_scipy():
    x = RNG.normal(10.0, 1.0, 30)
    y = x * 1.02 + RNG.normal(0.0, 0.1, 30)
    r = paired_test(x, y)
    tt = st.ttest_rel(y, x)
    assert r.t == pytest.approx(tt.statistic, rel=1e-12)
    assert r.p_t == pytest.approx(tt.pvalue, rel=1e-12)
    assert r.p_wilcoxon == pytest.approx(st.wilcoxon(y - x).pvalue, rel=1e-12)
    d = y - x
    assert r.d_z == pytest.approx(d.mean() / d.std(ddof=1), rel=1e-12)
    rel = y / x - 1
    lo, hi = st.t.interval(0.95, 29, loc=rel.mean(), scale=st.sem(rel))
    assert (r.rel_low, r.rel_high) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    # a 2 % +- 0.1 systematic increase is well inside the 5 % margin: equivalent
    assert r.equivalent and r.p_t < 1e-6


def test_paired_test_identical_samples():
    x = [1.0, 2.0, 3.0, 4.0]
    r = paired_test(x, x)
    assert (r.p_t, r.p_wilcoxon, r.mean_diff, r.rel_mean) == (1.0, 1.0, 0.0, 0.0)
    assert r.equivalent  # zero difference, zero spread: exactly inside any margin


def test_paired_test_rejects_unpaired_shapes():
    with pytest.raises(ValueError, match="equal 1-d shapes"):
        paired_test([1.0, 2.0], [1.0])


def test_holm_known_values_and_nan():
    # sorted p: 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, 0.04*1 -> max(0.06, 0.04)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], rel=1e-12)
    out = holm([0.5, float("nan"), 0.01])
    assert out[0] == pytest.approx(0.5) and math.isnan(out[1]) and out[2] == pytest.approx(0.02)
    assert holm([0.9, 0.8]) == [1.0, 1.0]  # 2 * 0.8 capped at 1; monotone carries it to 0.9


@settings(max_examples=60, deadline=None)
@given(hst.lists(hst.floats(1e-6, 1.0), min_size=1, max_size=12))
def test_holm_properties(p):
    adj = holm(p)
    order = np.argsort(p, kind="stable")
    a = np.asarray(adj)[order]
    assert all(adj[i] >= p[i] - 1e-15 and adj[i] <= 1.0 for i in range(len(p)))
    assert np.all(np.diff(a) >= -1e-15)  # monotone in the raw p order


@settings(max_examples=60, deadline=None)
@given(hst.integers(0, 10_000), hst.floats(-0.08, 0.08), hst.floats(0.001, 0.1))
def test_tost_equals_the_90_percent_ci_rule(seed, shift, spread):
    d = np.random.default_rng(seed).normal(shift, spread, 20)
    p = tost_p(d, 0.05)
    lo, hi = st.t.interval(0.90, 19, loc=d.mean(), scale=st.sem(d))
    inside = -0.05 < lo and hi < 0.05
    margin_to_edge = min(abs(lo + 0.05), abs(hi - 0.05))
    if margin_to_edge > 1e-9:  # away from the boundary the two rules must agree exactly
        assert (p < 0.05) == inside


def test_pairwise_pairs_on_seed_regardless_of_row_order():
    seeds = np.arange(12)
    base = RNG.normal(5.0, 1.0, 12)  # a per-seed effect shared by the levels
    rows = []
    for lev, f in (("a", 1.0), ("b", 1.10), ("c", 1.001)):
        rows += [
            {"seed": int(s), "lev": lev, "IAE": float(b * f)}
            for s, b in zip(seeds, base, strict=True)
        ]
    df = pd.DataFrame(rows).sample(frac=1.0, random_state=3)  # shuffled
    comps = {(c.a, c.b): c for c in pairwise(df, "lev", "IAE", ["seed"])}
    assert set(comps) == {("a", "b"), ("a", "c"), ("b", "c")}
    ab = comps[("a", "b")].test
    assert ab.rel_mean == pytest.approx(0.10, rel=1e-9)  # y/x - 1 is exactly 10 % per pair
    assert not ab.equivalent and comps[("a", "c")].test.equivalent
    raw = [comps[k].test.p_t for k in sorted(comps)]
    assert [comps[k].p_t_holm for k in sorted(comps)] == pytest.approx(holm(raw))
