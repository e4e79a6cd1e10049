"""Verdicts on the claims of ``scararepro/data/claims.yaml`` (issue 16): synthetic oracles.

Each rule is applied to a synthetic sweep table or series whose outcome is known, and to a
variant that flips it. Thresholds are read from the packaged claims file, never retyped.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from conftest import REPO

from scararepro.core.stats import EQUIVALENCE_MARGIN
from scararepro.report import claims
from scararepro.report.reference import ReferenceValuesError, load_claims

PAPER_TEXT = REPO.parent / "shared" / "paper" / "000_a07c0490e92bc097.txt"  # beside the clone
SWEPT = ["saturation.kind", "plant.payload.mass"]


def entry(cid: str) -> dict:
    return next(c for c in load_claims() if c["id"] == cid)


def test_claims_file_has_rules_thresholds_and_the_papers_exact_words():
    items = load_claims()
    assert [c["id"] for c in items] == [
        "asymptotic-convergence", "robustness-payload", "observer-structure",
        "chattering-high-frequency", "alternative-saturation",
    ]  # fmt: skip
    for c in items:
        assert c["rule"] and all("reason" in t for t in c["thresholds"].values())
    if PAPER_TEXT.is_file():  # the shared paper is not part of an installed package
        text = PAPER_TEXT.read_text(encoding="utf-8")
        for c in items:
            assert c["text"] in text, c["id"]


def test_load_claims_rejects_a_bad_file(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("claims:\n  - id: x\n", encoding="utf-8")
    with pytest.raises(ReferenceValuesError, match="claims\\[0\\]"):
        load_claims(p)


def sat_table(tv: dict[str, tuple[float, float]], iae: dict[str, float], n: int = 8):
    """Rows per saturation x payload x seed; small seeded jitter so the tests have variance."""
    rng = np.random.default_rng(0)
    rows = []
    for sat in ("sat", "tanh", "sin_atan"):
        for mass in (0.0, 1.0):
            for seed in range(n):
                j = rng.normal(0.0, 0.002)
                rows.append({
                    "saturation": sat, "saturation.kind": sat, "plant.payload.mass": mass,
                    "seed": seed, "status": "ok", "IAE": iae[sat] * (1 + j) + mass,
                    "tv_u1_per_s": tv[sat][0] * (1 + j), "tv_u2_per_s": tv[sat][1] * (1 + j),
                })  # fmt: skip
    return pd.DataFrame(rows)


IAE_SIMILAR = {"sat": 10.2, "tanh": 10.1, "sin_atan": 10.0}


def test_chattering_hf_rule_and_its_flips():
    e = entry("chattering-high-frequency")
    low = {"sat": (12.0, 6.0), "tanh": (11.0, 5.5), "sin_atan": (10.0, 5.0)}
    v = claims.verdict_chattering_hf(sat_table(low, IAE_SIMILAR), SWEPT, e, "s")
    assert v.verdict == claims.REPRODUCED and len(v.checks) == 4
    # sin_atan's u1 above tanh's: one of four checks fails
    flip = {**low, "sin_atan": (11.5, 5.0)}
    v = claims.verdict_chattering_hf(sat_table(flip, IAE_SIMILAR), SWEPT, e)
    assert v.verdict == claims.PARTLY
    assert [c.passed for c in v.checks] == [True, False, True, True]
    high = {**low, "sin_atan": (13.0, 7.0)}
    v = claims.verdict_chattering_hf(sat_table(high, IAE_SIMILAR), SWEPT, e)
    assert v.verdict == claims.NOT_REPRODUCED
    # a lower mean that is not beyond noise does not count: identical up to the jitter
    same = {k: (10.0, 5.0) for k in low}
    v = claims.verdict_chattering_hf(sat_table(same, IAE_SIMILAR), SWEPT, e)
    assert v.verdict == claims.NOT_REPRODUCED
    df = sat_table(low, IAE_SIMILAR)
    v = claims.verdict_chattering_hf(df[df["saturation"] != "sat"], SWEPT, e)
    assert v.verdict == claims.NOT_ASSESSED and "sat" in v.note
    assert claims.verdict_chattering_hf(None, [], e).verdict == claims.NOT_ASSESSED


def test_alternative_tost_rule_margin_and_flips():
    e = entry("alternative-saturation")
    tv = {k: (1.0, 1.0) for k in IAE_SIMILAR}
    v = claims.verdict_alternative(sat_table(tv, IAE_SIMILAR), SWEPT, e)
    assert v.verdict == claims.REPRODUCED
    assert f"\u00b1{EQUIVALENCE_MARGIN:.0%}" in v.rule
    # sat 2x the margin away: only the tanh check passes
    far = {**IAE_SIMILAR, "sat": 10.0 * (1 + 2 * EQUIVALENCE_MARGIN)}
    v = claims.verdict_alternative(sat_table(tv, far), SWEPT, e)
    assert v.verdict == claims.PARTLY and [c.passed for c in v.checks] == [True, False]
    both = {**far, "tanh": far["sat"]}
    assert claims.verdict_alternative(sat_table(tv, both), SWEPT, e).verdict == (
        claims.NOT_REPRODUCED
    )
    assert claims.verdict_alternative(None, [], e).verdict == claims.NOT_ASSESSED


def step_series(bump: float, length: float, t_change: float = 25.0) -> pd.DataFrame:
    """||e|| = 1 except a bump of height ``bump`` for ``length`` s at the payload step."""
    t = np.arange(0.0, 50.0, 0.01)
    e = np.where((t >= t_change) & (t < t_change + length), bump, 1.0)
    return pd.DataFrame({"t": t, "e1": e, "e2": 0.0 * t})


def study_table(bumps: dict[str, tuple[float, float]], times=(22.0, 30.0, 38.0, 8.0, 44.0)):
    """A payload-study table: per draw (change time) x 2 seeds, each controller's envelope of
    ||e|| from :func:`step_series` with ``bumps[variant] = (height, length)``; the draws at 8
    and 44 s leave too little time before or after the change and are not judged."""
    import json

    from scararepro.results.records import payload_step

    rows = []
    for tc in times:
        for seed in (0, 1):
            for variant, (bump, length) in bumps.items():
                s = step_series(bump, length, tc)
                e = np.stack([s["e1"], s["e2"]], 1)
                rows.append({"variant": variant, "seed": seed, "status": "ok", "T": 50.0,
                             "plant.payload.change.time": tc,
                             "payload_step": json.dumps(payload_step(s["t"], e, tc))})  # fmt: skip
    return pd.DataFrame(rows)


PAYLOAD_SWEPT = ["plant.payload.change.time"]


def test_robustness_rule_and_its_flips():
    e = entry("robustness-payload")
    th = claims.threshold_values(e)
    bumps = {"grnn_smc": (2.0, 2.0), "nonadaptive_smc": (3.0, 8.0)}
    ok = {k: step_series(*b) for k, b in bumps.items()}
    study = study_table(bumps)
    v = claims.verdict_robustness(ok, 25.0, e, study, PAYLOAD_SWEPT)
    assert v.verdict == claims.REPRODUCED and not v.note and len(v.checks) == 6
    assert ("paper scenario, grnn_smc: recovery time [s]", "1.99") in v.numbers
    # the envelope resolves the same 2 s bump to the end of its last 0.1 s bin
    assert "median recovery time grnn_smc 2 s <= nonadaptive_smc 8 s" in v.checks[4].text
    assert "in 100% of 6 judged trials" in v.checks[3].text  # draws at 8 s and 44 s left out
    # without the study, its checks fail as not run: partly reproduced at best
    v = claims.verdict_robustness(ok, 25.0, e)
    assert v.verdict == claims.PARTLY and "not in our results" in v.checks[-1].text
    # GRNN-SMC stays above the band longer than max_recovery, and longer than the SMC
    slow_b = {**bumps, "grnn_smc": (2.0, th["max_recovery"] + 5.0)}
    slow = {k: step_series(*b, t_change=25.0) for k, b in slow_b.items()}
    v = claims.verdict_robustness(slow, 25.0, e, study_table(slow_b, (22.0, 30.0)), PAYLOAD_SWEPT)
    assert v.verdict == claims.PARTLY
    assert [c.passed for c in v.checks] == [False, False, True, False, False, True]
    worse_b = {**slow_b, "grnn_smc": (4.0, th["max_recovery"] + 5.0)}
    worse = {k: step_series(*b) for k, b in worse_b.items()}
    got = claims.verdict_robustness(worse, 25.0, e, study_table(worse_b, (22.0,)), PAYLOAD_SWEPT)
    assert got.verdict == claims.NOT_REPRODUCED
    # a bump inside the tolerance band is no excursion: recovery 0, said in the note
    flat = {k: step_series(1.0 + th["tolerance"] / 2, 5.0) for k in ok}
    v = claims.verdict_robustness(flat, 25.0, e, study, PAYLOAD_SWEPT)
    assert v.verdict == claims.REPRODUCED and "without a recovery" in v.note
    assert "payload study" not in v.note  # the study's trials did recover from their bumps
    flat_b = {k: (1.0 + th["tolerance"] / 2, 5.0) for k in bumps}
    v = claims.verdict_robustness({}, None, e, study_table(flat_b), PAYLOAD_SWEPT)
    assert "In the payload study no judged trial" in v.note
    assert claims.verdict_robustness(ok, None, e).verdict == claims.NOT_ASSESSED
    assert claims.verdict_robustness({"grnn_smc": ok["grnn_smc"]}, 25.0, e).verdict == (
        claims.NOT_ASSESSED
    )
    # only the study: its three checks decide, the paper scenario's fails as not run
    v = claims.verdict_robustness({}, None, e, study, PAYLOAD_SWEPT)
    assert v.verdict == claims.PARTLY and [c.passed for c in v.checks] == [False, True, True, True]


def test_robustness_min_share_is_applied_as_written():
    """Check (d): the share of judged GRNN-SMC trials back within max_recovery, against
    min_share: 2 of 3 judged draws recover (67 %), so it passes exactly when min_share <= 2/3."""
    e = entry("robustness-payload")
    th = claims.threshold_values(e)
    fast, slow = (2.0, 2.0), (2.0, th["max_recovery"] + 3.0)
    parts = [study_table({"grnn_smc": b, "nonadaptive_smc": (3.0, 30.0)}, (tc,))
             for b, tc in ((fast, 22.0), (fast, 30.0), (slow, 26.0))]  # fmt: skip
    df = pd.concat(parts, ignore_index=True)
    v = claims.verdict_robustness({}, None, e, df, PAYLOAD_SWEPT)
    share_check = v.checks[1]
    assert "67% of 6 judged trials" in share_check.text
    assert share_check.passed is (2 / 3 >= th["min_share"])
    for share, passed in ((0.6, True), (0.7, False)):
        e2 = {**e, "thresholds": {**e["thresholds"], "min_share": {"value": share}}}
        assert claims.verdict_robustness({}, None, e2, df, PAYLOAD_SWEPT).checks[1].passed is passed


def test_envelope_recovery_matches_the_series_rule():
    from scararepro.results.records import payload_step

    s = step_series(2.5, 3.33, 25.0)
    e = np.stack([s["e1"], s["e2"]], 1)
    env = payload_step(s["t"].to_numpy(), e, 25.0)
    lev, pk, rec = claims.payload_recovery(s, 25.0, 10.0, 0.2)
    lev2, pk2, rec2 = claims.envelope_recovery(env, 10.0, 0.2)
    assert (lev2, pk2) == (lev, pk)
    assert rec <= rec2 <= rec + env["bin_s"] + 1e-12
    with pytest.raises(ValueError, match="whole number"):
        claims.envelope_recovery(env, 10.05, 0.2)
    assert math.isnan(claims.envelope_recovery(env, 30.0, 0.2)[0])  # 25 s before: too short


def test_payload_recovery_never_back_is_inf():
    s = step_series(2.0, 100.0)
    level, peak, rec = claims.payload_recovery(s, 25.0, 10.0, 0.2)
    assert (level, peak, rec) == (1.0, 2.0, math.inf)


def decay_series(rate: float, w_growth: float = 0.0, T: float = 30.0) -> pd.DataFrame:
    t = np.arange(0.0, T, 0.01)
    e = 0.05 * np.exp(-rate * t)
    return pd.DataFrame({"t": t, "e1": e, "e2": -e, "r1": e, "r2": -e,
                         "w_norm_a": w_growth * t, "w_norm_b": np.nan * t})  # fmt: skip


GAINS = {"b2": 5.0, "b3": 50.0, "b4": 0.5}


def test_convergence_rule_and_its_flips():
    e = entry("asymptotic-convergence")
    good = {"grnn_smc": decay_series(0.5), "nonadaptive_smc": decay_series(0.3)}
    exact = decay_series(1.0, T=10.0)
    v = claims.verdict_convergence(good, GAINS, e, exact)
    assert v.verdict == claims.REPRODUCED and len(v.checks) == 5
    # without the exact-model trial, check (c) fails as "not in our results"
    v = claims.verdict_convergence(good, GAINS, e)
    assert v.verdict == claims.PARTLY and "not in our results" in v.checks[-1].text
    # growing weights make L grow (W* = 0): checks (b) for GRNN and (c) fail
    grow = {**good, "grnn_smc": decay_series(0.5, w_growth=1.0)}
    v = claims.verdict_convergence(grow, GAINS, e, decay_series(1.0, 1.0, 10.0))
    assert [c.passed for c in v.checks] == [True, True, False, True, False]
    flat = {k: decay_series(0.0) for k in good}
    v = claims.verdict_convergence(flat, GAINS, e, decay_series(0.0, 1.0, 10.0))
    assert v.verdict == claims.NOT_REPRODUCED
    assert claims.verdict_convergence({}, GAINS, e).verdict == claims.NOT_ASSESSED


def test_lyapunov_trace_is_eq24_with_zero_ideal_weights():
    s = pd.DataFrame({"e1": [0.1], "e2": [0.0], "r1": [0.2], "r2": [0.0],
                      "w_norm_a": [3.0], "w_norm_b": [4.0]})  # fmt: skip
    b2, b3, b4 = 5.0, 50.0, 0.5
    want = math.sqrt(1 + (b2 * 0.2) ** 2) / b2 + 1 / b2 + 0.5 * 0.01 + 9 / (2 * b3) + 16 / (2 * b4)
    assert claims.lyapunov_trace(s, b2, b3, b4)[0] == pytest.approx(want, rel=1e-14)


def structure_table(grnn_gain: float, mlp_gain: float, n: int = 10) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    rows = []
    for k, (pts, spread, hidden) in enumerate(
        [([2, 2], 1.0, 5), ([3, 3], 0.5, 20), ([3, 3], 1.0, 40)]
    ):
        for seed in range(n):
            j = rng.normal(0.0, 0.002)
            for ctl, gain in (("grnn", grnn_gain), ("mlp", mlp_gain)):
                rows.append({
                    "controller": ctl, "seed": seed, "status": "ok",
                    "controller.grnn.points": pts, "controller.grnn.spread": spread,
                    "controller.mlp.hidden": hidden,
                    "IAE": 10.0 * (1 - gain * (k == 1)) * (1 + j),
                })  # fmt: skip
    return pd.DataFrame(rows)


STRUCT_SWEPT = ["controller.grnn.points", "controller.grnn.spread", "controller.mlp.hidden"]


def test_observer_structure_rule_and_its_flips():
    e = entry("observer-structure")
    big = 2 * EQUIVALENCE_MARGIN
    v = claims.verdict_observer_structure(structure_table(big, big), STRUCT_SWEPT, e)
    assert v.verdict == claims.REPRODUCED
    assert "points=[3,3], spread=0.5" in v.checks[0].text
    v = claims.verdict_observer_structure(structure_table(big, 0.0), STRUCT_SWEPT, e)
    assert v.verdict == claims.PARTLY and [c.passed for c in v.checks] == [True, False]
    # beyond noise but within the margin: not an improvement by this rule
    small = EQUIVALENCE_MARGIN / 2
    v = claims.verdict_observer_structure(structure_table(small, small), STRUCT_SWEPT, e)
    assert v.verdict == claims.NOT_REPRODUCED
    assert claims.verdict_observer_structure(None, [], e).verdict == claims.NOT_ASSESSED


def test_verdicts_from_a_small_run_of_experiment_1(tmp_path):
    """The report's builder takes the verdicts from stored runs: a 30 s Experiment 1 (the
    payload step is at 25 s) gives computed verdicts for convergence and robustness, equal to
    the rules applied by hand to the stored series; with no study run, the study claims are
    'not assessed' (never a made-up verdict)."""
    from conftest import REPO

    from scararepro.config import load_experiment
    from scararepro.report.build import load_experiment_results, more_verdicts
    from scararepro.results.runner import run_experiment

    exp = load_experiment(REPO / "configs/paper/exp1-controllers.yaml", ["timing.T=30"])
    run_experiment(exp, tmp_path / "runs", engine="auto")
    e1 = load_experiment_results(tmp_path / "runs" / exp.name, with_series=True)
    got = {v.claim_id: v for v in more_verdicts(tmp_path / "runs", e1)}
    assert got["robustness-payload"].verdict != claims.NOT_ASSESSED
    assert got["asymptotic-convergence"].verdict != claims.NOT_ASSESSED
    for cid in ("observer-structure", "chattering-high-frequency", "alternative-saturation"):
        assert got[cid].verdict == claims.NOT_ASSESSED, cid
    series = {t.name: t.series for t in e1.trials}
    tc = exp.trials[0].plant.payload.change.time
    again = claims.verdict_robustness(series, float(tc), entry("robustness-payload"))
    assert again.verdict == got["robustness-payload"].verdict
    # the same run with the step removed cannot assess recovery from it
    none = claims.verdict_robustness(series, None, entry("robustness-payload"))
    assert none.verdict == claims.NOT_ASSESSED
