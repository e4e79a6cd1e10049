"""Verdicts' building blocks, and an audit of the printed paper. Pure functions.

A verdict is computed from explicit checks (each one a sentence and a state: passed,
failed, or undecided when the data cannot tell; :func:`combine`). The rules themselves are
in :mod:`scararepro.report.rules`, one per claim of the registry
(``scararepro/data/claims.yaml``), dispatched by :mod:`scararepro.report.registry`. This
module keeps what they share (:class:`Check`, :class:`Verdict`, the series helpers) and the
audit of the printed paper (ratios, duplicated rows, skew symmetry, condition (47)).

Examples
--------
>>> combine([Check("a", True), Check("b", None)])
'partly reproduced'
>>> lhs, rhs, ok = condition47(alpha=2.0, b1=20.0, b2=5.0, e0=0.0, de0=0.0)
>>> (lhs, round(rhs, 12), ok)
(64.0, 0.04, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

REPRODUCED = "reproduced"
PARTLY = "partly reproduced"
NOT_REPRODUCED = "not reproduced"
INCONCLUSIVE = "inconclusive"
NOT_ASSESSED = "not assessed"
#: Every verdict, in the order the report explains them.
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, INCONCLUSIVE, NOT_ASSESSED)

#: Reference rows of the unit-free ratios: Table 1's baseline controller, and Table 2's
#: sin(atan), the saturation the paper proposes.
RATIO_REFERENCE = {"table1": "nonadaptive_smc", "table2": "sin_atan"}
#: The saturation proposed by the paper, compared against the others.
PROPOSED_SATURATION = "sin_atan"
#: Trials of Experiment 1: the proposed method, the baseline, and the other observer.
ADAPTIVE_TRIAL, BASELINE_TRIAL, MLP_TRIAL = "grnn_smc", "nonadaptive_smc", "mlp_smc"


@dataclass(frozen=True)
class Check:
    """One sentence of a rule and its state: passed, failed, or None (undecided)."""

    text: str
    passed: bool | None


@dataclass(frozen=True)
class Verdict:
    """The verdict on one paper claim, with the rule and the numbers that decide it.

    ``depends_on`` lists the interpretations the verdict inherits; ``registration`` says
    whether the rule was written before the result or which changes it had; ``scenario``
    names the runs judged ("paper scenario", or the modified scenario's name).
    """

    claim_id: str
    claim: str
    verdict: str
    rule: str
    checks: tuple[Check, ...] = ()
    numbers: tuple[tuple[str, str], ...] = ()
    note: str = ""
    depends_on: tuple[str, ...] = ()
    registration: str = ""
    scenario: str = "paper scenario"


def combine(checks: Sequence[Check]) -> str:
    """The verdict of a rule's checks.

    All pass -> reproduced; all fail -> not reproduced; all undecided -> inconclusive;
    some pass (the others failing or undecided) -> partly reproduced; fails and undecided
    without a pass -> not reproduced; no check -> not assessed.

    >>> combine([Check("a", True), Check("b", False)])
    'partly reproduced'
    >>> combine([Check("a", None), Check("b", None)])
    'inconclusive'
    >>> combine([Check("a", False), Check("b", None)])
    'not reproduced'
    """
    if not checks:
        return NOT_ASSESSED
    states = [c.passed for c in checks]
    n_pass = sum(s is True for s in states)
    n_fail = sum(s is False for s in states)
    if n_pass == len(states):
        return REPRODUCED
    if n_pass:
        return PARTLY
    if n_fail:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def mark(passed: bool | None) -> str:
    """The report's sign of a check state.

    >>> [mark(s) for s in (True, False, None)]
    ['\u2713', '\u2717', '?']
    """
    return "\u2713" if passed is True else "\u2717" if passed is False else "?"


def _fmt(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.6g}"


def effective_iae(m: Mapping[str, Any], key: str = "IAE") -> float:
    """IAE (or ``key``) for ranking: a diverged trial counts as the largest error (+inf)."""
    return float(m[key]) if m.get("status") == "ok" else math.inf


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
    """Condition (47) for every joint of a resolved trial config (``manifest.resolved_config``):
    two on the SR-800, n on a described arm (a scalar gain or error is every joint's)."""
    gains = cfg.get("controller", {}).get("gains", {})
    traj = cfg.get("trajectory", {})
    values = {
        "alpha": gains.get("alpha", 2.0), "b1": gains.get("b1", 20.0),
        "b2": gains.get("b2", 5.0), "e0": traj.get("initial_error", (0.0, 0.0)),
        "de0": traj.get("initial_velocity_error", (0.0, 0.0)),
    }  # fmt: skip
    # the joint count: any per-joint vector (a Panda's scalar gains and errors leave it to
    # its joint-space trajectory's centre, or a Cartesian path's posture)
    joint_vectors = list(values.values()) + [traj.get("posture")]
    if traj.get("space", "joint") == "joint":
        joint_vectors += [traj.get(k) for k in ("centre", "amplitude", "omega", "phase")]
    lengths = [len(v) for v in joint_vectors if isinstance(v, list | tuple)]
    n = max(lengths) if lengths else 2

    def per_joint(v: Any, j: int) -> float:
        return float(v) if isinstance(v, int | float) else float(v[j])

    out = []
    for j in range(n):
        a, b1, b2, e0, de0 = (per_joint(values[k], j) for k in ("alpha", "b1", "b2", "e0", "de0"))
        lhs, rhs, ok = condition47(a, b1, b2, e0, de0)
        out.append(Condition47Row(str(cfg.get("name", "?")), j + 1, a, b1, b2, e0, de0,
                                  lhs, rhs, ok))  # fmt: skip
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


def threshold_values(entry: Mapping[str, Any]) -> dict[str, float]:
    """``{name: value}`` of a claims-file entry's thresholds.

    >>> threshold_values({"thresholds": {"alpha": {"value": 0.05, "reason": "r"}}})
    {'alpha': 0.05}
    """
    return {k: float(v["value"]) for k, v in (entry.get("thresholds") or {}).items()}


def error_norm_series(series: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(t, ||e||)`` of a stored series (columns ``t, e1, e2``, units as stored)."""
    t = series["t"].to_numpy(float)
    e = np.hypot(series["e1"].to_numpy(float), series["e2"].to_numpy(float))
    return t, e


def payload_recovery(
    series: Any, t_change: float, window: float, tolerance: float
) -> tuple[float, float, float]:
    """``(level, relative peak, recovery time)`` of ``||e||`` at a payload step.

    ``level`` is ``max ||e||`` over ``[t_change - window, t_change)``, the peak ``max ||e||``
    over ``[t_change, t_change + window]`` divided by ``level``, and the recovery time the
    last time after ``t_change`` with ``||e|| > (1 + tolerance) level``, minus ``t_change``
    (0 when never; ``inf`` when still above at the last sample).

    >>> import pandas as pd
    >>> t = np.arange(0.0, 30.0, 0.5)
    >>> e = np.where((t >= 20) & (t < 23), 3.0, 1.0)
    >>> payload_recovery(pd.DataFrame({"t": t, "e1": e, "e2": 0 * t}), 20.0, 10.0, 0.2)
    (1.0, 3.0, 2.5)
    """
    t, e = error_norm_series(series)
    before = e[(t >= t_change - window) & (t < t_change)]
    after_w = e[(t >= t_change) & (t <= t_change + window)]
    if before.size == 0 or after_w.size == 0:
        return math.nan, math.nan, math.nan
    level = float(before.max())
    peak = float(after_w.max()) / level if level > 0 else math.inf
    above = (t >= t_change) & (e > (1.0 + tolerance) * level)
    if not above.any():
        return level, peak, 0.0
    last = int(np.flatnonzero(above)[-1])
    if last == len(t) - 1:
        return level, peak, math.inf
    return level, peak, float(t[last] - t_change)


def lyapunov_trace(series: Any, b2: float, b3: float, b4: float) -> np.ndarray:
    """The candidate ``L`` of eq. (24) along a stored series, with ideal weights taken as 0.

    ``L = sum_i (sqrt(1 + (b2 r_i)^2) / b2 + e_i^2 / 2) + ||W_a||^2 / (2 b3) + ||W_B||^2 /
    (2 b4)``, with ``e, r`` in the stored units (rad) and ``||W||`` the Frobenius norms
    ``w_norm_a, w_norm_b`` (NaN, i.e. no observer, counts as 0). The weight errors of
    eq. (24) are ``W - W*``; the series cannot give ``W*``, so ``W* = 0`` is used: exact for
    an exact model (``delta = 0``), an approximation otherwise (docs/model.md).

    >>> import pandas as pd
    >>> s = pd.DataFrame({"e1": [0.0], "e2": [2.0], "r1": [0.0], "r2": [0.0],
    ...                   "w_norm_a": [2.0], "w_norm_b": [float("nan")]})
    >>> lyapunov_trace(s, b2=1.0, b3=2.0, b4=1.0).tolist()
    [5.0]
    """
    out = np.zeros(len(series))
    for i in (1, 2):
        r = series[f"r{i}"].to_numpy(float)
        e = series[f"e{i}"].to_numpy(float)
        out += np.sqrt(1.0 + (b2 * r) ** 2) / b2 + 0.5 * e * e
    for col, b in (("w_norm_a", b3), ("w_norm_b", b4)):
        if col in series:
            w = np.nan_to_num(series[col].to_numpy(float), nan=0.0)
            out += w * w / (2.0 * b)
    return out


def period_means(t: np.ndarray, y: np.ndarray, period: float) -> tuple[float, float]:
    """Mean of ``y`` over the first and over the last full ``period`` of ``t``.

    >>> period_means(np.arange(0.0, 20.0, 1.0), np.arange(20.0), 10.0)
    (4.5, 14.5)
    """
    first = y[t < t[0] + period]
    last = y[t > t[-1] - period]
    return float(first.mean()), float(last.mean())


def running_rise(v: np.ndarray) -> float:
    """Largest rise of ``v`` above its running minimum, relative to ``v[0]``.

    >>> running_rise(np.array([4.0, 3.0, 3.5, 1.0]))
    0.125
    """
    if v.size == 0 or v[0] == 0:
        return math.nan
    return float(np.max(v - np.minimum.accumulate(v)) / abs(v[0]))
