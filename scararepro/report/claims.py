"""Verdicts on the paper's claims, and an audit of the printed paper. Pure functions.

Inputs are plain mappings: a table's metrics as ``{trial name: metrics.json dict}`` and
the paper's reference values as read by :func:`scararepro.report.reference.load_reference`.
Nothing here reads files or draws.

A verdict is computed from explicit checks (each one a sentence and a boolean):
all checks pass -> ``"reproduced"``, some -> ``"partly reproduced"``, none ->
``"not reproduced"``; when the trials a check needs are absent -> ``"not assessed"``.

Examples
--------
>>> m = {"nonadaptive_smc": {"IAE": 3.0, "status": "ok"},
...      "grnn_smc": {"IAE": 1.0, "status": "ok"}, "mlp_smc": {"IAE": 2.0, "status": "ok"}}
>>> verdict_table1_order(m).verdict
'reproduced'
>>> lhs, rhs, ok = condition47(alpha=2.0, b1=20.0, b2=5.0, e0=0.0, de0=0.0)
>>> (lhs, round(rhs, 12), ok)
(64.0, 0.04, True)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

REPRODUCED = "reproduced"
PARTLY = "partly reproduced"
NOT_REPRODUCED = "not reproduced"
NOT_ASSESSED = "not assessed"

#: Table 2 claim "tanh and sin(atan) give similar errors": |IAE_tanh - IAE_sin_atan| / mean
#: below 10 %. Our choice; the paper's own rows differ by about 4 % under this measure.
SIMILAR_REL_DIFF = 0.10
#: Chattering claim "about 10 % of the control signal's maximum" (Sec. 4.3): we read
#: "about" as within a factor of two, i.e. chatter_pct in [5, 20] % (metrics.chatter_pct_u*).
CHATTER_CLAIM_PCT = 10.0
CHATTER_BAND_PCT = (5.0, 20.0)
#: Reference rows of the unit-free ratios: Table 1's baseline controller, and Table 2's
#: sin(atan), the saturation the paper proposes.
RATIO_REFERENCE = {"table1": "nonadaptive_smc", "table2": "sin_atan"}
#: Table 1 rows, best (lowest error) to worst, as the paper claims (table1-order).
TABLE1_CLAIMED_ORDER = ("grnn_smc", "mlp_smc", "nonadaptive_smc")


@dataclass(frozen=True)
class Check:
    """One sentence of a rule and whether our numbers satisfy it."""

    text: str
    passed: bool


@dataclass(frozen=True)
class Verdict:
    """The verdict on one paper claim, with the rule and the numbers that decide it."""

    claim_id: str
    claim: str
    verdict: str
    rule: str
    checks: tuple[Check, ...] = ()
    numbers: tuple[tuple[str, str], ...] = ()
    note: str = ""


def combine(checks: Sequence[Check]) -> str:
    """All pass -> reproduced, some -> partly reproduced, none -> not reproduced.

    >>> combine([Check("a", True), Check("b", False)])
    'partly reproduced'
    """
    if not checks:
        return NOT_ASSESSED
    n = sum(c.passed for c in checks)
    return REPRODUCED if n == len(checks) else PARTLY if n else NOT_REPRODUCED


def _fmt(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.6g}"


def effective_iae(m: Mapping[str, Any]) -> float:
    """IAE for ranking: a diverged trial counts as the largest error (+inf)."""
    return float(m["IAE"]) if m.get("status") == "ok" else math.inf


def verdict_table1_order(metrics: Mapping[str, Mapping[str, Any]], claim: str = "") -> Verdict:
    """Claim ``table1-order``: highest IAE with the nonadaptive SMC, lowest with GRNN-SMC."""
    rule = (
        "IAE(nonadaptive_smc) is the largest of the three AND IAE(grnn_smc) is the smallest "
        "(so MLP-SMC lies in between); a diverged trial counts as the largest error."
    )
    need = TABLE1_CLAIMED_ORDER
    absent = [k for k in need if k not in metrics]
    if absent:
        return Verdict("table1-order", claim, NOT_ASSESSED, rule,
                       note=f"trials not in our results: {', '.join(absent)}")  # fmt: skip
    iae = {k: effective_iae(metrics[k]) for k in need}
    g, mlp, n = iae["grnn_smc"], iae["mlp_smc"], iae["nonadaptive_smc"]
    largest, smallest = n > g and n > mlp, g < n and g < mlp
    checks = (
        Check(f"nonadaptive_smc {'has' if largest else 'does not have'} the largest IAE "
              f"({_fmt(n)}; grnn_smc {_fmt(g)}, mlp_smc {_fmt(mlp)})", largest),
        Check(f"grnn_smc {'has' if smallest else 'does not have'} the smallest IAE "
              f"({_fmt(g)}; nonadaptive_smc {_fmt(n)}, mlp_smc {_fmt(mlp)})", smallest),
    )  # fmt: skip
    order = " < ".join(sorted(need, key=lambda k: iae[k]))
    numbers = tuple((f"IAE {k}", _fmt(iae[k])) for k in need) + (
        ("our order (low to high)", order),
    )
    return Verdict("table1-order", claim, combine(checks), rule, checks, numbers)


def rel_diff(a: float, b: float) -> float:
    """``|a - b| / ((a + b) / 2)``; 0 when both are 0.

    >>> round(rel_diff(1.0, 3.0), 12)
    1.0
    """
    mean = 0.5 * (a + b)
    return abs(a - b) / mean if mean else 0.0


def verdict_table2_similar(
    metrics: Mapping[str, Mapping[str, Any]],
    claim: str = "",
    threshold: float = SIMILAR_REL_DIFF,
) -> Verdict:
    """Claim ``table2-similar``: tanh ~ sin(atan) (relative IAE difference) and sat largest."""
    rule = (
        f"|IAE(tanh) - IAE(sin_atan)| / mean(IAE(tanh), IAE(sin_atan)) < {threshold:g} "
        "AND IAE(sat) is the largest of the three; a diverged trial counts as the largest error."
    )
    need = ("sat", "tanh", "sin_atan")
    absent = [k for k in need if k not in metrics]
    if absent:
        return Verdict("table2-similar", claim, NOT_ASSESSED, rule,
                       note=f"trials not in our results: {', '.join(absent)}")  # fmt: skip
    iae = {k: effective_iae(metrics[k]) for k in need}
    d = (
        rel_diff(iae["tanh"], iae["sin_atan"])
        if all(math.isfinite(iae[k]) for k in ("tanh", "sin_atan"))
        else math.inf
    )
    similar = d < threshold
    sat_largest = iae["sat"] > iae["tanh"] and iae["sat"] > iae["sin_atan"]
    checks = (
        Check(f"tanh and sin_atan {'similar' if similar else 'not similar'} (relative difference "
              f"{_fmt(d)} {'<' if similar else '>='} {threshold:g})", similar),
        Check(f"sat {'has' if sat_largest else 'does not have'} the largest IAE "
              f"({_fmt(iae['sat'])}; tanh {_fmt(iae['tanh'])}, "
              f"sin_atan {_fmt(iae['sin_atan'])})", sat_largest),
    )  # fmt: skip
    between = min(iae["tanh"], iae["sat"]) <= iae["sin_atan"] <= max(iae["tanh"], iae["sat"])
    numbers = tuple((f"IAE {k}", _fmt(iae[k])) for k in need) + (
        ("relative difference tanh vs sin_atan", _fmt(d)),
        ("sin_atan between tanh and sat (informative, not decisive)", "yes" if between else "no"),
    )
    return Verdict("table2-similar", claim, combine(checks), rule, checks, numbers)


def verdict_chattering(
    trials: Iterable[tuple[str, Mapping[str, Any]]],
    claim: str = "",
    band: tuple[float, float] = CHATTER_BAND_PCT,
) -> Verdict:
    """Claim ``chattering``: chatter of each GRNN-SMC trial's u1, u2 within ``band`` [%].

    ``trials`` yields ``(label, metrics)``; only trials with ``controller == "grnn"`` and
    status ok are judged (the claim is about the adaptive GRNN-SMC, Figs. 7 and 12).
    """
    lo, hi = band
    rule = (
        "for every GRNN-SMC trial (status ok) and joint i, chatter_pct_u_i (99th percentile "
        "of |u_i - moving average of u_i| after metrics.chatter_skip, as % of max|u_i|; "
        "docs/model.md, copied beside the report) "
        f"lies in [{lo:g}, {hi:g}] % around the claimed {CHATTER_CLAIM_PCT:g} %"
    )
    checks: list[Check] = []
    numbers: list[tuple[str, str]] = []
    for label, m in trials:
        if m.get("controller") != "grnn" or m.get("status") != "ok":
            continue
        for i in (1, 2):
            v = m.get(f"chatter_pct_u{i}")
            if v is None:
                continue
            v = float(v)
            numbers.append((f"{label} u{i} chatter %", _fmt(v)))
            inside = lo <= v <= hi
            where = "within" if inside else "outside"
            checks.append(
                Check(f"{label}: u{i} chatter {v:.3g} % {where} [{lo:g}, {hi:g}] %", inside)
            )
    note = "" if checks else "no GRNN-SMC trial with status ok in our results"
    return Verdict("chattering", claim, combine(checks), rule, tuple(checks), tuple(numbers), note)


def evaluate_claims(
    ref: Mapping[str, Any],
    table1: Mapping[str, Mapping[str, Any]],
    table2: Mapping[str, Mapping[str, Any]],
    grnn_trials: Iterable[tuple[str, Mapping[str, Any]]] = (),
) -> list[Verdict]:
    """One verdict per entry of ``ref["claims"]``, in the file's order.

    ``table1`` / ``table2`` map trial names of experiments 1 and 2 to their metrics;
    ``grnn_trials`` are the ``(label, metrics)`` pairs judged by the chattering claim.
    """
    grnn = list(grnn_trials)
    out = []
    for c in ref.get("claims", []):
        cid, text = c.get("id"), str(c.get("text", ""))
        if cid == "table1-order":
            out.append(verdict_table1_order(table1, text))
        elif cid == "table2-similar":
            out.append(verdict_table2_similar(table2, text))
        elif cid == "chattering":
            out.append(verdict_chattering(grnn, text))
        else:
            out.append(Verdict(str(cid), text, NOT_ASSESSED, "no rule defined for this claim"))
    return out


# ----------------------------------------------------------------------------- tables
def ratios(values: Mapping[str, float | None], ref_key: str) -> dict[str, float | None]:
    """Each value divided by ``values[ref_key]`` (None where either is missing or 0).

    >>> ratios({"a": 2.0, "b": 1.0, "c": None}, "b")
    {'a': 2.0, 'b': 1.0, 'c': None}
    """
    base = values.get(ref_key)
    return {
        k: (float(v) / float(base) if v is not None and base else None) for k, v in values.items()
    }


@dataclass(frozen=True)
class RatioRow:
    """The paper's ITAE / IAE for one printed row, beside ours when we have it."""

    table: str
    row: str
    paper_iae: float
    paper_itae: float
    paper_ratio: float
    our_ratio: float | None = None
    our_T: float | None = None


def paper_itae_over_iae(
    ref: Mapping[str, Any], ours: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None
) -> list[RatioRow]:
    """ITAE / IAE of every printed row; ``ours[table][row]`` adds our metrics' ratio and T."""
    ours = ours or {}
    out = []
    for table in ("table1", "table2"):
        for row, v in ref.get(table, {}).items():
            m = ours.get(table, {}).get(row)
            our = None
            if m is not None and m.get("status") == "ok" and m.get("IAE"):
                our = float(m["ITAE"]) / float(m["IAE"])
            out.append(
                RatioRow(table, row, float(v["IAE"]), float(v["ITAE"]),
                         float(v["ITAE"]) / float(v["IAE"]), our,
                         float(m["T"]) if m is not None and "T" in m else None)
            )  # fmt: skip
    return out


def duplicated_rows(ref: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Pairs ``("table1.<row>", "table2.<row>")`` printed with identical IAE and ITAE."""
    out = []
    for r1, v1 in ref.get("table1", {}).items():
        for r2, v2 in ref.get("table2", {}).items():
            if float(v1["IAE"]) == float(v2["IAE"]) and float(v1["ITAE"]) == float(v2["ITAE"]):
                out.append((f"table1.{r1}", f"table2.{r2}"))
    return out


# ----------------------------------------------------------------------------- model audit
#: Sample states ``(q1, q2, dq1, dq2)`` [rad, rad/s] for the skew-symmetry residuals.
SKEW_STATES = ((0.0, 0.5, 1.0, -0.5), (0.3, 1.2, -0.8, 1.5), (-0.2, 2.0, 2.0, 1.0))


@dataclass(frozen=True)
class SkewRow:
    """``max |N + N^T|`` for ``N = dM/dt - k C`` at one state, for printed and consistent C."""

    state: tuple[float, float, float, float]
    printed_2c: float
    consistent_2c: float
    consistent_1c: float


def skew_residual(q, dq, params, k: float = 2.0) -> float:
    """``max |N + N^T|`` with ``N = dM/dt - k C(q, dq)`` (velocity part of C, no friction).

    Zero when ``N`` is skew-symmetric (the textbook property for ``k = 2``).
    """
    from scararepro.core.model import coriolis_matrix, mass_matrix_dot

    q, dq = np.asarray(q, float), np.asarray(dq, float)
    n = mass_matrix_dot(q, dq, params) - k * coriolis_matrix(q, dq, params)
    return float(np.max(np.abs(n + n.T)))


def skew_audit(states: Sequence[Sequence[float]] = SKEW_STATES) -> list[SkewRow]:
    """Residuals of eq. (4)'s printed and consistent C at ``states`` (see :class:`SkewRow`)."""
    from scararepro.core.model import nominal_params

    printed, consistent = nominal_params("printed"), nominal_params("consistent")
    out = []
    for s in states:
        q, dq = s[:2], s[2:]
        out.append(
            SkewRow(
                tuple(float(x) for x in s),  # type: ignore[arg-type]
                skew_residual(q, dq, printed, 2.0),
                skew_residual(q, dq, consistent, 2.0),
                skew_residual(q, dq, consistent, 1.0),
            )
        )
    return out


# ----------------------------------------------------------------------------- condition (47)
def condition47(
    alpha: float, b1: float, b2: float, e0: float, de0: float
) -> tuple[float, float, bool]:
    """The paper's sufficient condition (47) for one joint.

    ``alpha (2 b1 - alpha^3) > ((1/b2 + |de0| + alpha |e0|) + e0^2 / 2)^2``, with the
    initial error ``e0`` [rad] and its rate ``de0`` [rad/s]. Returns ``(lhs, rhs, holds)``.
    """
    lhs = alpha * (2.0 * b1 - alpha**3)
    rhs = ((1.0 / b2 + abs(de0) + alpha * abs(e0)) + 0.5 * e0 * e0) ** 2
    return lhs, rhs, lhs > rhs


@dataclass(frozen=True)
class Condition47Row:
    trial: str
    joint: int
    alpha: float
    b1: float
    b2: float
    e0: float
    de0: float
    lhs: float
    rhs: float
    holds: bool


def condition47_for_config(cfg: Mapping[str, Any]) -> list[Condition47Row]:
    """Condition (47) for both joints of a resolved trial config (``manifest.resolved_config``)."""
    gains = cfg.get("controller", {}).get("gains", {})
    alpha = gains.get("alpha", 2.0)
    a = (float(alpha), float(alpha)) if isinstance(alpha, int | float) else tuple(map(float, alpha))
    b1, b2 = float(gains.get("b1", 20.0)), float(gains.get("b2", 5.0))
    traj = cfg.get("trajectory", {})
    e0 = traj.get("initial_error", (0.0, 0.0))
    de0 = traj.get("initial_velocity_error", (0.0, 0.0))
    out = []
    for j in range(2):
        lhs, rhs, ok = condition47(a[j], b1, b2, float(e0[j]), float(de0[j]))
        out.append(Condition47Row(str(cfg.get("name", "?")), j + 1, a[j], b1, b2,
                                  float(e0[j]), float(de0[j]), lhs, rhs, ok))  # fmt: skip
    return out


@dataclass(frozen=True)
class Difference:
    """A row where our unit-free ratio differs from the paper's by more than ``tol``."""

    table: str
    row: str
    metric: str
    ours: float
    paper: float


#: Relative tolerance above which a ratio counts as "different from the paper" (our choice:
#: ratios printed to 4-5 significant figures, and run-to-run spread of the hardware unknown).
RATIO_DIFF_TOL = 0.05


def ratio_differences(
    table: str,
    ours: Mapping[str, Mapping[str, Any]],
    ref: Mapping[str, Any],
    tol: float = RATIO_DIFF_TOL,
) -> list[Difference]:
    """Rows whose IAE/ITAE ratio to :data:`RATIO_REFERENCE` differs from the paper's by > tol."""
    key = RATIO_REFERENCE[table]
    out = []
    for metric in ("IAE", "ITAE"):
        paper = ratios({k: float(v[metric]) for k, v in ref.get(table, {}).items()}, key)
        mine = ratios(
            {k: float(m[metric]) for k, m in ours.items() if m.get("status") == "ok"}, key
        )
        for row, p in paper.items():
            o = mine.get(row)
            if o is None or p is None or row == key:
                continue
            if abs(o - p) > tol * abs(p):
                out.append(Difference(table, row, metric, o, p))
    return out
