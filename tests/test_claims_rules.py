"""Every claim rule of the registry on synthetic data: each verdict it can take.

For every claim of ``scararepro/data/claims.yaml`` the data below are built so that the rule
must give "reproduced", "not reproduced" and "inconclusive" (and "partly" where it has
several checks), with the thresholds read from the claims file as written. A rule for which
no such case can be built would be a defect (issue 21). The synthetic numbers are ours.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from scararepro.report import claims, registry
from scararepro.report.inputs import ClaimInputs, Run, Study
from scararepro.sweeps.spec import SweepSpec

R, P, N, INC, NA = (
    claims.REPRODUCED,
    claims.PARTLY,
    claims.NOT_REPRODUCED,
    claims.INCONCLUSIVE,
    claims.NOT_ASSESSED,
)
ENTRIES = {e["id"]: e for e in registry.claim_entries()}


def verdict(cid: str, inp: ClaimInputs) -> claims.Verdict:
    (v,) = registry.evaluate(inp, [ENTRIES[cid]])
    return v


def th(cid: str, key: str) -> float:
    return float(ENTRIES[cid]["thresholds"][key]["value"])


def series(t, e1=None, e2=None, u1=None, u2=None, **cols) -> pd.DataFrame:
    t = np.asarray(t, float)
    z = np.zeros_like(t)
    d = {
        "t": t,
        "e1": z if e1 is None else e1,
        "e2": z if e2 is None else e2,
        "r1": z,
        "r2": z,
        "u1": z if u1 is None else u1,
        "u2": z if u2 is None else u2,
        "w_norm_a": z,
        "w_norm_b": z,
    }
    d.update(cols)
    return pd.DataFrame(d)


#: A replicate design as the studies state it (what a real repetition varies).
DESIGN = {
    "seed": 1,
    "draws": {
        "trajectory.initial_error": {"dist": "uniform", "low": -0.05, "high": 0.05, "size": 2}
    },
}


def spec(grid=None, reference=None, design=True, reps=4, **kw) -> SweepSpec:
    """A study's spec: its grid, tracking-lost reference point and (replicate) design."""
    d = {"grid": grid or {}, "replicates": reps, **kw}
    if reference:
        d["exclusion"] = {"reference": reference}
    if design:
        d["replicate_design"] = DESIGN
        d.setdefault("unit", "replicate")
    return SweepSpec.model_validate(d)


def ok_run(name, series=None, config=None, **metrics) -> Run:
    return Run(name, {"status": "ok", **metrics}, config or {}, series)


def test_every_claim_has_a_rule_and_fourteen_are_registered():
    from scararepro.report.rules import RULES

    assert len(ENTRIES) >= 14
    assert set(ENTRIES) == set(RULES)
    for v in registry.evaluate(ClaimInputs()):
        assert v.verdict == NA, v.claim_id  # no data -> not assessed, never a verdict
        assert v.depends_on and v.registration
        assert v.claim, v.claim_id  # the quoted text (table claims: from reference-values)


# ----------------------------------------------------------------------------- Table 1
def controllers_study(values: dict[str, list[float]], design: bool = True) -> Study:
    rows = []
    for var, xs in values.items():
        for seed, x in enumerate(xs):
            rows.append(
                {
                    "variant": var,
                    "seed": seed,
                    "status": "ok",
                    "IAE": x,
                    "ITAE": 10 * x,
                    "controller.gains.b3": 50.0,
                    "controller.gains.b4": 0.5,
                }
            )
    rows.append(
        {
            "variant": "grnn_smc",
            "seed": 0,
            "status": "ok",
            "IAE": 99.0,
            "ITAE": 1.0,
            "controller.gains.b3": 10.0,
            "controller.gains.b4": 0.5,
        }
    )  # other grid point
    grid = {"controller.gains.b3": [10.0, 50.0], "controller.gains.b4": [0.5]}
    ref = {"controller.gains.b3": 50.0, "controller.gains.b4": 0.5}
    return Study(
        "study-controllers",
        pd.DataFrame(rows),
        ("controller.gains.b3", "controller.gains.b4"),
        spec=spec(grid, ref, design),
    )


@pytest.mark.parametrize("cid", ["table1-order", "table1-itae-order"])
def test_table1_rules_each_verdict(cid):
    good = {
        "grnn_smc": [1.0, 1.1, 0.9, 1.0],
        "mlp_smc": [2.0, 2.1, 1.9, 2.0],
        "nonadaptive_smc": [3.0, 3.0, 3.1, 2.9],
    }
    bad = {
        "grnn_smc": good["nonadaptive_smc"],
        "mlp_smc": good["mlp_smc"],
        "nonadaptive_smc": good["grnn_smc"],
    }
    noisy = {
        "grnn_smc": [1.0, 3.0, 1.0, 3.0],
        "mlp_smc": [3.0, 1.0, 3.0, 1.0],
        "nonadaptive_smc": [1.0, 3.0, 3.0, 1.0],
    }
    part = {
        "grnn_smc": good["grnn_smc"],
        "mlp_smc": good["nonadaptive_smc"],
        "nonadaptive_smc": good["mlp_smc"],
    }
    for data, want in ((good, R), (bad, N), (noisy, INC), (part, P)):
        v = verdict(cid, ClaimInputs(studies={"study-controllers": controllers_study(data)}))
        assert v.verdict == want, (data, [c.text for c in v.checks])
        assert all("replicate" in c.text for c in v.checks)  # the unit is named


def test_table1_noise_only_replicates_cannot_decide():
    """Without a replicate design the condition is the unit: the one grid point, n = 1."""
    good = {"grnn_smc": [1.0, 1.1], "mlp_smc": [2.0, 2.1], "nonadaptive_smc": [3.0, 3.1]}
    st = controllers_study(good, design=False)
    v = verdict("table1-order", ClaimInputs(studies={"study-controllers": st}))
    assert v.verdict == INC, [c.text for c in v.checks]
    assert all("n = 1 (condition" in c.text for c in v.checks)


def test_table1_uses_the_studys_lost_rule_with_the_reference_multiple():
    """A finite, not diverged trial above 10 x the reference point's mean IAE lost tracking
    (the rule of the studies' own tables); its pair leaves the test and is counted, and the
    counts per variant stand beside the verdict. Here the one lost trial would otherwise
    have turned "lower" into an interval across the margin."""
    wobble = [0.0, 0.1, -0.1, 0.05, -0.05, 0.0] * 2  # 12 replicates
    good = {
        "grnn_smc": [1.0 + w for w in wobble],
        "mlp_smc": [2.0 + w for w in wobble],
        "nonadaptive_smc": [3.0 - w for w in wobble],
    }
    # the reference point is the paper gains themselves, so its mean holds the trial: with
    # 12 replicates, 200 > 10 x (11 + 200) / 12 = 176
    good["grnn_smc"][11] = 200.0
    st = controllers_study(good)
    v = verdict("table1-order", ClaimInputs(studies={"study-controllers": st}))
    assert v.verdict == R, [c.text for c in v.checks]
    first = v.checks[0].text
    assert "n = 11" in first and "1 excluded" in first and "tracking lost" in first
    ((key, line),) = [(k, x) for k, x in v.numbers if "trials that lost tracking" in k]
    assert key.startswith("study-controllers: trials that lost tracking, per variant (")
    assert line == "grnn_smc 1/12, mlp_smc 0/12, nonadaptive_smc 0/12"
    assert "10 times the mean IAE" in key
    # the old rule (divergence and non-finite IAE only) kept the trial: the check is undecided
    old = Study(st.name, st.table, st.swept, spec=spec(design=True, reps=12))
    v_old = verdict("table1-order", ClaimInputs(studies={"study-controllers": old}))
    assert v_old.checks[0].passed is None, v_old.checks[0].text


def test_table1_falls_back_to_experiment_1_and_a_diverged_trial_is_the_largest_error():
    e1 = {
        "grnn_smc": ok_run("grnn_smc", IAE=1.0, ITAE=1.0),
        "mlp_smc": ok_run("mlp_smc", IAE=2.0, ITAE=2.0),
        "nonadaptive_smc": Run("nonadaptive_smc", {"status": "diverged", "IAE": 0.1}),
    }
    v = verdict("table1-order", ClaimInputs(exp1=e1))
    assert v.verdict == R and "n = 1" in v.numbers[-1][1]
    e1["grnn_smc"] = ok_run("grnn_smc", IAE=1.98, ITAE=1.0)  # 1 % below MLP: inside the margin
    assert verdict("table1-order", ClaimInputs(exp1=e1)).verdict == P


# ----------------------------------------------------------------------------- Table 2
def saturations_study(fn, b2s=(2.0, 5.0), masses=(0.0, 0.5, 1.0, 2.0), reps=3, lost=()) -> Study:
    rows = []
    for b2 in b2s:
        for mass in masses:
            for s in ("sat", "tanh", "sin_atan"):
                for r in range(reps):
                    x = fn(s, b2, mass, r)
                    bad = (s, b2, mass, r) in lost
                    rows.append(
                        {
                            "saturation": s,
                            "variant": s,
                            "seed": r,
                            "IAE": x,
                            "status": "diverged" if bad else "ok",
                            "controller.gains.b2": b2,
                            "plant.payload.mass": mass,
                        }
                    )
    return Study(
        "study-saturations", pd.DataFrame(rows), ("controller.gains.b2", "plant.payload.mass")
    )


def test_table2_similar_each_verdict():
    level = {"sat": 1.3, "tanh": 1.0, "sin_atan": 1.01}

    def paper_like(s, b2, m, r):  # sat worst everywhere, tanh ~ sin_atan
        return level[s] * (1 + m) * (b2 if b2 == 2.0 else 1.0) * (1 + 0.001 * r)

    def ours(s, b2, m, r):  # sat best, sin_atan 20 % above tanh
        return {"sat": 0.8, "tanh": 1.0, "sin_atan": 1.2}[s] * (1 + m) * (1 + 0.001 * r)

    def noisy(s, b2, m, r):
        return (1 + m) * (1.0 + 0.3 * math.sin(7 * m + 3 * r + len(s) + b2))

    got = {
        name: verdict(
            "table2-similar", ClaimInputs(studies={"study-saturations": saturations_study(f)})
        ).verdict
        for name, f in (("paper", paper_like), ("ours", ours), ("noisy", noisy))
    }
    assert got == {"paper": R, "ours": N, "noisy": INC}

    def mixed(s, b2, m, r):  # similar, but sat best
        return {"sat": 0.8, "tanh": 1.0, "sin_atan": 1.005}[s] * (1 + m) * (1 + 0.001 * r)

    v = verdict(
        "table2-similar", ClaimInputs(studies={"study-saturations": saturations_study(mixed)})
    )
    assert v.verdict == P and [c.passed for c in v.checks] == [True, False, False]


def knees_study(level: dict[str, float], lost: dict[str, int] | None = None, wobble=0.01) -> Study:
    """study-saturation-knees: 3 knees x 3 saturations x 10 replicates (a design drawn)."""
    rows = []
    for knee in ("knee 0.45", "knee 0.18", "knee 0.09"):
        for s in ("sat", "tanh", "sin_atan"):
            for r in range(10):
                bad = r < (lost or {}).get(s, 0) and knee == "knee 0.09"
                x = level[s] * (1 + wobble * math.sin(3 * r + len(s)))
                rows.append({"variant": "sin_atan", "saturation": s, "notes": knee, "seed": r,
                             "status": "diverged" if bad else "ok", "IAE": x})  # fmt: skip
    sp = spec(zip={"notes": ["knee 0.45", "knee 0.18", "knee 0.09"]},
              reference={"notes": "knee 0.18"}, reps=10)  # fmt: skip
    return Study("study-saturation-knees", pd.DataFrame(rows), ("notes",), spec=sp)


def test_table2_at_matched_knees_each_verdict():
    """Check (d) alone: sat worst at matched knees (reproduced), sat best (not reproduced),
    an interval across the margin (inconclusive); a saturation that loses tracking
    significantly more often than sat fails even where its kept IAE is lower."""

    def one(st):
        v = verdict("table2-similar", ClaimInputs(studies={"study-saturation-knees": st}))
        assert len(v.checks) == 1 and v.checks[0].text.startswith("(d) at matched knees")
        return v

    assert one(knees_study({"sat": 2.0, "tanh": 1.4, "sin_atan": 1.0})).verdict == R
    assert one(knees_study({"sat": 1.0, "tanh": 1.4, "sin_atan": 2.0})).verdict == N
    noisy = knees_study({"sat": 1.0, "tanh": 0.97, "sin_atan": 0.97}, wobble=0.3)
    assert one(noisy).verdict == INC
    v = one(knees_study({"sat": 2.0, "tanh": 1.4, "sin_atan": 1.0}, lost={"sin_atan": 8}))
    assert v.verdict == N and "lost tracking in 8/30 trials, sat in 0/30" in v.checks[0].text
    assert "8 excluded" in v.checks[0].text  # the pairs left out are counted
    v = one(knees_study({"sat": 2.0, "tanh": 1.4, "sin_atan": 1.0}, lost={"sin_atan": 1}))
    assert v.verdict == R  # 1/30 against 0/30 is no difference (Fisher p = 1)


# ----------------------------------------------------------------------------- chattering
def test_chattering_joint_two_decides_and_joint_one_is_undecided():
    def exp(u1, u2):
        m = {"controller": "grnn", "chatter_pct_u1": u1}
        if u2 is not None:
            m["chatter_pct_u2"] = u2
        return ClaimInputs(exp1={"grnn_smc": ok_run("grnn_smc", **m)})

    assert verdict("chattering", exp(10.0, 9.0)).verdict == R
    v = verdict("chattering", exp(10.0, 0.8))
    assert v.verdict == N and len(v.checks) == 1 and "calibrated" in v.note
    assert verdict("chattering", exp(10.0, None)).verdict == INC
    two = ClaimInputs(
        exp1={"grnn_smc": ok_run("grnn_smc", controller="grnn", chatter_pct_u2=9.0)},
        exp2={"sat": ok_run("sat", controller="grnn", chatter_pct_u2=50.0)},
    )
    assert verdict("chattering", two).verdict == P


def xi_inputs(chatter: tuple[float, float], xi="[1.0, 4.0]", scalar_u2=None, status="ok"):
    """Experiment 1's GRNN-SMC whose residual delta - delta_hat peaks at 1 and 4 after the
    first period (the eq. (31) rule's xi = [1, 4]), and study-xi-rule's one run."""
    t = np.linspace(0.0, 20.0, 201)
    d1 = np.where(t >= 10.0, np.sin(t), 9.0)  # the 9 before 10 s is the learning transient
    d2 = 4.0 * np.cos(t) * (t >= 10.0)
    ser = series(t, delta1=d1, delta2=d2, delta_hat1=0 * t, delta_hat2=0 * t)
    m = {"controller": "grnn"}
    if scalar_u2 is not None:
        m.update(chatter_pct_u1=10.0, chatter_pct_u2=scalar_u2)
    tab = pd.DataFrame([{"trial": "grnn_smc", "variant": "grnn_smc", "status": status,
                         "IAE": 1.0, "controller.gains.xi": xi, "chatter_pct_u1": chatter[0],
                         "chatter_pct_u2": chatter[1]}])  # fmt: skip
    st = Study("study-xi-rule", tab, ("controller.gains.xi",), spec=spec(design=False, reps=1))
    return ClaimInputs(exp1={"grnn_smc": ok_run("grnn_smc", ser, **m)},
                       studies={"study-xi-rule": st})  # fmt: skip


def test_chattering_with_xi_by_eq31_each_verdict():
    """Check (c): xi_i = max |delta_i - delta_hat_i| after the first period (here [1, 4]), then
    both joints' chattering decides; a study run at another xi gives no verdict on it."""
    assert math.isclose(th("chattering", "period"), 10.0)
    assert verdict("chattering", xi_inputs((10.0, 12.0), scalar_u2=9.0)).verdict == R
    assert verdict("chattering", xi_inputs((29.0, 42.0), scalar_u2=0.8)).verdict == N
    assert verdict("chattering", xi_inputs((10.0, 42.0), scalar_u2=9.0)).verdict == P
    v = verdict("chattering", xi_inputs((10.0, 12.0), xi="[1.0, 0.5]"))
    assert v.verdict == INC and "not the rule's xi" in v.checks[0].text
    assert "([0.99999,3.99987]" in v.checks[0].text  # the rule on the stored samples
    lost = verdict("chattering", xi_inputs((10.0, 12.0), status="diverged"))
    assert lost.verdict == N and "lost tracking" in lost.checks[0].text


# ----------------------------------------------------------------------------- convergence
def exact_runs(rises: dict[float, float], free: dict[float, float] | None = None) -> Study:
    """Exact-model runs whose V = L - 2/b2 falls, with one bump of the given relative size
    (``free``: the same on the Coulomb-free exact model)."""
    runs = []
    items = [(ts, b, False) for ts, b in rises.items()]
    items += [(ts, b, True) for ts, b in (free or {}).items()]
    for ts, bump, no_coulomb in items:
        t = np.linspace(0.0, 10.0, 201)
        v = np.exp(-t)  # V(0) = 1, through e1: V = e1^2 / 2 with r = 0 (L - 2/b2 = e^2 / 2)
        v[100:] += bump * np.exp(-t[100:] + t[100])
        e1 = np.sqrt(2.0 * v)
        cfg = {"timing": {"Ts": ts}, "controller": {"gains": {"b2": 5.0, "b3": 1.0, "b4": 1.0}}}
        if no_coulomb:
            cfg["plant"] = {"friction": {"coulomb_scale": 0.0}}
            cfg["controller"]["nominal"] = {"coulomb": [0.0, 0.0]}
        runs.append(ok_run(f"Ts={ts} free={no_coulomb}", series(t, e1=e1), cfg))
    return Study("study-exact-model", pd.DataFrame(), ("timing.Ts",), tuple(runs))


def test_convergence_is_judged_on_the_coulomb_free_exact_model():
    """With both exact models stored, (b) is decided on the Coulomb-free one; the sign()
    model's rises are shown, not decided (they come from the discontinuity at reversals)."""
    both = exact_runs({0.004: 0.5, 0.001: 0.5}, free={0.004: 0.0, 0.001: 0.0})
    v = verdict("asymptotic-convergence", ClaimInputs(studies={"study-exact-model": both}))
    (b,) = v.checks
    assert b.passed is True and "Coulomb-free" in b.text
    assert any("sign() Coulomb (shown, not decided)" in k for k, _ in v.numbers)
    bad = exact_runs({0.004: 0.0, 0.001: 0.0}, free={0.004: 0.2, 0.001: 0.2})
    v = verdict("asymptotic-convergence", ClaimInputs(studies={"study-exact-model": bad}))
    assert v.checks[0].passed is False  # the Coulomb-free rise decides, not the sign() one


def long_run(final: float) -> Study:
    t = np.linspace(0.0, 200.0, 2001)
    e = np.where(t <= 50.0, 1.0, final)
    return Study("study-long-run", pd.DataFrame(), (), (ok_run("grnn_smc", series(t, e1=e)),))


def test_convergence_each_verdict():
    t = np.linspace(0.0, 50.0, 501)
    falls = {"grnn_smc": ok_run("grnn_smc", series(t, e1=np.exp(-t / 10.0)))}
    grows = {"grnn_smc": ok_run("grnn_smc", series(t, e1=1.0 + t))}
    good = ClaimInputs(
        exp1=falls,
        studies={
            "study-exact-model": exact_runs({0.004: 0.0, 0.001: 0.0}),
            "study-long-run": long_run(0.1),
        },
    )
    assert verdict("asymptotic-convergence", good).verdict == R
    bad = ClaimInputs(
        exp1=grows,
        studies={
            "study-exact-model": exact_runs({0.004: 0.2, 0.001: 0.2}),
            "study-long-run": long_run(1.0),
        },
    )
    v = verdict("asymptotic-convergence", bad)
    assert v.verdict == N and "levels off" in v.checks[-1].text
    # only the exact model, whose rise is above the tolerance but shrinks with Ts: undecided
    shrink = ClaimInputs(studies={"study-exact-model": exact_runs({0.004: 0.2, 0.0005: 0.05})})
    assert verdict("asymptotic-convergence", shrink).verdict == INC
    # the non-adaptive SMC is not judged (the claim is about the proposed method)
    other = ClaimInputs(exp1={**falls, "nonadaptive_smc": grows["grnn_smc"]})
    assert verdict("asymptotic-convergence", other).verdict == R


def test_lyapunov_v_removes_the_floor_two_over_b2():
    from scararepro.report.rules import lyapunov_v

    s = series([0.0, 1.0], e1=np.array([0.0, 2.0]))
    run = ok_run("x", s, {"controller": {"gains": {"b2": 4.0, "b3": 1.0, "b4": 1.0}}})
    assert np.allclose(lyapunov_v(run), [0.0, 2.0])  # r = 0: L = 2/b2 + e^2/2


# ----------------------------------------------------------------------------- robustness
def twins(
    extra_g: dict[float, list[float]],
    extra_n: dict[float, list[float]],
    base: float = 100.0,
    lost_g: int = 0,
) -> Study:
    rows = []
    for var, extra in (("grnn_smc", extra_g), ("nonadaptive_smc", extra_n)):
        draws = len(next(iter(extra.values())))
        for k in range(draws):
            tc = 15.0 + k
            rows.append(
                {
                    "variant": var,
                    "plant.payload.change.mass": 0.5,
                    "plant.payload.change.time": tc,
                    "status": "ok",
                    "IAE": base,
                }
            )
            for mass, xs in extra.items():
                bad = var == "grnn_smc" and k < lost_g and mass == max(extra)
                rows.append(
                    {
                        "variant": var,
                        "plant.payload.change.mass": mass,
                        "plant.payload.change.time": tc,
                        "status": "diverged" if bad else "ok",
                        "IAE": base + xs[k],
                    }
                )
    return Study(
        "study-payload-twins",
        pd.DataFrame(rows),
        ("plant.payload.change.mass", "plant.payload.change.time"),
    )


def test_robustness_each_verdict():
    g = {1.0: [1.0, 1.2, 0.9, 1.1], 40.0: [10.0, 11.0, 9.0, 10.5]}
    n = {1.0: [3.0, 3.3, 2.9, 3.1], 40.0: [30.0, 31.0, 29.0, 30.5]}
    assert (
        verdict(
            "robustness-payload", ClaimInputs(studies={"study-payload-twins": twins(g, n)})
        ).verdict
        == R
    )
    v = verdict("robustness-payload", ClaimInputs(studies={"study-payload-twins": twins(n, g)}))
    assert v.verdict == N and "interpretation" in v.note
    # the paper step too small to test (extras 0.1 % of the IAE), the large one noisy
    tiny = {1.0: [0.1, 0.1, 0.1, 0.1], 40.0: [10.0, 40.0, 10.0, 40.0]}
    tiny_n = {1.0: [0.1, 0.1, 0.1, 0.1], 40.0: [40.0, 10.0, 40.0, 10.0]}
    v = verdict(
        "robustness-payload", ClaimInputs(studies={"study-payload-twins": twins(tiny, tiny_n)})
    )
    assert v.verdict == INC and "too small to test" in v.checks[1].text
    # GRNN better at the large change but loses tracking more often there: fails
    v = verdict(
        "robustness-payload", ClaimInputs(studies={"study-payload-twins": twins(g, n, lost_g=1)})
    )
    assert v.checks[0].passed is False and "lost tracking" in v.checks[0].text


def test_robustness_without_any_change_cannot_pass():
    """The old rule passed with no step at all; an extra IAE of 0 for both cannot be lower."""
    zero = {1.0: [0.0] * 4, 40.0: [0.0] * 4}
    v = verdict(
        "robustness-payload", ClaimInputs(studies={"study-payload-twins": twins(zero, zero)})
    )
    assert v.verdict != R


def range_study(extra: dict[str, float], lost_grnn: int = 0, wobble: float = 0.02) -> Study:
    """study-payload-range: 2 controllers x masses 0.5 (twin), 5, 20, 40 kg x 6 replicates;
    IAE = 10 + extra[controller] x mass (per replicate a small wobble)."""
    rows = []
    for v in ("grnn_smc", "nonadaptive_smc"):
        for mass in (0.5, 5.0, 20.0, 40.0):
            for r in range(6):
                x = 10.0 + extra[v] * mass * (1 + wobble * math.sin(5 * r + mass + len(v)))
                bad = v == "grnn_smc" and mass == 40.0 and r < lost_grnn
                rows.append({"variant": v, "plant.payload.mass": mass, "seed": r,
                             "status": "diverged" if bad else "ok", "IAE": x})  # fmt: skip
    sp = spec({"plant.payload.mass": [0.5, 5.0, 20.0, 40.0]},
              {"plant.payload.mass": 0.5}, reps=6)  # fmt: skip
    return Study("study-payload-range", pd.DataFrame(rows), ("plant.payload.mass",), spec=sp)


def test_robustness_constant_payload_range_each_verdict():
    """Check (c) alone: GRNN-SMC's extra IAE of a heavier constant payload against the SMC's
    on the same replicates; losing tracking significantly more often fails."""

    def one(st):
        v = verdict("robustness-payload", ClaimInputs(studies={"study-payload-range": st}))
        assert len(v.checks) == 1 and v.checks[0].text.startswith("(c) constant payload")
        return v

    assert one(range_study({"grnn_smc": 0.5, "nonadaptive_smc": 1.0})).verdict == R
    assert one(range_study({"grnn_smc": 1.0, "nonadaptive_smc": 0.5})).verdict == N
    assert one(range_study({"grnn_smc": 1.0, "nonadaptive_smc": 1.0}, wobble=0.5)).verdict == INC
    v = one(range_study({"grnn_smc": 0.5, "nonadaptive_smc": 1.0}, lost_grnn=6))
    assert v.verdict == N, v.checks[0].text
    assert "6 pairs left out" in v.checks[0].text and "grnn_smc 6/18" in v.checks[0].text


# ----------------------------------------------------------------------------- structure
def structure_study(iae: dict[str, list[list[float]]]) -> Study:
    """Five zip points; point 3 (index 2) is the paper's (points [3,3,2,2], spread 1, hidden 20)."""
    pts = [[2, 2, 2, 2], [3, 3, 2, 2], [3, 3, 2, 2], [3, 3, 2, 2], [4, 4, 3, 3]]
    spread, hidden = [1.0, 0.5, 1.0, 2.0, 1.0], [5, 10, 20, 40, 80]
    rows = []
    for var, per_point in iae.items():
        for i, xs in enumerate(per_point):
            for seed, x in enumerate(xs):
                rows.append(
                    {
                        "variant": var,
                        "seed": seed,
                        "status": "ok",
                        "IAE": x,
                        "controller.grnn.points": np.array(pts[i]),
                        "controller.grnn.spread": spread[i],
                        "controller.mlp.hidden": hidden[i],
                    }
                )
    swept = ("controller.grnn.points", "controller.grnn.spread", "controller.mlp.hidden")
    zipped = {"controller.grnn.spread": spread, "controller.mlp.hidden": hidden}
    sp = spec(zip=zipped, reference={"controller.mlp.hidden": 20})
    return Study("study-observer-structure", pd.DataFrame(rows), swept, spec=sp)


def exp1_cfgs() -> dict[str, Run]:
    cfg = {"controller": {"grnn": {"points": [3, 3, 2, 2], "spread": 1.0}, "mlp": {"hidden": 20}}}
    return {k: ok_run(k, None, cfg) for k in ("grnn_smc", "mlp_smc")}


def test_observer_structure_each_verdict():
    def pts(paper, best, noise=0.0):
        base = [paper + noise * (-1) ** s for s in range(4)]
        return [base, [best + noise * (-1) ** (s // 2) for s in range(4)], base, base, base]

    good = {"grnn_smc": pts(2.0, 1.0), "mlp_smc": pts(2.0, 1.5)}
    v = verdict(
        "observer-structure",
        ClaimInputs(exp1=exp1_cfgs(), studies={"study-observer-structure": structure_study(good)}),
    )
    assert v.verdict == R, [c.text for c in v.checks]
    flat = {
        "grnn_smc": [[2.0] * 4, [2.1] * 4, [1.9] * 4, [2.2] * 4, [2.3] * 4],
        "mlp_smc": [[2.0] * 4, [2.1] * 4, [1.9] * 4, [2.2] * 4, [2.3] * 4],
    }  # paper best
    v = verdict(
        "observer-structure",
        ClaimInputs(exp1=exp1_cfgs(), studies={"study-observer-structure": structure_study(flat)}),
    )
    assert v.verdict == N and "itself the best" in v.checks[0].text
    noisy = {"grnn_smc": pts(2.0, 1.9, noise=0.8), "mlp_smc": pts(2.0, 1.9, noise=0.8)}
    v = verdict(
        "observer-structure",
        ClaimInputs(exp1=exp1_cfgs(), studies={"study-observer-structure": structure_study(noisy)}),
    )
    assert v.verdict == INC, [c.text for c in v.checks]
    half = {"grnn_smc": good["grnn_smc"], "mlp_smc": flat["mlp_smc"]}
    v = verdict(
        "observer-structure",
        ClaimInputs(exp1=exp1_cfgs(), studies={"study-observer-structure": structure_study(half)}),
    )
    assert v.verdict == P


# ----------------------------------------------------------------------------- smoothness
def smooth_study(tv: dict[str, list[float]]) -> Study:
    """One run per saturation and condition; u1 a ramp-up/down with total variation tv * 1 s
    in [0, 1] s and again in [5, 6] s (the payload step at 5 s)."""
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.01), 10)
    runs = []
    for s, per_cond in tv.items():
        for c, x in enumerate(per_cond):
            u = np.zeros_like(t)
            for t0 in (0.0, 5.0):
                sel = (t >= t0) & (t <= t0 + 1.0)
                u[sel] = 0.5 * x * (1.0 - np.abs(2.0 * (t[sel] - t0) - 1.0))
            cfg = {
                "saturation": {"kind": s},
                "controller": {"gains": {"b2": float(c)}},
                "trajectory": {"initial_error": [0.05, -0.05]},
                "plant": {"payload": {"change": {"time": 5.0}}},
            }
            runs.append(ok_run(f"{s}-{c}", series(t, u1=u), cfg, saturation=s))
    return Study("study-smoothness", pd.DataFrame(), (), tuple(runs))


def test_windowed_total_variation_is_exact_on_a_triangle():
    from scararepro.report.rules import windowed_tv

    run = smooth_study({"sin_atan": [3.0]}).runs[0]
    assert math.isclose(windowed_tv(run.series, 0.0, 1.0), 3.0, rel_tol=1e-9)
    assert math.isclose(windowed_tv(run.series, 5.0, 1.0), 3.0, rel_tol=1e-9)


def test_smoothness_each_verdict():
    base = [10.0, 12.0, 8.0, 11.0]
    good = {"sin_atan": [x * 0.7 for x in base], "tanh": base, "sat": base}
    bad = {"sin_atan": [x * 1.1 for x in base], "tanh": base, "sat": base}
    noisy = {"sin_atan": [5.0, 15.0, 6.0, 14.0], "tanh": base, "sat": base}
    for tv, want in ((good, R), (bad, N), (noisy, INC)):
        v = verdict(
            "chattering-high-frequency", ClaimInputs(studies={"study-smoothness": smooth_study(tv)})
        )
        assert v.verdict == want, [c.text for c in v.checks]
    half = {"sin_atan": [x * 0.7 for x in base], "tanh": [x * 0.5 for x in base], "sat": base}
    assert (
        verdict(
            "chattering-high-frequency",
            ClaimInputs(studies={"study-smoothness": smooth_study(half)}),
        ).verdict
        == P
    )


# ----------------------------------------------------------------------------- alternative
def test_alternative_saturation_each_verdict_and_lost_tracking_is_counted():
    def similar(s, b2, m, r):
        return (1 + m) * {"sat": 1.0, "tanh": 1.02, "sin_atan": 1.04}[s] * (1 + 0.001 * r)

    def far(s, b2, m, r):
        return (1 + m) * {"sat": 1.0, "tanh": 1.0, "sin_atan": 1.5}[s]

    def noisy(s, b2, m, r):
        return (1 + m) * (1.0 + 0.6 * math.sin(5 * m + 2 * b2 + 3 * len(s)))

    st = {"study-saturations": saturations_study(similar, lost={("sat", 5.0, 2.0, 0)})}
    v = verdict("alternative-saturation", ClaimInputs(studies=st))
    assert v.verdict == R, [c.text for c in v.checks]
    assert "1 excluded" in v.checks[1].text and "sat 1/24" in v.checks[2].text
    st = {"study-saturations": saturations_study(far, lost={("sin_atan", 5.0, 2.0, 0)})}
    assert verdict("alternative-saturation", ClaimInputs(studies=st)).verdict == N
    st = {"study-saturations": saturations_study(noisy)}
    v = verdict("alternative-saturation", ClaimInputs(studies=st))
    assert v.verdict == INC, [c.text for c in v.checks]
    assert "condition" in v.checks[0].text  # the unit is the condition, n = 8


# ----------------------------------------------------------------------------- weight drift
def drift_study(bounded: list[float], unbounded: list[float], lost_b=0, lost_u=0) -> Study:
    rows = []
    for sig, xs, nl in (("saturation", bounded, lost_b), ("linear", unbounded, lost_u)):
        for k, x in enumerate(xs):
            cond = k % 2
            rows.append(
                {
                    "controller.adaptation_signal": sig,
                    "faults.rate": [0.01, 0.05][cond],
                    "seed": k // 2,
                    "status": "diverged" if k < nl else "ok",
                    "IAE": 1.0,
                    "w_norm_a_max": x,
                    "w_norm_b_max": 0.0,
                }
            )
    grid = {"controller.adaptation_signal": ["saturation", "linear"], "faults.rate": [0.01, 0.05]}
    return Study(
        "study-weight-drift",
        pd.DataFrame(rows),
        ("controller.adaptation_signal", "faults.rate"),
        spec=spec(grid),
    )


def test_weight_drift_each_verdict():
    u = [10.0, 12.0, 11.0, 13.0, 10.5, 12.5]
    u12 = u * 2
    cases = (
        (drift_study([x * 0.5 for x in u12], u12, lost_u=6), R),  # 0/12 against 6/12
        (drift_study([x * 0.5 for x in u], u, lost_u=2), P),  # 0/6 against 2/6: by chance
        (drift_study(u, u, lost_b=1, lost_u=1), N),
        (drift_study([5.0, 20.0, 6.0, 19.0, 5.5, 20.5], u), INC),  # noisy, nothing diverged
        (drift_study([x * 0.5 for x in u], u), P),  # smaller weights, no divergence to prevent
    )
    for st, want in cases:
        v = verdict("weight-drift", ClaimInputs(studies={"study-weight-drift": st}))
        assert v.verdict == want, [c.text for c in v.checks]


# ----------------------------------------------------------------------------- estimation
def test_estimation_each_verdict():
    t = np.linspace(0.0, 50.0, 5001)
    d1, d2 = np.sin(t), 10.0 * np.cos(0.5 * t)
    good = series(t, delta1=d1, delta2=d2, delta_hat1=d1 * 0.9, delta_hat2=d2 * 1.1)
    none = series(t, delta1=d1, delta2=d2, delta_hat1=0 * t, delta_hat2=0 * t)
    exact = series(t, delta1=0 * t, delta2=0 * t, delta_hat1=0 * t, delta_hat2=0 * t)
    half = series(t, delta1=d1, delta2=d2, delta_hat1=d1, delta_hat2=-d2)
    for s, want in ((good, R), (none, N), (exact, INC), (half, P)):
        v = verdict("mismatch-estimation", ClaimInputs(exp1={"grnn_smc": ok_run("grnn_smc", s)}))
        assert v.verdict == want, [c.text for c in v.checks]
    old = series(t)  # a series stored before delta existed: not assessed, with the reason
    v = verdict("mismatch-estimation", ClaimInputs(exp1={"grnn_smc": ok_run("grnn_smc", old)}))
    assert v.verdict == NA and "rerun" in v.note


def test_delta_of_an_exact_model_is_zero_and_of_the_paper_scenario_is_not():
    """delta_along_run against its definition: zero when the plant is the controller's model."""
    from scararepro.config import TrialConfig
    from scararepro.core.mismatch import delta_along_run

    rng = np.random.default_rng(0)
    q, dq, u = rng.normal(size=(50, 2)), rng.normal(size=(50, 2)), 10 * rng.normal(size=(50, 2))
    t = np.linspace(0.0, 1.0, 50)
    exact = TrialConfig.model_validate(
        {
            "name": "x",
            "plant": {
                "coriolis": "printed",
                "payload": {"mass": 0.0},
                "friction": {"viscous_scale": 1.0, "coulomb_scale": 1.0, "coulomb_width": 0.0},
            },
        }
    )
    assert np.max(np.abs(delta_along_run(exact, t, q, dq, u))) < 1e-12
    from scararepro.core.model import forward_dynamics, nominal_params
    from scararepro.core.scenario import plant_params

    cfg = TrialConfig.model_validate({"name": "y", "plant": {"payload": {"mass": 2.0}}})
    got = delta_along_run(cfg, t, q, dq, u)
    k = 7
    want = forward_dynamics(q[k], dq[k], u[k], plant_params(cfg, 2.0)) - forward_dynamics(
        q[k], dq[k], u[k], nominal_params(cfg.controller.model_coriolis)
    )
    assert np.allclose(got[k], want, rtol=1e-12, atol=1e-12) and np.abs(got).max() > 0.01


# ----------------------------------------------------------------------------- initial error
def test_initial_error_maximum_each_verdict():
    t = np.linspace(0.0, 50.0, 501)

    def study(peaks: dict[str, tuple[float, float]]) -> Study:
        runs = []
        for s, (early, late) in peaks.items():
            e = np.where(t < 2.0, early, np.where((t > 30) & (t < 31), late, 0.1))
            runs.append(ok_run(s, series(t, e1=e), saturation=s))
        return Study("study-initial-error", pd.DataFrame(), (), tuple(runs))

    for peaks, want in (
        ({"sat": (2.0, 1.0), "tanh": (2.0, 1.0)}, R),
        ({"sat": (1.0, 2.0), "tanh": (1.0, 2.0)}, N),
        ({"sat": (1.0, 1.01), "tanh": (1.0, 0.99)}, INC),
        ({"sat": (2.0, 1.0), "tanh": (1.0, 2.0)}, P),
    ):
        v = verdict(
            "initial-error-maximum", ClaimInputs(studies={"study-initial-error": study(peaks)})
        )
        assert v.verdict == want, [c.text for c in v.checks]


# ----------------------------------------------------------------------------- distributions
def test_error_distributions_each_verdict():
    t = np.linspace(0.0, 50.0, 5001)
    wave = np.abs(np.sin(3 * t))

    def runs(g, n, sat, tanh, sin):
        e1 = {
            "grnn_smc": ok_run("grnn_smc", series(t, e1=g * wave)),
            "nonadaptive_smc": ok_run("nonadaptive_smc", series(t, e1=n * wave)),
        }
        e2 = {
            k: ok_run(k, series(t, e1=f * wave))
            for k, f in (("sat", sat), ("tanh", tanh), ("sin_atan", sin))
        }
        return ClaimInputs(exp1=e1, exp2=e2)

    assert verdict("error-distributions", runs(0.5, 1.0, 1.0, 1.0, 1.02)).verdict == R
    assert verdict("error-distributions", runs(1.0, 0.5, 1.0, 1.0, 2.0)).verdict == N
    # per-period scale that varies: the intervals cross the margins
    k = np.floor(t / 10.0)
    jitter = 1.0 + 0.5 * np.where(k % 2 == 0, 1.0, -1.0)
    e1 = {
        "grnn_smc": ok_run("g", series(t, e1=0.95 * wave * jitter)),
        "nonadaptive_smc": ok_run("n", series(t, e1=wave)),
    }
    e2 = {
        "sat": ok_run("s", series(t, e1=wave)),
        "tanh": ok_run("t", series(t, e1=wave)),
        "sin_atan": ok_run("a", series(t, e1=1.1 * wave * jitter)),
    }
    v = verdict("error-distributions", ClaimInputs(exp1=e1, exp2=e2))
    assert v.verdict == INC, [c.text for c in v.checks]
    assert verdict("error-distributions", runs(0.5, 1.0, 1.0, 1.0, 2.0)).verdict == P


# ----------------------------------------------------------------------------- low-pass
def test_filtered_torque_is_the_drives_first_order_lag():
    """Against the closed form of a first-order lag driven by a held step: 1 - exp(-w t)."""
    from scararepro.report.rules import filtered_torque

    ts, f = 0.001, 20.0
    tau = filtered_torque(np.ones((101, 2)), ts, f)
    k = np.arange(101)
    assert np.allclose(tau[:, 0], 1.0 - np.exp(-2 * np.pi * f * ts * k), atol=1e-12)


def test_low_pass_each_verdict():
    t = np.round(np.arange(0.0, 5.0 + 1e-9, 0.001), 10)
    chatter = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)  # a 500 Hz square wave
    u = 10.0 * np.sin(t) + chatter

    def study(idx0: float, iae_filtered: float) -> Study:
        base = ok_run(
            "none",
            series(t, u1=u, u2=u),
            {"plant": {"actuator": None}},
            chatter_pct_u1=idx0,
            chatter_pct_u2=idx0,
            IAE=1.0,
        )
        filt = ok_run(
            "20",
            series(t, u1=u, u2=u),
            {"plant": {"actuator": {"bandwidth": 20.0}}, "timing": {"Ts": 0.001}},
            IAE=iae_filtered,
        )
        return Study("study-low-pass", pd.DataFrame(), (), (base, filt))

    assert (
        verdict(
            "low-pass-filter", ClaimInputs(studies={"study-low-pass": study(10.0, 1.05)})
        ).verdict
        == R
    )
    assert (
        verdict(
            "low-pass-filter", ClaimInputs(studies={"study-low-pass": study(10.0, 3.0)})
        ).verdict
        == N
    )
    assert (
        verdict("low-pass-filter", ClaimInputs(studies={"study-low-pass": study(0.5, 1.0)})).verdict
        == INC
    )


# ----------------------------------------------------------------------------- scenario
def test_a_modified_scenario_is_judged_under_its_own_name():
    inp = ClaimInputs(
        exp1={"grnn_smc": ok_run("grnn_smc", controller="grnn", chatter_pct_u2=9.0)},
        scenario="modified scenario (exp1-controllers: --set plant.delay.command=2)",
    )
    v = verdict("chattering", inp)
    assert v.scenario.startswith("modified scenario") and v.verdict == R
    assert verdict("weight-drift", inp).scenario == "paper scenario"  # a study: its own design
