"""The claim rules: one function per claim of ``scararepro/data/claims.yaml``. Pure.

Each rule takes the claim's threshold values (``{name: value}``) and the
:class:`~scararepro.report.inputs.ClaimInputs`, and returns an :class:`Outcome`: the checks
(each passed, failed or undecided), the numbers behind them and a note. The registry
(:mod:`scararepro.report.registry`) turns it into a verdict. A rule never reads a file; it
reads its thresholds from the claims file, never from code.

Unit of analysis: every check sentence names it and gives ``n`` at that unit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scararepro.core.conditions import LOWER, NO_PRACTICAL_DIFFERENCE, UnitComparison, compare_pair
from scararepro.core.exclusion import count_test, lost_counts
from scararepro.core.stats import EQUIVALENCE_ALPHA
from scararepro.report.claims import (
    ADAPTIVE_TRIAL,
    BASELINE_TRIAL,
    MLP_TRIAL,
    PROPOSED_SATURATION,
    Check,
    _fmt,
    effective_iae,
    error_norm_series,
    lyapunov_trace,
    period_means,
    running_rise,
)
from scararepro.report.decide import Decision, from_outcome, lower_by, rel, within
from scararepro.report.inputs import ClaimInputs, Run, Study, config_value, paper_trial_config
from scararepro.sweeps.spec import SweepSpec
from scararepro.sweeps.summaries import lost_mask, rule_text

Th = Mapping[str, float]
OTHER_SATURATIONS = ("tanh", "sat")
#: The saturations the paper finds better than sat (Table 2).
BELOW_SAT = ("tanh", PROPOSED_SATURATION)
SATURATION_NAMES = ("sat", "tanh", PROPOSED_SATURATION)


@dataclass
class Outcome:
    """What a rule found: its checks, the numbers behind them, a note."""

    checks: list[Check] = field(default_factory=list)
    numbers: list[tuple[str, str]] = field(default_factory=list)
    note: str = ""

    def add(self, text: str, passed: bool | None) -> None:
        self.checks.append(Check(text, passed))

    def num(self, key: str, value: Any) -> None:
        self.numbers.append((key, value if isinstance(value, str) else _fmt(float(value))))


def _state(passed: bool | None) -> str:
    return "passes" if passed is True else "fails" if passed is False else "undecided"


def _comp_text(c: UnitComparison) -> str:
    """``+x % [lo, hi] (90 %), n = k conditions, m excluded (why)``."""
    est = c.test.rel_mean if hasattr(c.test, "rel_mean") else math.nan
    ex = "; ".join(f"{e.label}: {e.reason}" for e in c.excluded[:4])
    more = f" (+{len(c.excluded) - 4} more)" if len(c.excluded) > 4 else ""
    excl = f", {c.n_excluded} excluded ({ex}{more})" if c.excluded else ""
    return (
        f"mean relative difference {est:+.1%} [{c.rel_low_decision:+.1%}, "
        f"{c.rel_high_decision:+.1%}] (90 %), n = {c.n} ({c.label}){excl}: "
        f"{c.decision}"
    )


def study_lost(st: Study) -> np.ndarray:
    """The tracking-lost mask of every row of ``st``'s table under the study's own rule.

    The one rule of every study and verdict (:func:`scararepro.sweeps.summaries.lost_mask`,
    :mod:`scararepro.core.exclusion`): diverged, IAE not finite, or IAE above the study's
    stated multiple (``exclusion.factor``, default 10) of the mean IAE of its reference point
    (``exclusion.reference``). It is computed on the whole table, so that a rule's subset
    (one gain, one mass) keeps the reference it has in the study's own tables. A study
    without a spec (or without a reference point) gets only the first two parts.
    """
    spec = st.spec if st.spec is not None else SweepSpec()
    return lost_mask(st.table.reset_index(drop=True), spec)


def _tab(st: Study) -> Any:
    """``st``'s table (index reset) with its tracking-lost mask in the column ``__lost__``."""
    return st.table.reset_index(drop=True).assign(__lost__=study_lost(st))


def _lost(df: Any) -> np.ndarray:
    """The ``__lost__`` column of a table from :func:`_tab` (a subset keeps its rows')."""
    return df["__lost__"].to_numpy(bool)


def _rule_of(st: Study) -> str:
    return rule_text(st.spec if st.spec is not None else SweepSpec())


def lost_line(out: Outcome, st: Study, df: Any, by: str = "variant") -> None:
    """One number beside the verdict: ``st``'s tracking-lost counts per level of ``by`` in
    ``df`` (a :func:`_tab` table or subset), and the rule that gave them."""
    if df.empty or by not in df.columns:
        return
    counts = lost_counts(df, [by], _lost(df))
    text = ", ".join(
        f"{c.group[0]} {c.lost}/{c.trials}" + (f" ({c.diverged} diverged)" if c.diverged else "")
        for c in counts
    )
    # the rule goes in the key (a text cell that wraps), the counts in the value (a number
    # cell that does not: a sentence there widened the PDF's table past the page)
    out.num(f"{st.name}: trials that lost tracking, per {by.rsplit('.', 1)[-1]} "
            f"({_rule_of(st)})", text)  # fmt: skip


def run_lost(st: Study) -> dict[str, bool]:
    """Per stored run (by trial name): lost tracking under the study's rule.

    The mask of :func:`study_lost` where the table lists the run; a run the table does not
    list (a test's runs-only study) is lost when it is not ``ok`` or its IAE is not finite.
    """
    out: dict[str, bool] = {}
    if "trial" in st.table.columns and len(st.table):
        out = dict(zip(st.table["trial"].astype(str), study_lost(st), strict=True))
    for r in st.runs:
        if r.name not in out:
            iae = r.metrics.get("IAE")
            bad = iae is not None and not math.isfinite(float(iae))
            out[r.name] = r.metrics.get("status") != "ok" or bad
    return out


def run_lost_line(out: Outcome, st: Study, by: Callable[[Run], str]) -> dict[str, bool]:
    """:func:`run_lost` of ``st``, with its counts per ``by(run)`` as one number."""
    lost = run_lost(st)
    groups: dict[str, list[bool]] = {}
    for r in st.runs:
        groups.setdefault(by(r), []).append(lost[r.name])
    if groups:
        text = ", ".join(f"{k} {sum(v)}/{len(v)}" for k, v in sorted(groups.items()))
        out.num(f"{st.name}: trials that lost tracking ({_rule_of(st)})", text)
    return lost


def judge(out: Outcome, text: str, c: UnitComparison, want: str) -> bool | None:
    """One check from a comparison: passes when its decision is ``want``, undecided when it
    is inconclusive; the sentence gives the interval, n at the unit and every exclusion."""
    ok = from_outcome(c.decision, want)
    out.add(f"{text}: {_comp_text(c)} -> {_state(ok)}", ok)
    return ok


def unit_of(st: Study) -> str:
    """The unit of analysis the study states (``condition`` unless it has a replicate
    design and says ``replicate``: docs/sweeps.md)."""
    return st.spec.analysis_unit if st.spec is not None else "condition"


def _varying(df: Any, keys: Sequence[str], skip: Sequence[str] = ()) -> list[str]:
    """Swept keys present in ``df`` that take more than one value (the condition keys)."""
    return [
        k for k in keys if k in df.columns and k not in skip and df[k].astype(str).nunique() > 1
    ]


# ----------------------------------------------------------------------------- Table 1
def _table1(metric: str, th: Th, inp: ClaimInputs) -> Outcome:
    out = Outcome()
    m = th["margin"]
    pairs = (
        (ADAPTIVE_TRIAL, MLP_TRIAL),
        (ADAPTIVE_TRIAL, BASELINE_TRIAL),
        (MLP_TRIAL, BASELINE_TRIAL),
    )
    for k in (BASELINE_TRIAL, ADAPTIVE_TRIAL, MLP_TRIAL):
        if k in inp.exp1:
            out.num(
                f"Experiment 1 ({inp.scenario}): {metric} {k}",
                effective_iae(inp.exp1[k].metrics, metric),
            )
    st = inp.study("study-controllers")
    sub = None
    if st is not None and {"variant", "seed", metric}.issubset(st.table.columns):
        g = _paper_gains(inp)
        df = _tab(st)
        sel = np.ones(len(df), bool)
        for k in ("b3", "b4"):
            col = f"controller.gains.{k}"
            if col in df.columns and g.get(k) is not None:
                sel &= np.isclose(df[col].to_numpy(float), float(g[k]))
        sub = df[sel].reset_index(drop=True)
        if sub.empty or sub["variant"].nunique() < 3:
            sub = None
    if st is not None and sub is not None:
        unit = unit_of(st)
        what = (
            "noise, MLP initial weights and the replicate design's draws"
            if st.spec is not None and st.spec.drawn_keys
            else "noise and MLP initial weights only: no replicate design, so the condition "
            "(the one grid point) is the unit and n = 1"
        )
        out.num(
            "unit of analysis",
            f"{'replicate' if unit == 'replicate' else 'condition'} of {st.name} at the paper "
            f"gains ({what}), paired on seed",
        )
        lost_line(out, st, sub)
        for a, b in pairs:
            c = compare_pair(
                sub, "variant", b, a, metric, unit=unit, pair_on=("seed",), lost=_lost(sub),
                margin=m,
            )  # fmt: skip
            judge(out, f"{a} {metric} lower than {b} by more than {m:.0%}", c, LOWER)
            out.num(
                f"{st.name}: mean {metric} {a} / {b}",
                f"{_fmt(c.test.mean_y)} / {_fmt(c.test.mean_x)}",
            )
        return out
    if not all(k in inp.exp1 for k in (ADAPTIVE_TRIAL, MLP_TRIAL, BASELINE_TRIAL)):
        out.note = "neither study-controllers nor all three trials of Experiment 1 in our results"
        return out
    out.num("unit of analysis", "the trial of Experiment 1 (n = 1; study-controllers absent)")
    for a, b in pairs:
        xa, xb = (effective_iae(inp.exp1[k].metrics, metric) for k in (a, b))
        ok: bool | None
        if math.isinf(xa) or math.isinf(xb):
            ok = math.isinf(xb) and not math.isinf(xa)
            txt = "a diverged trial counts as the largest error"
        else:
            dec = lower_by([rel(xa, xb)], m)
            ok, txt = dec.passed, dec.interval()
        out.add(
            f"{a} {metric} ({_fmt(xa)}) lower than {b} ({_fmt(xb)}) by more than {m:.0%}: "
            f"{txt} -> {_state(ok)}",
            ok,
        )
    return out


def _paper_gains(inp: ClaimInputs) -> dict[str, Any]:
    run = inp.exp1.get(ADAPTIVE_TRIAL)
    cfg = run.config if run is not None else None
    if cfg is None:
        cfg = paper_trial_config("exp1-controllers", ADAPTIVE_TRIAL)
    g = config_value(cfg, "controller.gains", {}) or {}
    return {k: g.get(k) for k in ("b2", "b3", "b4")}


def rule_table1_order(th: Th, inp: ClaimInputs) -> Outcome:
    """``table1-order``: IAE, GRNN-SMC < MLP-SMC < non-adaptive SMC, by a margin."""
    return _table1("IAE", th, inp)


def rule_table1_itae_order(th: Th, inp: ClaimInputs) -> Outcome:
    """``table1-itae-order``: the same on ITAE."""
    return _table1("ITAE", th, inp)


# ----------------------------------------------------------------------------- Table 2
def _sat_condition_means(st: Study) -> Any:
    """Mean IAE per (b2, payload, saturation) of study-saturations, over conditions where no
    trial lost tracking (a gain that loses the arm in some repetition is no tuning choice,
    and a mean over its survivors would compare the lucky draws)."""
    df = _tab(st)
    keys = [k for k in ("controller.gains.b2", "plant.payload.mass") if k in df.columns]
    g = df.assign(__bad__=_lost(df) | (df["status"] != "ok").to_numpy())
    g = g.groupby([*keys, "saturation"])
    means = g["IAE"].mean().where(~g["__bad__"].any())
    return means.dropna(), keys


def rule_table2_similar(th: Th, inp: ClaimInputs) -> Outcome:
    """``table2-similar``: tanh ~ sin(atan); sat the largest at equal gains and at best gains."""
    out = Outcome()
    ms, m = th["margin_similar"], th["margin"]
    e2 = {k: inp.exp2[k] for k in SATURATION_NAMES if k in inp.exp2}
    iae = {k: effective_iae(r.metrics) for k, r in e2.items()}
    for k, v in iae.items():
        out.num(f"Experiment 2 ({inp.scenario}): IAE {k}", v)
    st = inp.study("study-saturations")
    b2 = _exp2_value(inp, "controller.gains.b2")
    # (a) similar
    done = False
    at_b2 = _study_at(st, "controller.gains.b2", b2)
    if at_b2 is not None:
        conds = _varying(at_b2, st.swept, ("saturation.kind", "controller.gains.b2"))  # type: ignore[union-attr]
        c = compare_pair(
            at_b2, "saturation", "tanh", PROPOSED_SATURATION, "IAE", unit="condition",
            conditions=conds, lost=_lost(at_b2), margin=ms,
        )  # fmt: skip
        lost_line(out, st, _tab(st), "saturation")  # type: ignore[arg-type]
        judge(
            out,
            f"(a) IAE(sin_atan) / IAE(tanh) - 1 within \u00b1{ms:.0%} ({st.name} at "  # type: ignore[union-attr]
            f"b2 = {b2:g})",
            c,
            NO_PRACTICAL_DIFFERENCE,
        )
        done = True
    if not done:
        if {"tanh", PROPOSED_SATURATION} <= set(iae):
            dec = within([rel(iae[PROPOSED_SATURATION], iae["tanh"])], ms)
            out.add(
                f"(a) IAE(sin_atan) / IAE(tanh) - 1 within \u00b1{ms:.0%} (Experiment 2, "
                f"n = 1): {dec.interval()} -> {_state(dec.passed)}",
                dec.passed,
            )
    # (b) sat largest at equal gains: study-saturations at the paper's b2 (else Experiment 2)
    at_b2 = _study_at(st, "controller.gains.b2", b2)
    if at_b2 is not None:
        conds = _varying(at_b2, st.swept, ("saturation.kind", "controller.gains.b2"))  # type: ignore[union-attr]
        lost = _lost(at_b2)
        comps = [
            compare_pair(
                at_b2,
                "saturation",
                "sat",
                o,
                "IAE",
                unit="condition",
                conditions=conds,
                lost=lost,
                margin=m,
            )
            for o in BELOW_SAT
        ]
        ok = _all_states([from_outcome(c.decision, LOWER) for c in comps])
        out.add(
            f"(b) at equal gains ({st.name}, b2 = {b2:g}) tanh and sin_atan lower than sat by "  # type: ignore[union-attr]
            f"more than {m:.0%}: tanh {_comp_text(comps[0])}; sin_atan "
            f"{_comp_text(comps[1])} -> {_state(ok)}",
            ok,
        )
    elif set(SATURATION_NAMES) <= set(iae):
        ok = _all_states([_lower_single(iae[o], iae["sat"], m).passed for o in BELOW_SAT])
        out.add(
            f"(b) at equal gains (Experiment 2, n = 1) tanh and sin_atan lower than sat by more "
            f"than {m:.0%}: tanh {_single(iae['tanh'], iae['sat'])}, sin_atan "
            f"{_single(iae[PROPOSED_SATURATION], iae['sat'])} -> {_state(ok)}",
            ok,
        )
    if set(SATURATION_NAMES) <= set(iae):
        lo, hi = sorted((iae["tanh"], iae["sat"]))
        out.num(
            "Experiment 2: sin_atan between tanh and sat (shown, not decided)",
            "yes" if lo <= iae[PROPOSED_SATURATION] <= hi else "no",
        )
    # (c) each at its own best gain, per payload mass (the unit)
    if st is not None and {"saturation", "controller.gains.b2"}.issubset(st.table.columns):
        means, keys = _sat_condition_means(st)
        frame = means.unstack("saturation")
        other_keys = [k for k in keys if k != "controller.gains.b2"]
        best = frame.groupby(other_keys).min() if other_keys else frame.min().to_frame().T
        if set(SATURATION_NAMES) <= set(best.columns):
            decs = [lower_by((best[o] / best["sat"] - 1.0).tolist(), m) for o in BELOW_SAT]
            ok = _all_states([d.passed for d in decs])
            out.add(
                f"(c) each saturation at its best b2 of {st.name}, per payload mass: tanh and "
                f"sin_atan lower than sat by more than {m:.0%}: tanh {decs[0].interval()}, "
                f"sin_atan {decs[1].interval()} -> {_state(ok)}",
                ok,
            )
            for s in SATURATION_NAMES:
                out.num(
                    f"{st.name}: best mean IAE of {s} per payload mass",
                    ", ".join(_fmt(float(x)) for x in best[s]),
                )
    _knees_check(out, m, inp.study("study-saturation-knees"))
    if not out.checks:
        out.note = "Experiment 2 and study-saturations not in our results"
    return out


def _knees_check(out: Outcome, m: float, st: Study | None) -> None:
    """(d) at matched knees (study-saturation-knees): tanh and sin_atan lower than sat by
    more than ``m``; a saturation that lost tracking in more trials than sat (Fisher's exact
    test, p < alpha; unit: the trial) fails: a lost trial's error is the largest."""
    if st is None or not {"saturation", "notes", "seed", "IAE"}.issubset(st.table.columns):
        return
    df = _tab(st)
    if not set(SATURATION_NAMES) <= set(df["saturation"]):
        return
    lost_line(out, st, df, "saturation")
    n_lost = {s: int(_lost(df)[(df["saturation"] == s).to_numpy()].sum()) for s in SATURATION_NAMES}
    parts, states = [], []
    for o in BELOW_SAT:
        c = compare_pair(
            df, "saturation", "sat", o, "IAE", unit=unit_of(st), conditions=["notes"],
            pair_on=("seed",), lost=_lost(df), margin=m,
        )  # fmt: skip
        ok = from_outcome(c.decision, LOWER)
        n_o, n_s = (int((df["saturation"] == s).sum()) for s in (o, "sat"))
        ct = count_test(n_lost[o], n_o, n_lost["sat"], n_s)
        more = n_lost[o] > n_lost["sat"] and ct.p < EQUIVALENCE_ALPHA
        if more:
            ok = False
        parts.append(
            f"{o} {_comp_text(c)}"
            + (
                f"; lost tracking in {n_lost[o]}/{n_o} trials, sat in {n_lost['sat']}/{n_s} "
                f"(Fisher p = {ct.p:.3g})"
                if n_lost[o] or n_lost["sat"]
                else ""
            )
        )
        states.append(ok)
    ok_all = _all_states(states)
    out.add(
        f"(d) at matched knees ({st.name}: each saturation at the b2 that puts its 90 % knee "
        f"at the same |r|): tanh and sin_atan lower than sat by more than {m:.0%}, and lost "
        f"tracking no more often: {'; '.join(parts)} -> {_state(ok_all)}",
        ok_all,
    )
    kept = df[(df["status"] == "ok").to_numpy() & ~_lost(df)]
    for (knee, s), v in kept.groupby(["notes", "saturation"])["IAE"].mean().items():
        out.num(f"{st.name}: mean IAE {s} at {knee} (kept trials)", v)


def _study_at(st: Study | None, key: str, value: Any) -> Any:
    """The rows of ``st``'s table at ``key == value`` with all three saturations, or None."""
    if st is None or not {"saturation", key}.issubset(st.table.columns) or value is None:
        return None
    sub = _tab(st)
    sub = sub[np.isclose(sub[key].to_numpy(float), float(value))].reset_index(drop=True)
    if sub.empty or not set(SATURATION_NAMES) <= set(sub["saturation"]):
        return None
    return sub


def _all_states(states: Sequence[bool | None]) -> bool | None:
    """All True -> True; any False -> False; else None."""
    if any(s is False for s in states):
        return False
    return True if all(s is True for s in states) else None


def _exp2_value(inp: ClaimInputs, key: str) -> Any:
    run = inp.exp2.get(PROPOSED_SATURATION)
    cfg = run.config if run is not None else None
    if cfg is None:
        cfg = paper_trial_config("exp2-saturations", PROPOSED_SATURATION)
    return config_value(cfg, key)


def _lower_single(a: float, b: float, margin: float) -> Decision:
    """One-run directional decision; a diverged (inf) ``a`` fails, an inf ``b`` passes."""
    if math.isinf(a) or math.isinf(b):
        ok = math.isinf(b) and not math.isinf(a)
        return Decision(ok, "diverged", math.nan, math.nan, math.nan, 1, margin)
    return lower_by([rel(a, b)], margin)


def _single(a: float, b: float) -> str:
    r = rel(a, b)
    return "diverged" if math.isnan(r) else f"{r:+.1%}"


# ----------------------------------------------------------------------------- chattering
def rule_chattering(th: Th, inp: ClaimInputs) -> Outcome:
    """``chattering``: the GRNN-SMC trials' chattering index in the band; joint 2 decides."""
    out = Outcome()
    lo, hi, cal = th["low"], th["high"], int(th["calibrated_joint"])
    calibrated: list[str] = []
    runs = [(f"exp1-controllers/{k}", r) for k, r in inp.exp1.items()]
    runs += [(f"exp2-saturations/{k}", r) for k, r in inp.exp2.items()]
    for label, r in runs:
        if r.metrics.get("controller") != "grnn" or not r.ok:
            continue
        for i in (1, 2):
            v = r.metrics.get(f"chatter_pct_u{i}")
            if v is None:
                continue
            v = float(v)
            inside = lo <= v <= hi
            out.num(f"{label} u{i} chatter %", v)
            if i == cal:
                calibrated.append(f"{label} u{i} {v:.3g} %")
                continue
            out.add(
                f"{label}: u{i} chatter {v:.3g} % {'within' if inside else 'outside'} "
                f"[{lo:g}, {hi:g}] %",
                inside,
            )
    _xi_rule_check(out, th, inp)
    if calibrated:
        out.note = (
            f"Joint {cal} is not judged ({', '.join(calibrated)}): xi was calibrated "
            "on it (docs/model.md 4)."
        )
        if not out.checks:
            out.add(f"only the calibrated joint {cal} was measured: undecided", None)
    if not out.checks:
        out.note = "no GRNN-SMC trial with status ok in our results"
    return out


def xi_by_eq31(series: Any, start: float) -> list[float]:
    """Per joint: the smallest ``xi_i`` with eq. (31)'s ``Delta_i <= 0`` at every stored
    sample from ``start`` on, i.e. ``max |delta_i - delta_hat_i|`` (NaN without delta).

    >>> import pandas as pd
    >>> s = pd.DataFrame({"t": [0.0, 1.0, 2.0], "delta1": [9.0, 1.0, -2.0],
    ...     "delta_hat1": [0.0, 0.5, -1.0], "delta2": [0.0] * 3, "delta_hat2": [0.0] * 3})
    >>> xi_by_eq31(s, 1.0)
    [1.0, 0.0]
    """
    t = series["t"].to_numpy(float)
    out = []
    for i in (1, 2):
        if f"delta{i}" not in series:
            out.append(math.nan)
            continue
        eps = (series[f"delta{i}"] - series[f"delta_hat{i}"]).to_numpy(float)[t >= start]
        eps = eps[np.isfinite(eps)]
        out.append(float(np.abs(eps).max()) if eps.size else math.nan)
    return out


def _xi_of(v: Any) -> list[float] | None:
    """A stored ``controller.gains.xi`` cell (a number, a list, or its text) as two values."""
    import json

    if isinstance(v, str):
        try:
            v = json.loads(v)
        except ValueError:
            return None
    if isinstance(v, int | float):
        return [float(v)] * 2
    if isinstance(v, list | tuple | np.ndarray) and len(v) == 2:
        return [float(x) for x in v]
    return None


def _xi_rule_check(out: Outcome, th: Th, inp: ClaimInputs) -> None:
    """(c) per-joint xi by eq. (31) (study-xi-rule): both joints' chattering in the band."""
    st = inp.study("study-xi-rule")
    col = "controller.gains.xi"
    if st is None or not {col, "chatter_pct_u1", "chatter_pct_u2"}.issubset(st.table.columns):
        return
    df = _tab(st)
    row = df.iloc[0]
    xi = _xi_of(row[col])
    g = inp.exp1.get(ADAPTIVE_TRIAL)
    want = xi_by_eq31(g.series, th["period"]) if g is not None and g.series is not None else None
    lo, hi = th["low"], th["high"]
    head = f"(c) per-joint xi by eq. (31) ({st.name}, xi = {_value(xi)})"
    if xi is None:
        out.add(f"{head}: the study's xi is not a per-joint pair -> undecided", None)
        return
    if want is not None and all(math.isfinite(w) for w in want):
        out.num(
            f"eq. (31) rule on {ADAPTIVE_TRIAL} of Experiment 1: max |delta_i - delta_hat_i| "
            f"after {th['period']:g} s",
            ", ".join(_fmt(w) for w in want),
        )
        if any(abs(rel(x, w)) > th["xi_tol"] for x, w in zip(xi, want, strict=True)):
            rule_xi = _value([round(w, 5) for w in want])
            out.add(
                f"{head}: not the rule's xi for this Experiment 1 ({rule_xi}, "
                f"tolerance {th['xi_tol']:.0%}): set controller.gains.xi in "
                "configs/studies/xi-rule.yaml to it -> undecided",
                None,
            )
            return
    if bool(row["__lost__"]):
        out.add(f"{head}: lost tracking -> fails", False)
        return
    for i in (1, 2):
        v = float(row[f"chatter_pct_u{i}"])
        inside = lo <= v <= hi
        out.num(f"{st.name} u{i} chatter % (xi by eq. (31))", v)
        out.add(
            f"{head}: u{i} chatter {v:.3g} % {'within' if inside else 'outside'} "
            f"[{lo:g}, {hi:g}] % -> {_state(inside)}",
            inside,
        )


# ----------------------------------------------------------------------------- convergence
def _gains_of(run: Run) -> tuple[float, float, float]:
    g = run.value("controller.gains", {}) or {}
    return float(g.get("b2", 5.0)), float(g.get("b3", 50.0)), float(g.get("b4", 0.5))


def lyapunov_v(run: Run) -> np.ndarray:
    """``V = L - 2 / b2`` along a run's series: eq. (24)'s L without its constant floor."""
    b2, b3, b4 = _gains_of(run)
    return lyapunov_trace(run.series, b2, b3, b4) - 2.0 / b2


def coulomb_free(run: Run) -> bool:
    """Neither the plant nor the controller's model of ``run`` has a Coulomb term
    (``plant.friction.coulomb_scale: 0`` and ``controller.nominal.coulomb: [0, 0]``).

    >>> coulomb_free(Run("x", {}, {"plant": {"friction": {"coulomb_scale": 0.0}},
    ...                            "controller": {"nominal": {"coulomb": [0.0, 0.0]}}}))
    True
    >>> coulomb_free(Run("x", {}, {"plant": {"friction": {"coulomb_scale": 0.0}}}))
    False
    """
    plant = run.value("plant.friction.coulomb_scale")
    ctl = run.value("controller.nominal.coulomb")
    if plant is None or ctl is None:
        return False
    vals = ctl if isinstance(ctl, list | tuple) else [ctl]
    return float(plant) == 0.0 and all(float(v) == 0.0 for v in vals)


def _late_ratio(t: np.ndarray, e: np.ndarray, period: float, late_end: float) -> float:
    last = e[t > t[-1] - period].mean()
    ref = e[(t > late_end - period) & (t <= late_end)]
    return float(last / ref.mean()) if ref.size and ref.mean() > 0 else math.nan


def rule_convergence(th: Th, inp: ClaimInputs) -> Outcome:
    """``asymptotic-convergence``: GRNN-SMC's error decays; V falls on the exact model;
    the long run keeps falling."""
    out = Outcome()
    period, decay = th["period"], th["decay_ratio"]
    g = inp.exp1.get(ADAPTIVE_TRIAL)
    if g is not None and g.series is not None:
        t, e = error_norm_series(g.series)
        f, last = period_means(t, e, period)
        ratio = last / f if f > 0 else math.inf
        out.add(
            f"(a) {ADAPTIVE_TRIAL} ({inp.scenario}): mean ||e|| last period / first = "
            f"{_fmt(ratio)} {'<=' if ratio <= decay else '>'} {decay:g}",
            ratio <= decay,
        )
        out.num(
            f"{ADAPTIVE_TRIAL}: mean ||e|| first / last period [rad]", f"{_fmt(f)} / {_fmt(last)}"
        )
    ex = inp.study("study-exact-model")
    ex_lost = run_lost_line(out, ex, lambda r: "GRNN-SMC") if ex is not None else {}
    kept_runs = [r for r in (ex.runs if ex else ()) if r.series is not None and not ex_lost[r.name]]
    free = [r for r in kept_runs if coulomb_free(r)]
    runs = free or kept_runs
    model = "Coulomb-free exact model" if free else "exact model (sign() Coulomb term)"
    for r in kept_runs:
        if free and not coulomb_free(r):
            out.num(
                f"exact model with sign() Coulomb (shown, not decided), Ts = "
                f"{float(r.value('timing.Ts', 0.001)) * 1e3:g} ms: largest rise of V / V(0)",
                running_rise(lyapunov_v(r)),
            )
    if runs:
        rises = sorted(
            (float(r.value("timing.Ts", 0.001)), running_rise(lyapunov_v(r))) for r in runs
        )
        for ts, rise in rises:
            out.num(f"{model}, Ts = {ts * 1e3:g} ms: largest rise of V = L - 2/b2 / V(0)", rise)
        ts_f, rise_f = rises[0]
        rise_c = rises[-1][1]
        if rise_f <= th["rise_tol"]:
            ok: bool | None = True
        elif len(rises) > 1 and rise_f <= th["shrink_ratio"] * rise_c:
            ok = None
        else:
            ok = False
        out.add(
            f"(b) {model}, finest Ts = {ts_f * 1e3:g} ms: rise of V above its running "
            f"minimum {_fmt(rise_f)} V(0) {'<=' if rise_f <= th['rise_tol'] else '>'} "
            f"{th['rise_tol']:g} V(0); coarsest Ts's rise {_fmt(rise_c)} V(0) "
            f"(shrinks below {th['shrink_ratio']:g}x: "
            f"{'yes' if rise_f <= th['shrink_ratio'] * rise_c else 'no'}) -> {_state(ok)}",
            ok,
        )
    lr = inp.study("study-long-run")
    lrun = next((r for r in (lr.runs if lr else ()) if r.series is not None), None)
    if lr is not None and lrun is not None:
        t, e = error_norm_series(lrun.series)
        gone = run_lost_line(out, lr, lambda r: "GRNN-SMC")[lrun.name]
        if gone or t[-1] < th["late_end"] + period:
            out.add(f"(c) long run: {'lost tracking' if gone else 'too short'}", False)
        else:
            ratio = _late_ratio(t, e, period, th["late_end"])
            what = "still falling (convergence)" if ratio <= decay else "levels off (bounded)"
            out.add(
                f"(c) long run (T = {t[-1]:g} s): mean ||e|| over the last period / over "
                f"the period ending at {th['late_end']:g} s = {_fmt(ratio)} "
                f"{'<=' if ratio <= decay else '>'} {decay:g}: "
                f"{what}",
                bool(ratio <= decay),
            )
            out.num(
                "long run: mean ||e|| per period, every 5th [rad]",
                ", ".join(
                    _fmt(float(e[(t > k * period) & (t <= (k + 1) * period)].mean()))
                    for k in range(0, int(t[-1] / period), 5)
                ),
            )
    if not out.checks:
        out.note = "Experiment 1, study-exact-model and study-long-run not in our results"
    return out


# ----------------------------------------------------------------------------- robustness
def _twin_extras(
    st: Study,
    variant: str,
    mass_col: str = "plant.payload.change.mass",
    time_col: str = "plant.payload.change.time",
) -> tuple[dict[float, dict[Any, float]], dict, dict[float, int], int]:
    """Per mass, per draw: IAE(mass) - IAE(twin), the twin being the smallest mass of
    ``mass_col`` on the same draw (``time_col``: the change time, or the seed); the twin's
    IAE; per mass the draws where it or its twin lost tracking; the number of draws."""
    df = _tab(st)
    sub = df[df["variant"] == variant]
    masses = sorted(float(x) for x in sub[mass_col].unique())
    twin_m = masses[0]
    lost = _lost(sub)
    iae: dict[tuple[float, Any], float] = {}
    lost_draws: set[tuple[float, Any]] = set()
    for mass, draw, bad, v in zip(
        sub[mass_col].astype(float),
        sub[time_col].astype(float),
        lost,
        sub["IAE"].astype(float),
        strict=True,
    ):
        if bad:
            lost_draws.add((mass, draw))
        else:
            iae[(mass, draw)] = v
    twin = {d: v for (mm, d), v in iae.items() if mm == twin_m}
    out: dict[float, dict[Any, float]] = {}
    for mm in masses[1:]:
        out[mm] = {d: iae[(mm, d)] - twin[d] for (m2, d) in iae if m2 == mm and d in twin}
    twin_lost = {d for (mm, d) in lost_draws if mm == twin_m}
    n_lost = {mm: len({d for (m2, d) in lost_draws if m2 == mm} | twin_lost) for mm in masses[1:]}
    return out, twin, n_lost, int(sub[time_col].nunique())


def rule_robustness(th: Th, inp: ClaimInputs) -> Outcome:
    """``robustness-payload``: GRNN-SMC's extra IAE of a payload change against twin runs."""
    out = Outcome()
    st = inp.study("study-payload-twins")
    need = {"variant", "plant.payload.change.mass", "plant.payload.change.time", "IAE"}
    note = (
        "A mid-run payload step is our interpretation: the paper mentions the payload "
        "only in Sec. 3.3 ('mass variation of the payload')."
    )
    if st is None or not need.issubset(st.table.columns):
        _range_check(out, th, inp.study("study-payload-range"))
        out.note = "" if out.checks else "study-payload-twins not in our results"
        return out
    m, floor = th["margin"], th["floor"]
    eg, tg, lgs, n_draws = _twin_extras(st, ADAPTIVE_TRIAL)
    en, tn, lns, _n = _twin_extras(st, BASELINE_TRIAL)
    masses = sorted(set(eg) & set(en))
    if not masses:
        _range_check(out, th, inp.study("study-payload-range"))
        out.note = "" if out.checks else "study-payload-twins lacks a change or a controller"
        return out
    out.num("unit of analysis", "the draw (change time), twin and change on the same noise seed")
    lost_line(out, st, _tab(st))
    for label, mass in (("(a) large change", masses[-1]), ("(b) paper-scenario step", masses[0])):
        draws = sorted(set(eg[mass]) & set(en[mass]))
        lg, ln = lgs.get(mass, 0), lns.get(mass, 0)
        left = n_draws - len(draws)
        dropped = (
            f"; {left} of {n_draws} draws left out (the change or its twin lost tracking: "
            f"{ADAPTIVE_TRIAL} {lg}, {BASELINE_TRIAL} {ln})"
            if left
            else ""
        )
        d = [rel(eg[mass][k], en[mass][k]) if en[mass][k] > 0 else math.nan for k in draws]
        xg = float(np.mean([eg[mass][k] for k in draws])) if draws else math.nan
        xn = float(np.mean([en[mass][k] for k in draws])) if draws else math.nan
        rg = xg / float(np.mean([tg[k] for k in draws])) if draws else math.nan
        rn = xn / float(np.mean([tn[k] for k in draws])) if draws else math.nan
        out.num(
            f"change to {mass:g} kg: mean extra IAE {ADAPTIVE_TRIAL} / {BASELINE_TRIAL}",
            f"{_fmt(xg)} / {_fmt(xn)} ({rg:+.2%} / {rn:+.2%} of the twin's IAE)",
        )
        dec = lower_by(d, m)
        ok = dec.passed
        why = ""
        if label.startswith("(b)") and abs(rg) < floor and abs(rn) < floor:
            ok, why = None, f"; both extras below {floor:.0%} of the twin's IAE: too small to test"
        if lg > ln:
            ok, why = (
                False,
                f"; {ADAPTIVE_TRIAL} lost tracking in {lg} draws, {BASELINE_TRIAL} in {ln}",
            )
        out.add(
            f"{label} ({mass:g} kg): extra IAE of {ADAPTIVE_TRIAL} lower than "
            f"{BASELINE_TRIAL}'s by more than {m:.0%}: {dec.interval()} draws{dropped}{why} "
            f"-> {_state(ok)}",
            ok,
        )
    _range_check(out, th, inp.study("study-payload-range"))
    out.note = note
    return out


def _range_check(out: Outcome, th: Th, st: Study | None) -> None:
    """(c) a constant heavier payload (study-payload-range): per replicate and mass, the
    extra IAE over the same replicate at the lightest mass; GRNN-SMC's lower than the
    non-adaptive SMC's by more than the margin; more lost trials (Fisher p < alpha) fails."""
    need = {"variant", "plant.payload.mass", "seed", "IAE"}
    if st is None or not need.issubset(st.table.columns):
        return
    eg, tg, lgs, n_reps = _twin_extras(st, ADAPTIVE_TRIAL, "plant.payload.mass", "seed")
    en, tn, lns, _n = _twin_extras(st, BASELINE_TRIAL, "plant.payload.mass", "seed")
    masses = sorted(set(eg) & set(en))
    if not masses:
        return
    df = _tab(st)
    lost_line(out, st, df)
    d, left = [], 0
    for mass in masses:
        keys = sorted(set(eg[mass]) & set(en[mass]))
        left += n_reps - len(keys)
        d += [rel(eg[mass][k], en[mass][k]) if en[mass][k] > 0 else math.nan for k in keys]
        xg = float(np.mean([eg[mass][k] for k in keys])) if keys else math.nan
        xn = float(np.mean([en[mass][k] for k in keys])) if keys else math.nan
        out.num(f"{st.name}: constant {mass:g} kg, mean extra IAE over the lightest mass "
                f"{ADAPTIVE_TRIAL} / {BASELINE_TRIAL}", f"{_fmt(xg)} / {_fmt(xn)}")  # fmt: skip
    heavy = df["plant.payload.mass"].astype(float) > min(float(x) for x in df["plant.payload.mass"])
    counts = {}
    for v in (ADAPTIVE_TRIAL, BASELINE_TRIAL):
        sel = (df["variant"] == v).to_numpy() & heavy.to_numpy()
        counts[v] = (int(_lost(df)[sel].sum()), int(sel.sum()))
    ct = count_test(*counts[ADAPTIVE_TRIAL], *counts[BASELINE_TRIAL])
    dec = lower_by(d, th["margin"])
    ok = dec.passed
    more = counts[ADAPTIVE_TRIAL][0] > counts[BASELINE_TRIAL][0] and ct.p < EQUIVALENCE_ALPHA
    if more:
        ok = False
    lost_txt = (
        f"; lost tracking at the heavier masses {ADAPTIVE_TRIAL} "
        f"{counts[ADAPTIVE_TRIAL][0]}/{counts[ADAPTIVE_TRIAL][1]}, {BASELINE_TRIAL} "
        f"{counts[BASELINE_TRIAL][0]}/{counts[BASELINE_TRIAL][1]} (Fisher p = {ct.p:.3g})"
        if counts[ADAPTIVE_TRIAL][0] or counts[BASELINE_TRIAL][0]
        else ""
    )
    out.add(
        f"(c) constant payload {', '.join(f'{x:g}' for x in masses)} kg ({st.name}; unit: the "
        f"replicate pair at a mass, paired on seed with the lightest mass): extra IAE of "
        f"{ADAPTIVE_TRIAL} lower than {BASELINE_TRIAL}'s by more than {th['margin']:.0%}: "
        f"{dec.interval()}"
        + (f"; {left} pairs left out (a member lost tracking)" if left else "")
        + f"{lost_txt} -> {_state(ok)}",
        ok,
    )


# ----------------------------------------------------------------------------- structure
#: Observer variants of the observer-structure claim and the prefix of their structure keys.
STRUCTURE_KEYS = {ADAPTIVE_TRIAL: "controller.grnn.", MLP_TRIAL: "controller.mlp."}


def _value(v: Any) -> str:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, list | tuple):
        return "[" + ",".join(_value(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


def structure_label(row: Mapping[str, Any], keys: Sequence[str]) -> str:
    """``key=value`` text of a trial's observer-structure keys (lists as printed).

    >>> structure_label({"controller.mlp.hidden": 20}, ["controller.mlp.hidden"])
    'hidden=20'
    """
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={_value(row[k])}" for k in keys)


def rule_observer_structure(th: Th, inp: ClaimInputs) -> Outcome:
    """``observer-structure``: each observer's best structure beats the paper's by a margin."""
    out = Outcome()
    st = inp.study("study-observer-structure")
    if st is None or "variant" not in st.table.columns:
        out.note = "study-observer-structure not in our results"
        return out
    m = th["margin"]
    tab = _tab(st)
    lost_line(out, st, tab)
    unit = unit_of(st)
    for variant, prefix in STRUCTURE_KEYS.items():
        keys = [k for k in st.swept if k.startswith(prefix) and k in tab.columns]
        sub = tab[tab["variant"] == variant].reset_index(drop=True)
        if not keys or sub.empty:
            out.add(f"{variant}: no structure swept", False)
            continue
        sub = sub.assign(structure=[structure_label(r, keys) for r in sub[keys].to_dict("records")])
        cfg = paper_cfg = None
        run = inp.exp1.get(variant)
        cfg = run.config if run is not None else None
        if cfg is None:
            paper_cfg = paper_trial_config("exp1-controllers", variant)
        paper = structure_label({k: config_value(cfg or paper_cfg, k) for k in keys}, keys)
        kept = sub[(sub["status"] == "ok") & ~_lost(sub)]
        means = kept.groupby("structure")["IAE"].mean()
        for s, v in means.items():
            out.num(f"{variant} mean IAE {s}" + (" (paper scenario's)" if s == paper else ""), v)
        if paper not in set(means.index):
            out.add(
                f"{variant}: the paper scenario's structure ({paper}) is not in the study", False
            )
            continue
        best = str(means.idxmin())
        if best == paper:
            out.add(
                f"{variant}: the paper scenario's structure ({paper}) is itself the best: no "
                "selection improved on it",
                False,
            )
            continue
        c = compare_pair(
            sub, "structure", paper, best, "IAE", unit=unit, pair_on=("seed",),
            lost=_lost(sub), margin=m,
        )  # fmt: skip
        judge(
            out,
            f"{variant}: best structure ({best}) lower than the paper scenario's ({paper}) by "
            f"more than {m:.0%}",
            c,
            LOWER,
        )
    out.note = (
        "The reading 'choosing GRNN over MLP' is the question of table1-order (the same "
        "data would then make this claim not reproduced); it is not judged here."
    )
    return out


# ----------------------------------------------------------------------------- smoothness
def windowed_tv(series: Any, start: float, width: float) -> float:
    """Total variation per second of ``u`` (both joints summed) over ``[start, start + width]``.

    >>> import pandas as pd
    >>> s = pd.DataFrame({"t": [0.0, 0.5, 1.0], "u1": [0.0, 1.0, 0.0], "u2": [0.0, 0.0, 0.0]})
    >>> windowed_tv(s, 0.0, 1.0)
    2.0
    """
    t = series["t"].to_numpy(float)
    sel = (t >= start - 1e-12) & (t <= start + width + 1e-12)
    tv = 0.0
    for c in ("u1", "u2"):
        u = series[c].to_numpy(float)[sel]
        tv += float(np.abs(np.diff(u)).sum())
    return tv / width


def rule_smoothness(th: Th, inp: ClaimInputs) -> Outcome:
    """``chattering-high-frequency``: sin(atan)'s command varies less after large errors."""
    out = Outcome()
    st = inp.study("study-smoothness")
    runs = [r for r in (st.runs if st else ()) if r.series is not None]
    if not runs:
        out.note = "study-smoothness (with its series) not in our results"
        return out
    w, m = th["window"], th["margin"]
    tv: dict[str, dict[tuple[str, str], float]] = {"initial": {}, "step": {}}
    is_lost = run_lost_line(
        out, st,  # type: ignore[arg-type]
        lambda r: str(r.metrics.get("saturation", r.value("saturation.kind"))),
    )  # fmt: skip
    every: set[str] = set()
    for r in runs:
        sat = str(r.metrics.get("saturation", r.value("saturation.kind")))
        cond = (_value(r.value("controller.gains.b2")), _value(r.value("trajectory.initial_error")))
        every.add(str(cond))
        if is_lost[r.name]:
            continue
        tv["initial"][(sat, str(cond))] = windowed_tv(r.series, 0.0, w)
        t_step = r.value("plant.payload.change.time")
        if t_step is not None:
            tv["step"][(sat, str(cond))] = windowed_tv(r.series, float(t_step), w)
    out.num("unit of analysis", f"the condition (b2 x initial error) of {st.name}")  # type: ignore[union-attr]
    for win, vals in tv.items():
        for other in OTHER_SATURATIONS:
            d = [
                rel(vals[(PROPOSED_SATURATION, c)], vals[(other, c)])
                for c in sorted(every)
                if (PROPOSED_SATURATION, c) in vals and (other, c) in vals
            ]
            left = len(every) - len(d)
            dropped = (
                f"; {left} of {len(every)} conditions left out (a member lost tracking)"
                if left
                else ""
            )
            dec = lower_by(d, m)
            where = f"[0, {w:g}] s" if win == "initial" else f"{w:g} s after the step"
            out.add(
                f"{where}: total variation of u of sin_atan lower than {other}'s by more "
                f"than {m:.0%}: {dec.interval()} conditions{dropped} -> {_state(dec.passed)}",
                dec.passed,
            )
            for s in (PROPOSED_SATURATION, other):
                xs = [v for (s2, _c), v in vals.items() if s2 == s]
                mine = [v for (s2, _c), v in vals.items() if s2 == PROPOSED_SATURATION]
                if xs and s == other:
                    out.num(
                        f"{win}: mean TV/s over conditions sin_atan / {other}",
                        (f"{_fmt(float(np.mean(mine)))} / {_fmt(float(np.mean(xs)))}"),
                    )
    return out


# ----------------------------------------------------------------------------- alternative
def rule_alternative(th: Th, inp: ClaimInputs) -> Outcome:
    """``alternative-saturation``: sin(atan)'s IAE similar to tanh's and sat's per condition;
    no more lost tracking."""
    out = Outcome()
    st = inp.study("study-saturations")
    if st is None or "saturation" not in st.table.columns:
        out.note = "study-saturations not in our results"
        return out
    df = _tab(st)
    if not set(SATURATION_NAMES) <= set(df["saturation"]):
        out.note = "study-saturations lacks a saturation"
        return out
    m = th["margin"]
    lost = _lost(df)
    lost_line(out, st, df, "saturation")
    conds = _varying(df, st.swept, ("saturation.kind",))
    for other in OTHER_SATURATIONS:
        c = compare_pair(
            df, "saturation", other, PROPOSED_SATURATION, "IAE", unit="condition",
            conditions=conds, lost=lost, margin=m,
        )  # fmt: skip
        judge(out, f"IAE(sin_atan) / IAE({other}) - 1 within \u00b1{m:.0%}", c,
              NO_PRACTICAL_DIFFERENCE)  # fmt: skip
    counts = {
        s: (int(lost[(df["saturation"] == s).to_numpy()].sum()), int((df["saturation"] == s).sum()))
        for s in SATURATION_NAMES
    }
    p = counts[PROPOSED_SATURATION]
    tests = {o: count_test(p[0], p[1], *counts[o]) for o in OTHER_SATURATIONS}
    ok2: bool | None = all(p[0] <= counts[o][0] for o in OTHER_SATURATIONS)
    if all(counts[s][0] == 0 for s in SATURATION_NAMES):
        ok2 = None  # no trial lost tracking: nothing to compare
    out.add(
        "lost tracking (unit: the trial): sin_atan "
        + f"{p[0]}/{p[1]}, "
        + ", ".join(
            f"{o} {counts[o][0]}/{counts[o][1]} (Fisher p = {tests[o].p:.3g})"
            for o in OTHER_SATURATIONS
        )
        + f": sin_atan no more often -> {_state(ok2)}",
        ok2,
    )
    return out


# ----------------------------------------------------------------------------- weight drift
def rule_weight_drift(th: Th, inp: ClaimInputs) -> Outcome:
    """``weight-drift``: the bounded adaptation signal keeps the weights smaller under faults."""
    out = Outcome()
    st = inp.study("study-weight-drift")
    factor = "controller.adaptation_signal"
    need = {factor, "w_norm_a_max", "w_norm_b_max", "seed", "status", "IAE"}
    if st is None or not need.issubset(st.table.columns):
        out.note = "study-weight-drift not in our results"
        return out
    df = _tab(st)
    lost_line(out, st, df, factor)
    if "faults.rate" in df.columns:
        # the fault-free rows are the reference point of the lost rule, not the claim's data
        df = df[df["faults.rate"].astype(float) > 0].reset_index(drop=True)
    df = df.assign(w_peak=df["w_norm_a_max"].astype(float) + df["w_norm_b_max"].astype(float))
    if not {"saturation", "linear"} <= set(df[factor]):
        out.note = "study-weight-drift lacks the bounded or the unbounded signal"
        return out
    m = th["margin"]
    lost = _lost(df)
    conds = _varying(df, st.swept, (factor,))
    c = compare_pair(
        df, factor, "linear", "saturation", "w_peak", unit=unit_of(st), conditions=conds,
        pair_on=("seed",), lost=lost, margin=m,
    )  # fmt: skip
    judge(
        out,
        "(a) peak weight norm with sin(atan(b2 r)) lower than with the unbounded b2 r by more "
        f"than {m:.0%} (under faults)",
        c,
        LOWER,
    )
    out.num(
        "mean peak weight norm bounded / unbounded",
        f"{_fmt(c.test.mean_y)} / {_fmt(c.test.mean_x)}",
    )
    nb = int(lost[(df[factor] == "saturation").to_numpy()].sum())
    nu = int(lost[(df[factor] == "linear").to_numpy()].sum())
    tb, tu = int((df[factor] == "saturation").sum()), int((df[factor] == "linear").sum())
    ct = count_test(nb, tb, nu, tu)
    # passes when fewer beyond chance (Fisher, p < alpha); fails when not fewer at all;
    # undecided when fewer by chance alone, or when none lost tracking (no drift to prevent)
    ok2: bool | None
    if nb == nu == 0:
        ok2, why = None, "; none lost tracking: no drift to prevent"
    elif nb >= nu:
        ok2, why = False, ""
    elif ct.p < EQUIVALENCE_ALPHA:
        ok2, why = True, ""
    else:
        ok2, why = None, f"; fewer, but not beyond chance (p >= {EQUIVALENCE_ALPHA:g})"
    out.add(
        f"(b) lost tracking under faults (unit: the trial): bounded {nb}/{tb}, unbounded {nu}/{tu} "
        f"(Fisher p = {ct.p:.3g}): bounded fewer{why} -> {_state(ok2)}",
        ok2,
    )
    cf = inp.study("study-communication-faults")
    if cf is not None and "saturation" in cf.table.columns:
        lm = study_lost(cf)
        for s in SATURATION_NAMES:
            sel = (cf.table["saturation"] == s).to_numpy()
            out.num(
                f"{cf.name}: lost tracking {s} (all rates and targets)",
                f"{int(lm[sel].sum())}/{int(sel.sum())}",
            )
    return out


# ----------------------------------------------------------------------------- estimation
def estimation_errors(series: Any, start: float) -> list[tuple[float, float, float]]:
    """Per joint: ``(NE, correlation, rms(delta))`` of ``delta_hat`` against ``delta``
    after ``start`` (NaN when the series has no finite delta).

    >>> import pandas as pd
    >>> s = pd.DataFrame({"t": [0.0, 1.0, 2.0], "delta1": [1.0, -1.0, 1.0],
    ...     "delta_hat1": [1.0, -1.0, 1.0], "delta2": [0.0] * 3, "delta_hat2": [0.0] * 3})
    >>> [round(x, 6) for x in estimation_errors(s, 0.0)[0]]
    [0.0, 1.0, 1.0]
    """
    t = series["t"].to_numpy(float)
    sel = t >= start
    out = []
    for i in (1, 2):
        if f"delta{i}" not in series:
            out.append((math.nan, math.nan, math.nan))
            continue
        d = series[f"delta{i}"].to_numpy(float)[sel]
        dh = series[f"delta_hat{i}"].to_numpy(float)[sel]
        ok = np.isfinite(d) & np.isfinite(dh)
        d, dh = d[ok], dh[ok]
        if d.size < 2:
            out.append((math.nan, math.nan, math.nan))
            continue
        rms = float(np.sqrt(np.mean(d * d)))
        ne = float(np.sqrt(np.mean((dh - d) ** 2)) / rms) if rms > 0 else math.nan
        sd, sh = d.std(), dh.std()
        corr = (
            float(np.mean((d - d.mean()) * (dh - dh.mean())) / (sd * sh))
            if sd * sh > 0
            else math.nan
        )
        out.append((ne, corr, rms))
    return out


def rule_estimation(th: Th, inp: ClaimInputs) -> Outcome:
    """``mismatch-estimation``: GRNN-SMC's delta_hat against the true delta."""
    out = Outcome()
    g = inp.exp1.get(ADAPTIVE_TRIAL)
    if g is None or g.series is None:
        out.note = "Experiment 1's GRNN-SMC series not in our results"
        return out
    got = estimation_errors(g.series, th["period"])
    if all(math.isnan(x[2]) for x in got):
        out.note = (
            "the stored series has no delta (results written before issue 21): rerun Experiment 1"
        )
        return out
    for i, (ne, corr, rms) in enumerate(got, 1):
        if not rms >= th["delta_floor"]:
            out.add(
                f"joint {i}: rms(delta) = {_fmt(rms)} rad/s^2 below {th['delta_floor']:g}: "
                "nothing to estimate -> undecided",
                None,
            )
            continue
        ok = bool(ne <= th["ne_max"])
        out.add(
            f"joint {i} ({inp.scenario}, t >= {th['period']:g} s): rms(delta_hat - delta) / "
            f"rms(delta) = {_fmt(ne)} {'<=' if ok else '>'} {th['ne_max']:g} -> {_state(ok)}",
            ok,
        )
        out.num(
            f"{ADAPTIVE_TRIAL} joint {i}: NE / correlation / rms(delta) [rad/s^2]",
            f"{_fmt(ne)} / {_fmt(corr)} / {_fmt(rms)}",
        )
    mlp = inp.exp1.get(MLP_TRIAL)
    if mlp is not None and mlp.series is not None:
        for i, (ne, corr, _rms) in enumerate(estimation_errors(mlp.series, th["period"]), 1):
            out.num(
                f"{MLP_TRIAL} joint {i}: NE / correlation (shown)", f"{_fmt(ne)} / {_fmt(corr)}"
            )
    return out


# ----------------------------------------------------------------------------- initial error
def initial_max(series: Any, initial_time: float) -> tuple[float, float]:
    """``(max ||e|| over [0, initial_time], max ||e|| after it)``.

    >>> import pandas as pd
    >>> s = pd.DataFrame({"t": [0.0, 1.0, 6.0], "e1": [3.0, 1.0, 2.0], "e2": [0.0] * 3})
    >>> initial_max(s, 5.0)
    (3.0, 2.0)
    """
    t, e = error_norm_series(series)
    first, rest = e[t <= initial_time], e[t > initial_time]
    return (
        float(first.max()) if first.size else math.nan,
        float(rest.max()) if rest.size else math.nan,
    )


def rule_initial_error(th: Th, inp: ClaimInputs) -> Outcome:
    """``initial-error-maximum``: from no initial error, the maximum still falls early."""
    out = Outcome()
    it, m = th["initial_time"], th["margin"]
    st = inp.study("study-initial-error")
    runs = [r for r in (st.runs if st else ()) if r.series is not None]
    gone = run_lost_line(out, st, lambda r: str(r.metrics.get("saturation", r.name))) if st else {}
    for r in runs:
        label = str(r.metrics.get("saturation", r.name))
        if gone[r.name]:
            out.add(f"{label}: lost tracking (the largest error is not in the initial time)", False)
            continue
        a, b = initial_max(r.series, it)
        d = rel(a, b)
        ok: bool | None = True if d > m else False if d < -m else None
        out.add(
            f"{label} (from q(0) = q_ref(0)): max ||e|| in [0, {it:g}] s {_fmt(a)} vs after "
            f"{_fmt(b)} rad: {d:+.1%} (margin \u00b1{m:.0%}) -> {_state(ok)}",
            ok,
        )
    for k, r in inp.exp2.items():
        if r.series is not None and r.ok:
            a, b = initial_max(r.series, it)
            out.num(
                f"Experiment 2 as configured (initial error given; shown, not decided), {k}: "
                "max ||e|| first / after [rad]",
                f"{_fmt(a)} / {_fmt(b)}",
            )
    if not out.checks:
        out.note = "study-initial-error (with its series) not in our results"
    return out


# ----------------------------------------------------------------------------- distributions
def period_p95(series: Any, period: float) -> list[float]:
    """The 95th percentile of ``||e||`` in each full reference period after the first."""
    t, e = error_norm_series(series)
    n = int(math.floor((t[-1] - t[0]) / period + 1e-9))
    return [
        float(np.percentile(e[(t >= t[0] + k * period) & (t < t[0] + (k + 1) * period)], 95))
        for k in range(1, n)
    ]


def rule_distributions(th: Th, inp: ClaimInputs) -> Outcome:
    """``error-distributions``: Fig. 8 narrower with GRNN-SMC, Fig. 13 alike for the saturations."""
    out = Outcome()
    period = th["period"]

    def p95(runs: Mapping[str, Run], k: str) -> list[float] | None:
        r = runs.get(k)
        if r is None or r.series is None:
            return None
        return period_p95(r.series, period) if r.ok else [math.inf]

    a, b = p95(inp.exp1, ADAPTIVE_TRIAL), p95(inp.exp1, BASELINE_TRIAL)
    if a is not None and b is not None:
        d = [rel(x, y) for x, y in zip(a, b, strict=False)]
        dec = lower_by(d, th["margin"])
        out.add(
            f"(a) Fig. 8: 95th percentile of ||e|| per period, {ADAPTIVE_TRIAL} lower than "
            f"{BASELINE_TRIAL} by more than {th['margin']:.0%}: {dec.interval()} periods -> "
            f"{_state(dec.passed)}",
            dec.passed,
        )
    s = p95(inp.exp2, PROPOSED_SATURATION)
    for other in OTHER_SATURATIONS:
        o = p95(inp.exp2, other)
        if s is None or o is None:
            continue
        d = [rel(x, y) for x, y in zip(s, o, strict=False)]
        dec = within(d, th["margin_similar"])
        out.add(
            f"Fig. 13: 95th percentile of ||e|| per period, sin_atan within "
            f"\u00b1{th['margin_similar']:.0%} of {other}: {dec.interval()} periods -> "
            f"{_state(dec.passed)}",
            dec.passed,
        )
    if not out.checks:
        out.note = "the series of Experiments 1 and 2 not in our results"
    else:
        out.num("unit of analysis", f"the reference period ({period:g} s) after the first")
    return out


# ----------------------------------------------------------------------------- low-pass
def filtered_torque(u: np.ndarray, ts: float, bandwidth: Any) -> np.ndarray:
    """The command through the drive's first-order lag (docs/model.md 2.3b), at the samples.

    With the command held over a sample, ``tau_{k+1} = u_k + (tau_k - u_k) exp(-2 pi f Ts)``
    from ``tau_0 = 0`` (the drive starts at rest, as in both loops).

    >>> filtered_torque(np.ones((3, 2)), 0.001, None).tolist()[1]
    [1.0, 1.0]
    """
    if bandwidth is None:
        return u.copy()
    bw = np.broadcast_to(np.asarray(bandwidth, float), (2,))
    a = np.exp(-2.0 * np.pi * bw * ts)
    from scipy.signal import lfilter

    out = np.empty_like(u)
    for j in range(2):
        # tau_k = a tau_{k-1} + (1 - a) u_{k-1}, tau_0 = 0
        y = lfilter([0.0, 1.0 - a[j]], [1.0, -a[j]], u[:, j])
        out[:, j] = y
    return out


def rule_low_pass(th: Th, inp: ClaimInputs) -> Outcome:
    """``low-pass-filter``: a low-pass before the actuator lowers the torque's chattering."""
    from scararepro.core.metrics import compute

    out = Outcome()
    st = inp.study("study-low-pass")
    runs = [r for r in (st.runs if st else ()) if r.series is not None]
    base = next((r for r in runs if r.value("plant.actuator.bandwidth") is None), None)
    gone = (
        run_lost_line(out, st, lambda r: _value(r.value("plant.actuator.bandwidth")))
        if st is not None and base is not None
        else {}
    )
    if base is None or gone[base.name]:
        out.note = "study-low-pass (with its unfiltered run and series) not in our results"
        return out
    idx0 = max(float(base.metrics["chatter_pct_u1"]), float(base.metrics["chatter_pct_u2"]))
    iae0 = float(base.metrics["IAE"])
    out.num(
        "no filter: chattering index of u (larger joint) [%] / IAE", f"{_fmt(idx0)} / {_fmt(iae0)}"
    )
    if idx0 < th["chatter_floor"]:
        out.add(
            f"no filter: chattering index {_fmt(idx0)} % below {th['chatter_floor']:g} %: "
            "nothing to reduce -> undecided",
            None,
        )
        return out
    best = []
    for r in runs:
        bw = r.value("plant.actuator.bandwidth")
        if bw is None:
            continue
        if gone[r.name]:
            out.num(f"low-pass {_value(bw)} Hz", "lost tracking")
            continue
        s = r.series
        u = s[["u1", "u2"]].to_numpy(float)
        ts = float(r.value("timing.Ts", 0.001))
        tau = filtered_torque(u, ts, bw)
        mc = r.value("metrics", {}) or {}
        met = compute(
            s["t"].to_numpy(float),
            np.zeros_like(u),
            tau,
            chatter_window=float(mc.get("chatter_window", 0.02)),
            chatter_skip=float(mc.get("chatter_skip", 1.0)),
        )
        idx = max(met["chatter_pct_u1"], met["chatter_pct_u2"])
        iae = float(r.metrics["IAE"])
        good = idx <= (1.0 - th["chatter_margin"]) * idx0 and iae <= (1.0 + th["iae_cost"]) * iae0
        best.append(good)
        out.num(
            f"low-pass {_value(bw)} Hz: chattering index of the torque at the arm [%] / IAE",
            f"{_fmt(idx)} ({rel(idx, idx0):+.0%}) / {_fmt(iae)} ({rel(iae, iae0):+.1%})",
        )
    ok = any(best)
    out.add(
        f"some cut-off lowers the chattering index of the torque at the arm by more than "
        f"{th['chatter_margin']:.0%} at an IAE cost of at most {th['iae_cost']:.0%} "
        f"({sum(best)} of {len(best)} cut-offs) -> {_state(ok)}",
        ok,
    )
    return out


#: The rule of each claim id (the registry's dispatcher reads this table).
RULES: dict[str, Callable[[Th, ClaimInputs], Outcome]] = {
    "table1-order": rule_table1_order,
    "table1-itae-order": rule_table1_itae_order,
    "table2-similar": rule_table2_similar,
    "chattering": rule_chattering,
    "asymptotic-convergence": rule_convergence,
    "robustness-payload": rule_robustness,
    "observer-structure": rule_observer_structure,
    "chattering-high-frequency": rule_smoothness,
    "alternative-saturation": rule_alternative,
    "weight-drift": rule_weight_drift,
    "mismatch-estimation": rule_estimation,
    "initial-error-maximum": rule_initial_error,
    "error-distributions": rule_distributions,
    "low-pass-filter": rule_low_pass,
}
#: Claims judged on Experiment 1 or 2 themselves (so on a modified scenario under its name).
USES_PAPER_RUNS = frozenset(
    {
        "table1-order",
        "table1-itae-order",
        "table2-similar",
        "chattering",
        "asymptotic-convergence",
        "mismatch-estimation",
        "error-distributions",
    }
)
