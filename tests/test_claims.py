"""Verdict rules and paper audit (scararepro.report.claims): pure functions, synthetic oracles.

Numbers of the paper are read from reference-values.yaml (fixture ``reference_values``);
the synthetic metrics below are ours and chosen so that each rule's outcome is known.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from scararepro.core.model import nominal_params
from scararepro.report import claims
from scararepro.report.reference import load_reference


def ok(iae: float, **kw) -> dict:
    return {"IAE": iae, "ITAE": 10 * iae, "status": "ok", "T": 50.0, **kw}


def diverged(iae: float) -> dict:
    return {"IAE": iae, "ITAE": iae, "status": "diverged", "diverged_at": 1.0}


@pytest.mark.parametrize(
    ("n", "g", "m", "expect"),
    [
        (3.0, 1.0, 2.0, claims.REPRODUCED),
        (3.0, 2.0, 1.0, claims.PARTLY),  # nonadaptive largest, GRNN not smallest
        (2.0, 1.0, 3.0, claims.PARTLY),  # GRNN smallest, nonadaptive not largest
        (1.0, 3.0, 2.0, claims.NOT_REPRODUCED),
        (2.0, 2.0, 2.0, claims.NOT_REPRODUCED),  # ties satisfy neither strict ordering
    ],
)
def test_table1_order(n, g, m, expect):
    v = claims.verdict_table1_order(
        {"nonadaptive_smc": ok(n), "grnn_smc": ok(g), "mlp_smc": ok(m)}, "claim text"
    )
    assert v.verdict == expect
    assert v.claim == "claim text" and "largest" in v.rule
    assert ("IAE grnn_smc", f"{g:.6g}") in v.numbers


def test_table1_order_diverged_counts_as_largest_and_missing_is_not_assessed():
    m = {"nonadaptive_smc": diverged(0.1), "grnn_smc": ok(1.0), "mlp_smc": ok(2.0)}
    v = claims.verdict_table1_order(m)
    assert v.verdict == claims.REPRODUCED  # a truncated IAE is small, but divergence is worst
    assert ("IAE nonadaptive_smc", "inf") in v.numbers
    v = claims.verdict_table1_order({"grnn_smc": ok(1.0)})
    assert v.verdict == claims.NOT_ASSESSED and "nonadaptive_smc" in v.note


@pytest.mark.parametrize(
    ("sat", "tanh", "sin_atan", "expect"),
    [
        (5.0, 1.0, 1.05, claims.REPRODUCED),
        (5.0, 1.0, 2.0, claims.PARTLY),  # sat largest, not similar
        (0.5, 1.0, 1.05, claims.PARTLY),  # similar, sat not largest
        (0.5, 1.0, 2.0, claims.NOT_REPRODUCED),
    ],
)
def test_table2_similar(sat, tanh, sin_atan, expect):
    v = claims.verdict_table2_similar({"sat": ok(sat), "tanh": ok(tanh), "sin_atan": ok(sin_atan)})
    assert v.verdict == expect


def test_table2_threshold_is_strict_and_stated():
    # rel_diff(1, 1.1) = 0.1 / 1.05 ~ 0.0952: below 0.1; rel_diff(1, 1.12) ~ 0.113: above
    base = {"sat": ok(9.0), "tanh": ok(1.0)}
    assert claims.verdict_table2_similar({**base, "sin_atan": ok(1.1)}).verdict == claims.REPRODUCED
    assert claims.verdict_table2_similar({**base, "sin_atan": ok(1.12)}).verdict == claims.PARTLY
    assert f"< {claims.SIMILAR_REL_DIFF:g}" in claims.verdict_table2_similar(base).rule
    assert claims.verdict_table2_similar(base).verdict == claims.NOT_ASSESSED


def test_table2_on_the_papers_own_rows_is_reproduced(reference_values):
    """The rule applied to the paper's Table 2 must give the paper's own claim."""
    ref = load_reference()
    m = {k: ok(float(v["IAE"])) for k, v in ref["table2"].items()}
    assert claims.verdict_table2_similar(m).verdict == claims.REPRODUCED
    m1 = {k: ok(float(v["IAE"])) for k, v in ref["table1"].items()}
    assert claims.verdict_table1_order(m1).verdict == claims.REPRODUCED


def test_chattering_band():
    lo, hi = claims.CHATTER_BAND_PCT
    trials = [
        ("e/a", {"controller": "grnn", "status": "ok", "chatter_pct_u1": lo, "chatter_pct_u2": hi}),
        ("e/b", {"controller": "smc", "status": "ok", "chatter_pct_u1": 90.0}),  # not GRNN
        ("e/c", {"controller": "grnn", "status": "diverged", "chatter_pct_u1": 90.0}),
    ]
    v = claims.verdict_chattering(trials)
    assert v.verdict == claims.REPRODUCED  # band edges are inside
    assert [k for k, _ in v.numbers] == ["e/a u1 chatter %", "e/a u2 chatter %"]
    trials[0][1]["chatter_pct_u2"] = hi + 0.01
    assert claims.verdict_chattering(trials).verdict == claims.PARTLY
    trials[0][1]["chatter_pct_u1"] = lo - 0.01
    assert claims.verdict_chattering(trials).verdict == claims.NOT_REPRODUCED
    assert claims.verdict_chattering(trials[1:]).verdict == claims.NOT_ASSESSED


def test_evaluate_claims_has_a_rule_for_every_claim_of_the_paper(reference_values):
    ref = load_reference()
    out = claims.evaluate_claims(ref, {}, {})
    assert [v.claim_id for v in out] == [c["id"] for c in ref["claims"]]
    assert all(v.rule != "no rule defined for this claim" for v in out)
    assert all(v.verdict == claims.NOT_ASSESSED for v in out)  # no data -> not assessed
    unknown = claims.evaluate_claims({"claims": [{"id": "new", "text": "t"}]}, {}, {})
    assert unknown[0].verdict == claims.NOT_ASSESSED


def test_ratios_and_differences():
    assert claims.ratios({"a": 4.0, "b": 2.0}, "b") == {"a": 2.0, "b": 1.0}
    assert claims.ratios({"a": 4.0}, "b") == {"a": None}
    ref = {"table2": {"sat": {"IAE": 2.0, "ITAE": 20.0}, "tanh": {"IAE": 1.0, "ITAE": 10.0},
                      "sin_atan": {"IAE": 1.0, "ITAE": 10.0}}}  # fmt: skip
    ours = {"sat": ok(2.0 * 1.04), "tanh": ok(1.5), "sin_atan": ok(1.0)}
    diffs = claims.ratio_differences("table2", ours, ref)
    # sat within 5 %, tanh 50 % off, for IAE and ITAE (ours ITAE = 10 IAE)
    assert sorted((d.row, d.metric) for d in diffs) == [("tanh", "IAE"), ("tanh", "ITAE")]
    assert diffs[0].ours == pytest.approx(1.5) and diffs[0].paper == 1.0


def test_duplicated_rows():
    ref = {"table1": {"a": {"IAE": 1.0, "ITAE": 2.0}, "b": {"IAE": 3.0, "ITAE": 4.0}},
           "table2": {"x": {"IAE": 3.0, "ITAE": 4.0}, "y": {"IAE": 1.0, "ITAE": 2.5}}}  # fmt: skip
    assert claims.duplicated_rows(ref) == [("table1.b", "table2.x")]


def test_the_papers_duplicated_row_is_found(reference_values):
    """Inconsistency 1 of reference-values.yaml: Table 1's GRNN-SMC row equals Table 2's tanh."""
    assert ("table1.grnn_smc", "table2.tanh") in claims.duplicated_rows(load_reference())


def test_paper_itae_over_iae_rows(reference_values):
    ref = load_reference()
    ours = {"table1": {"grnn_smc": ok(2.0)}}
    rows = claims.paper_itae_over_iae(ref, ours)
    assert len(rows) == len(ref["table1"]) + len(ref["table2"])
    for r in rows:
        assert r.paper_ratio == float(ref[r.table][r.row]["ITAE"]) / float(
            ref[r.table][r.row]["IAE"]
        )
    g = next(r for r in rows if r.table == "table1" and r.row == "grnn_smc")
    assert g.our_ratio == 10.0 and g.our_T == 50.0


def test_skew_residual_matches_closed_form(reference_values):
    """For N = dM/dt - 2C of the 2-link form, N + N^T has one nonzero entry pair,
    2 sin(q2) dq1 (b - c21), so the residual is 2 |sin q2 dq1 (b - c21)|."""
    ref = reference_values["nominal_model"]
    b = ref["M_hat"]["m12"]["cos_q2"]
    c21 = ref["C_hat"]["c21"]["sin_q2_dq1"]
    rows = claims.skew_audit()
    assert len(rows) == len(claims.SKEW_STATES)
    for r in rows:
        _, q2, dq1, dq2 = r.state
        expect = 2.0 * abs(np.sin(q2) * dq1 * (b - c21))
        assert r.printed_2c == pytest.approx(expect, rel=1e-12)
        assert r.consistent_2c == pytest.approx(0.0, abs=1e-15)
        # the property as printed (k = 1) does not hold even for the consistent C
        assert r.consistent_1c == pytest.approx(2.0 * b * abs(np.sin(q2) * dq2), rel=1e-12)
    assert claims.skew_residual([0, 0.5], [1, 1], nominal_params("consistent")) < 1e-15


def test_condition47():
    # alpha = 1, b1 = 1: lhs = 1 * (2 - 1) = 1; rhs = (1/b2 + 0 + 0)^2
    assert claims.condition47(1.0, 1.0, 2.0, 0.0, 0.0) == (1.0, 0.25, True)
    assert claims.condition47(1.0, 1.0, 1.0, 0.0, 0.0)[2] is False  # 1 > 1 is false
    lhs, rhs, holds = claims.condition47(2.0, 20.0, 5.0, -0.1, 0.3)
    assert lhs == 64.0
    assert rhs == pytest.approx(((0.2 + 0.3 + 0.2) + 0.005) ** 2, rel=1e-15)
    assert holds
    # alpha^3 > 2 b1 makes the lhs negative: never holds
    assert claims.condition47(3.0, 10.0, 5.0, 0.0, 0.0)[2] is False


def test_condition47_for_config_reads_pairs_and_scalars():
    cfg = {
        "name": "t",
        "controller": {"gains": {"alpha": [1.0, 2.0], "b1": 20.0, "b2": 5.0}},
        "trajectory": {"initial_error": [0.1, 0.0], "initial_velocity_error": [0.0, -1.0]},
    }
    rows = claims.condition47_for_config(cfg)
    assert [(r.joint, r.alpha, r.e0, r.de0) for r in rows] == [
        (1, 1.0, 0.1, 0.0),
        (2, 2.0, 0.0, -1.0),
    ]
    assert rows[0].lhs == 39.0 and rows[1].lhs == 64.0
    assert rows[1].rhs == pytest.approx((0.2 + 1.0) ** 2)
    scalar = claims.condition47_for_config({"name": "s", "controller": {"gains": {"alpha": 2}}})
    assert [r.alpha for r in scalar] == [2.0, 2.0]  # config defaults for the rest


def test_combine_and_rel_diff():
    assert claims.combine([]) == claims.NOT_ASSESSED
    assert claims.rel_diff(0.0, 0.0) == 0.0
    assert math.isclose(claims.rel_diff(424.0, 442.0), 18.0 / 433.0)


def test_each_check_sentence_says_what_was_measured():
    """A failed check must not read as a pass ("0.79 % within [5, 20] %", issue 12)."""
    lo, hi = claims.CHATTER_BAND_PCT
    m = {"controller": "grnn", "status": "ok", "chatter_pct_u1": 10.0, "chatter_pct_u2": 0.79}
    c1, c2 = claims.verdict_chattering([("e/a", m)]).checks
    assert c1.passed and f"10 % within [{lo:g}, {hi:g}] %" in c1.text
    assert not c2.passed and f"0.79 % outside [{lo:g}, {hi:g}] %" in c2.text
    assert "within" not in c2.text

    order = claims.verdict_table1_order(
        {k: {"status": "ok", "IAE": v} for k, v in
         {"nonadaptive_smc": 1.0, "grnn_smc": 3.0, "mlp_smc": 2.0}.items()}
    )  # fmt: skip
    texts = [c.text for c in order.checks]
    assert all(not c.passed for c in order.checks)
    assert texts[0].startswith("nonadaptive_smc does not have the largest IAE (1;")
    assert texts[1].startswith("grnn_smc does not have the smallest IAE (3;")

    sim = claims.verdict_table2_similar(
        {
            k: {"status": "ok", "IAE": v}
            for k, v in {"sat": 1.0, "tanh": 2.0, "sin_atan": 4.0}.items()
        }
    )
    a, b = sim.checks
    assert not a.passed and "not similar" in a.text and ">=" in a.text and "<" not in a.text
    assert not b.passed and b.text.startswith("sat does not have the largest IAE (1;")
