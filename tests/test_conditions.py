"""The unit of analysis, the tracking-lost rule and the practical-difference decision
(scararepro.core.conditions, scararepro.core.exclusion) against scipy and hand-made cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst
from scipy import stats as st

from scararepro.core.conditions import (
    DECISIONS,
    HIGHER,
    INCONCLUSIVE,
    LOWER,
    NO_PRACTICAL_DIFFERENCE,
    compare_levels,
    compare_pair,
    condition_means,
    practical_difference,
)
from scararepro.core.exclusion import (
    LOST_FACTOR,
    count_test,
    kept,
    lost_counts,
    reference_iae,
    tracking_lost,
)

#: per-condition relative effect of level "b" over level "a": mean +0.56 %, spread 2.4 %
EFFECTS = np.array([0.03, -0.01, 0.02, -0.02, 0.04, -0.03, 0.01, 0.005])


def noise_only_study(reps: int = 30, noise: float = 1e-4, seed: int = 0) -> pd.DataFrame:
    """8 conditions x 2 levels x ``reps`` replicates that differ only by a tiny noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for c, eff in enumerate(EFFECTS):
        base = 10.0 * (1 + c)  # conditions differ by an order of magnitude in IAE
        for r in range(reps):
            for lev, f in (("a", 1.0), ("b", 1.0 + eff)):
                v = base * f * (1 + noise * rng.standard_normal())
                rows.append({"cond": float(c), "seed": r, "lev": lev, "status": "ok", "IAE": v})
    return pd.DataFrame(rows)


def test_noise_only_replicates_per_replicate_significant_per_condition_not():
    df = noise_only_study()
    (rep,) = compare_levels(df, "lev", conditions=["cond"], unit="replicate")
    (con,) = compare_levels(df, "lev", conditions=["cond"], unit="condition")
    # the replicate pairs: 240 "independent" pairs, significant
    assert rep.n == 240 and rep.test.p_t < 0.05 and rep.unit == "replicate"
    assert rep.test.rel_low > 0  # the relative difference too: its 95 % interval excludes 0
    # the conditions: 8 units, not significant
    assert con.n == 8 and con.replicates == 30 and con.test.p_t > 0.3
    assert con.label == "condition (cond)" and "replicate pair" in rep.label
    # against scipy: the paired t-test on the 8 condition means, and on the 240 pairs
    means = df.groupby(["cond", "lev"])["IAE"].mean().unstack("lev")
    ref = st.ttest_rel(means["b"], means["a"])
    assert con.test.p_t == pytest.approx(ref.pvalue, rel=1e-10)
    assert con.test.p_wilcoxon == pytest.approx(st.wilcoxon(means["b"] - means["a"]).pvalue)
    wide = df.pivot_table(index=["cond", "seed"], columns="lev", values="IAE")
    assert rep.test.p_t == pytest.approx(st.ttest_rel(wide["b"], wide["a"]).pvalue, rel=1e-10)
    # the condition-level relative difference is the mean of the 8 ratios - 1
    ratio = means["b"] / means["a"]
    assert con.test.rel_mean == pytest.approx(float((ratio - 1).mean()), rel=1e-9)
    assert con.median_ratio == pytest.approx(float(np.median(ratio)), rel=1e-12)
    lo, hi = st.t.interval(0.90, 7, loc=(ratio - 1).mean(), scale=st.sem(ratio - 1))
    assert (con.rel_low_decision, con.rel_high_decision) == (
        pytest.approx(lo, rel=1e-9), pytest.approx(hi, rel=1e-9),
    )  # fmt: skip
    # at a 5 % margin both units decide "no practical difference"; at 1 % the 8 conditions
    # cannot tell, while the 240 pseudo-replicated pairs would claim it
    assert con.decision == rep.decision == NO_PRACTICAL_DIFFERENCE
    kw = {"conditions": ["cond"], "margin": 0.01}
    (con1,) = compare_levels(df, "lev", unit="condition", **kw)
    (rep1,) = compare_levels(df, "lev", unit="replicate", **kw)
    assert con1.decision == INCONCLUSIVE and rep1.decision == NO_PRACTICAL_DIFFERENCE


def test_exclusion_must_be_reported():
    df = noise_only_study(reps=5)
    # condition 2: two trials of level b diverged; condition 5: one of a is 20x its reference
    div = (df["cond"] == 2.0) & (df["lev"] == "b") & (df["seed"] < 2)
    df.loc[div, "status"] = "diverged"
    big = (df["cond"] == 5.0) & (df["lev"] == "a") & (df["seed"] == 3)
    df.loc[big, "IAE"] *= 20.0
    ref = df.groupby("cond")["IAE"].transform("median").to_numpy()  # a stated reference
    lost = tracking_lost(df["status"], df["IAE"], ref)
    assert int(lost.sum()) == 3
    (c,) = compare_levels(df, "lev", conditions=["cond"], lost=lost)
    assert c.n == 6 and c.n_excluded == 2
    why = {e.label: e.reason for e in c.excluded}
    assert why == {"cond=2.0": "tracking lost (a 0/5, b 2/5)",
                   "cond=5.0": "tracking lost (a 1/5, b 0/5)"}  # fmt: skip
    # replicate unit: 3 pairs dropped, each counted under its condition
    (r,) = compare_levels(df, "lev", conditions=["cond"], lost=lost, unit="replicate")
    assert r.n == 40 - 3 and r.n_excluded == 3
    # the counts per level, and Fisher's test of them
    counts = {x.group: x for x in lost_counts(df, ["lev"], lost)}
    assert (counts[("a",)].lost, counts[("b",)].lost, counts[("b",)].diverged) == (1, 2, 2)
    assert counts[("b",)].kept == 38 and len(kept(df, lost)) == 77


def test_tracking_lost_rule_cases():
    status = ["ok", "ok", "diverged", "error", "ok", "ok"]
    iae = [5.0, 10.0 * LOST_FACTOR + 1, 1.0, np.nan, np.inf, 10.0 * LOST_FACTOR]
    got = tracking_lost(status, iae, 10.0)
    # exactly at the multiple is kept; above it is lost; errors are never "lost"
    assert got.tolist() == [False, True, True, False, True, False]
    # no reference: only divergence and a non-finite IAE count
    assert tracking_lost(status, iae).tolist() == [False, False, True, False, True, False]
    # a nan reference leaves the IAE part unapplied for that trial
    assert tracking_lost(["ok"], [1e9], [np.nan]).tolist() == [False]
    with pytest.raises(ValueError, match="equal shapes"):
        tracking_lost(["ok"], [1.0, 2.0])


def test_reference_iae_is_the_mean_of_the_reference_point_per_variant():
    df = pd.DataFrame({
        "notes": ["ideal", "ideal", "ideal", "lag", "lag", "ideal"],
        "variant": ["sat", "sat", "tanh", "sat", "tanh", "tanh"],
        "status": ["ok", "ok", "ok", "ok", "ok", "diverged"],
        "IAE": [2.0, 4.0, 5.0, 100.0, 40.0, 1e6],
    })  # fmt: skip
    ref = reference_iae(df, {"notes": "ideal"}, ["variant"])
    # a diverged reference trial does not enter its reference
    assert ref.tolist() == [3.0, 3.0, 5.0, 3.0, 5.0, 5.0]
    lost = tracking_lost(df["status"], df["IAE"], ref)
    assert lost.tolist() == [False, False, False, True, False, True]
    assert np.isnan(reference_iae(df, {"notes": "none"}, ["variant"])).all()
    with pytest.raises(KeyError, match="plant"):
        reference_iae(df, {"plant": 1}, ["variant"])


def test_a_null_reference_value_is_the_option_switched_off():
    """``plant.actuator.bandwidth: null`` (no filter) is a missing cell in the stored table."""
    df = pd.DataFrame({
        "plant.actuator.bandwidth": [np.nan, 100.0, 20.0],
        "variant": ["grnn_smc"] * 3, "status": ["ok"] * 3, "IAE": [2.0, 3.0, 25.0],
    })  # fmt: skip
    ref = reference_iae(df, {"plant.actuator.bandwidth": None}, ["variant"])
    assert ref.tolist() == [2.0, 2.0, 2.0]
    assert tracking_lost(df["status"], df["IAE"], ref).tolist() == [False, False, True]


def test_count_test_is_fisher_exact():
    r = count_test(45, 120, 68, 120)
    ref = st.fisher_exact([[45, 75], [68, 52]])
    assert r.p == pytest.approx(ref.pvalue, rel=1e-12) and r.odds_ratio == pytest.approx(
        ref.statistic
    )
    assert r.unit == "trial" and r.rate_a == pytest.approx(45 / 120)
    assert count_test(0, 10, 0, 10).p == 1.0
    with pytest.raises(ValueError, match="0 <= lost <= n"):
        count_test(11, 10, 0, 10)


def test_condition_means_counts_lost_and_errors():
    df = noise_only_study(reps=3)
    df.loc[0, "status"] = "error"
    lost = np.zeros(len(df), bool)
    lost[1] = True
    cm = condition_means(df, "lev", "IAE", ["cond"], lost)
    assert cm.loc[0.0, ("errors", "a")] == 1 and cm.loc[0.0, ("lost", "b")] == 1
    assert cm.loc[1.0, ("trials", "a")] == 3
    want = df[(df["cond"] == 1.0) & (df["lev"] == "b")]["IAE"].mean()
    assert cm.loc[1.0, ("mean", "b")] == pytest.approx(want, rel=1e-12)


def test_compare_pair_and_holm_family():
    df = noise_only_study(reps=4)
    df2 = df[df["lev"] == "a"].assign(lev="c", IAE=lambda d: d["IAE"] * 1.5)
    all3 = pd.concat([df, df2], ignore_index=True)
    comps = compare_levels(all3, "lev", conditions=["cond"])
    assert [(c.a, c.b) for c in comps] == [("a", "b"), ("a", "c"), ("b", "c")]
    ac = comps[1]
    assert ac.decision == HIGHER and ac.median_ratio == pytest.approx(1.5, rel=1e-12)
    assert all(c.p_t_holm >= c.test.p_t for c in comps)
    one = compare_pair(all3, "lev", "c", "a", conditions=["cond"])
    assert one.decision == LOWER and one.a == "c"
    # a single condition gives n = 1: no interval, inconclusive
    (s,) = compare_levels(df[df["cond"] == 0.0], "lev", conditions=[])
    assert s.n == 1 and s.decision == INCONCLUSIVE and s.label == "condition (the single one)"


@settings(max_examples=200, deadline=None)
@given(
    lo=hst.floats(-1, 1),
    w=hst.floats(0, 1),
    m=hst.floats(0.001, 0.5),
)
def test_practical_difference_partition_and_symmetry(lo, w, m):
    hi = lo + w
    d = practical_difference(lo, hi, m)
    assert d in DECISIONS
    mirror = {LOWER: HIGHER, HIGHER: LOWER}.get(d, d)
    assert practical_difference(-hi, -lo, m) == mirror
    # an interval inside the margin is no practical difference, whatever its distance to 0
    if -m < lo and hi < m:
        assert d == NO_PRACTICAL_DIFFERENCE
    if hi < -m:
        assert d == LOWER
    assert practical_difference(np.nan, 1.0, m) == INCONCLUSIVE
