"""Where each verdict holds (sweeps/space.py): indices, shares, regions, the best-point criteria."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import beta, qmc

from scararepro.sweeps import space as sp

# Ishigami function, a = 7, b = 0.1, on [-pi, pi]^3: analytic first-order Sobol' indices
# (Ishigami & Homma 1990; Saltelli et al., Global Sensitivity Analysis: The Primer, 2008).
A, B = 7.0, 0.1
_V = A**2 / 8 + B * math.pi**4 / 5 + B**2 * math.pi**8 / 18 + 0.5
_V1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
S1_ISHIGAMI = (_V1 / _V, (A**2 / 8) / _V, 0.0)


def ishigami(u: np.ndarray) -> np.ndarray:
    x = -math.pi + 2 * math.pi * u
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_analytic_ishigami_indices_are_the_textbook_values():
    assert S1_ISHIGAMI[0] == pytest.approx(0.3139, abs=1e-4)
    assert S1_ISHIGAMI[1] == pytest.approx(0.4424, abs=1e-4)


def test_rbd_fast_first_order_indices_match_ishigami_and_pawn_sees_the_interaction():
    u = qmc.Sobol(3, seed=2).random(4096)
    sens = sp.sensitivity(u, ishigami(u), ["x1", "x2", "x3"], seed=1)
    # RBD-FAST at 4096 given points, 10 harmonics: measured within 0.008 of the analytic S1
    # for four design seeds; 0.02 is 2.5 times that. (At 1024-2048 points most estimates are
    # within 0.02, but 2 of 12 were off by 0.04 and 0.16: small designs are noisy, which is
    # why the report shows the dummy's index beside every unknown's.)
    for name, want in zip(("x1", "x2", "x3"), S1_ISHIGAMI, strict=True):
        assert sens.loc[name, "S1"] == pytest.approx(want, abs=0.02), name
    # the dummy reads nothing: its first-order index is at the noise floor
    assert abs(sens.loc[sp.DUMMY, "S1"]) < 0.02
    # x3 acts only through its interaction with x1 (S1 = 0): a moment-independent index sees it
    assert sens.loc["x3", "pawn"] > 1.5 * sens.loc[sp.DUMMY, "pawn"]
    assert sp.most_influential(sens, 2) == ["x2", "x1"]


def test_a_constant_or_tiny_output_gives_no_index_rather_than_noise():
    u = qmc.Sobol(2, seed=1).random(16)
    assert sp.sensitivity(u, np.ones(16), ["a", "b"]).isna().all().all()
    assert sp.sensitivity(u, u[:, 0], ["a", "b"]).isna().all().all()  # 16 < 20 points


def test_share_on_a_synthetic_claim_with_a_known_region():
    # the claim holds exactly where x1 < 0.3: its share of the unit cube is 0.3
    u = qmc.Sobol(3, seed=2).random(1024)
    holds = pd.Series((u[:, 0] < 0.3).astype(float))
    s = sp.share(holds)
    assert s.n == 1024 and s.excluded == 0
    assert s.value == pytest.approx(0.3, abs=0.01)  # Sobol' balance
    assert s.low < 0.3 < s.high and s.high - s.low < 0.06
    # the failing region: x1 decides, lowest third holds mostly, the others fail entirely
    values = pd.DataFrame(u, columns=["x1", "x2", "x3"])
    region = sp.fail_region(values, holds)
    assert region[0]["unknown"] == "x1"
    f = region[0]["fail_share"]
    assert f[0] == pytest.approx(0.1, abs=0.02) and f[1] == 1.0 and f[2] == 1.0
    assert all(r["contrast"] < 0.1 for r in region[1:])
    # the claim must fail where it fails: on the complement the share is 0.7
    assert sp.share(1.0 - holds).value == pytest.approx(0.7, abs=0.01)


def test_share_interval_is_clopper_pearson_and_undecided_points_are_counted_apart():
    h = np.array([1.0] * 7 + [0.0] * 3 + [np.nan] * 2)
    s = sp.share(h)
    assert (s.k, s.n, s.excluded) == (7, 10, 2)
    # oracle: the exact interval from the beta quantiles
    assert s.low == pytest.approx(beta.ppf(0.025, 7, 4), rel=1e-9)
    assert s.high == pytest.approx(beta.ppf(0.975, 8, 3), rel=1e-9)
    assert s.text() == "holds on 70 % of the declared space [35 %, 93 %]"
    assert sp.share(np.array([np.nan])).text() == "no decided design point"


def _paired(rows: list[dict]) -> pd.DataFrame:
    """A design table: rows of {design_point, variant, IAE, status, ...}."""
    df = pd.DataFrame(rows)
    df["unknown:b1"] = df["design_point"] * 10.0
    return sp.paired(df)


def _point(i: int, iae: dict, ok=(), **extra) -> list[dict]:
    return [
        {"design_point": i, "variant": v, "IAE": x, "ITAE": 25 * x,
         "status": "diverged" if v in ok else "ok", **extra}
        for v, x in iae.items()
    ]  # fmt: skip


PRINTED = {"nonadaptive_smc": 569.3, "grnn_smc": 424.8, "mlp_smc": 473.8}
TABLE2 = {"sat": 482.7, "tanh": 424.8, "sin_atan": 442.6}


def test_ratios_treat_a_lost_trial_as_the_largest_error():
    p = _paired(
        _point(0, {"grnn_smc": 1.0, "nonadaptive_smc": 2.0})
        + _point(1, {"grnn_smc": 1.0, "nonadaptive_smc": 2.0}, ok=("grnn_smc",))
        + _point(2, {"grnn_smc": 1.0, "nonadaptive_smc": 2.0}, ok=("grnn_smc", "nonadaptive_smc"))
    )
    r = sp.ratio(p, sp.Quantity("q", "grnn_smc", "nonadaptive_smc"))
    assert r[0] == 0.5 and r[1] == math.inf and math.isnan(r[2])


def test_unpaired_variants_are_refused():
    rows = _point(0, {"a": 1.0, "b": 2.0})
    df = pd.DataFrame(rows)
    df["unknown:b1"] = [1.0, 2.0]
    with pytest.raises(ValueError, match="not paired"):
        sp.paired(df)
    with pytest.raises(ValueError, match="not a design study"):
        sp.paired(df.drop(columns="design_point"))


def test_claims_hold_as_printed_and_fail_where_the_order_is_wrong():
    th = {
        "table1-order": {"margin": 0.05},
        "table2-similar": {"margin_similar": 0.05, "margin": 0.05},
        "chattering": {"low": 5.0, "high": 20.0, "calibrated_joint": 1},
        "alternative-saturation": {"margin": 0.10},
    }
    as_printed = {**PRINTED, **TABLE2}
    wrong = {**PRINTED, "grnn_smc": 480.0, **TABLE2, "sat": 400.0}
    p = _paired(
        _point(0, as_printed, chatter_pct_u2=10.0, chatter_pct_u1=1.0)
        + _point(1, wrong, chatter_pct_u2=30.0, chatter_pct_u1=10.0)
    )
    claims = {c.claim: c for c in sp.space_claims(th)}
    assert set(claims) == {"table1-order", "table2-similar", "chattering", "alternative-saturation"}
    for cid in ("table1-order", "table2-similar", "chattering"):
        assert list(claims[cid].holds(p)) == [1.0, 0.0], cid
    # sin(atan) within 10 % of both holds (the printed table); 400 for sat is 11 % off: fails
    assert list(claims["alternative-saturation"].holds(p)) == [1.0, 0.0]
    # where the other saturation lost tracking and sin(atan) kept the arm, it holds
    lost_sat = _paired(_point(0, as_printed, ok=("sat",)) + _point(1, as_printed, ok=("sin_atan",)))
    assert list(claims["alternative-saturation"].holds(lost_sat)) == [1.0, 0.0]
    # Table 1 within the margin (GRNN 3 % below MLP) does not hold: lower_by needs > 5 %
    near = {**PRINTED, "grnn_smc": 0.97 * PRINTED["mlp_smc"]}
    assert list(claims["table1-order"].holds(_paired(_point(0, near)))) == [0.0]


def test_best_point_criteria_find_the_paper_ratios():
    t1 = {"nonadaptive_smc": 569.3324, "grnn_smc": 424.7610, "mlp_smc": 473.8136}
    t2 = {"sat": 482.6992, "tanh": 424.7610, "sin_atan": 442.6008}
    targets = sp.paper_targets(t1, t2)
    assert sorted(q.name for q in targets) == sorted(
        ["IAE:grnn/smc", "IAE:mlp/smc", "IAE:sat/sin_atan", "IAE:tanh/sin_atan"]
    )
    orders = sp.printed_orders(t1, t2)
    assert orders == [["grnn_smc", "mlp_smc", "nonadaptive_smc"], ["tanh", "sin_atan", "sat"]]
    scaled = {k: 3 * v for k, v in {**t1, **t2}.items()}  # the same ratios, other units
    off = {**scaled, "sat": scaled["tanh"]}  # Table 2's order broken
    p = _paired(_point(0, scaled) + _point(1, off) + _point(2, scaled, ok=("sat",)))
    assert list(sp.orders_as_printed(p, orders)) == [1.0, 0.0, 1.0]
    d = sp.distance(p, targets)
    assert d[0] == pytest.approx(0.0, abs=1e-12)
    want = math.sqrt(math.log(t2["tanh"] / t2["sat"]) ** 2 / 4)  # one of four ratios off
    assert d[1] == pytest.approx(want, rel=1e-12)
    assert d[2] == math.inf  # a lost trial is no match for a finite ratio
