"""The one "tracking lost" rule of every study and verdict, and the counts it gives.

A trial **lost tracking** when

* it diverged (``status == "diverged"``, docs/model.md 2.6), or
* its IAE is not finite, or
* its IAE exceeds :data:`LOST_FACTOR` times its **reference IAE**: the mean IAE of the
  ``ok`` trials of the study's stated reference point (the ideal plant of the hardware
  study, docs/model.md 6.1) with the same variant and the same value of every other key
  that the reference does not fix (:func:`reference_iae`).

Where a study states no reference point, the IAE part has no reference and only the first
two parts apply (the report says so). Ten times is far above any replicate scatter (the
replicates of one point differ by a few percent, docs/sweeps.md), so the multiple flags only
loops that have stopped following the reference. Trials with ``status == "error"`` did not
run to the end: they are neither kept nor lost but counted as errors.

Lost trials are excluded from every accuracy statistic (mean, interval, paired test) and
counted per variant and level as a result of their own (:func:`lost_counts`,
:func:`count_test`): no trial or pair leaves a statistic without the count saying so.

Examples
--------
>>> tracking_lost(["ok", "diverged", "ok", "error"], [1.0, 2.0, 50.0, float("nan")], 2.0)
array([False,  True,  True, False])
>>> r = count_test(45, 120, 68, 120)
>>> r.unit, r.n_a, r.n_b, round(r.p, 4) < 0.05
('trial', 120, 120, True)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats as st

#: A trial lost tracking above this multiple of its reference IAE (docs/model.md 6.1).
LOST_FACTOR = 10.0

#: The rule in one sentence, for captions and notes (the report and the CLI quote it).
LOST_RULE = (
    "a trial lost tracking if it diverged, its IAE is not finite, or its IAE exceeds "
    f"{LOST_FACTOR:g} times the mean IAE of the ok trials of the study's reference point "
    "(same variant and other keys); lost trials are excluded from the accuracy statistics "
    "and counted"
)


def tracking_lost(
    status: ArrayLike,
    iae: ArrayLike,
    reference: ArrayLike | None = None,
    factor: float = LOST_FACTOR,
) -> np.ndarray:
    """Boolean array: which trials lost tracking under the rule of this module.

    ``status`` and ``iae`` are per trial; ``reference`` is the reference IAE of each trial
    (a scalar, an array, or None for "no reference": then only divergence and a non-finite
    IAE count). A ``nan`` reference leaves that trial's IAE part unapplied. ``error`` trials
    are never "lost" (they are counted as errors).
    """
    s = np.asarray(status, dtype=object)
    v = np.asarray(iae, dtype=float)
    if s.shape != v.shape:
        raise ValueError(f"status and iae need equal shapes, got {s.shape} and {v.shape}")
    if factor <= 0:
        raise ValueError(f"factor must be > 0, got {factor}")
    ran = s != "error"
    lost = (s == "diverged") | (ran & ~np.isfinite(v))
    if reference is not None:
        ref = np.broadcast_to(np.asarray(reference, dtype=float), v.shape)
        with np.errstate(invalid="ignore"):
            over = np.isfinite(ref) & np.isfinite(v) & (v > factor * ref)
        lost = lost | (ran & over)
    return np.asarray(lost, dtype=bool)


def reference_iae(
    df: Any,
    reference: Mapping[str, Any],
    match: Sequence[str] = ("variant",),
    value: str = "IAE",
) -> np.ndarray:
    """Per row of the tidy table ``df``: the mean ``value`` of the ok trials of the reference
    point with the same values of the ``match`` columns (``nan`` where there are none).

    ``reference`` maps columns to the values that make a row a reference trial, e.g.
    ``{"notes": "ideal plant"}``; a ``None`` value matches a missing cell (an option
    switched off, e.g. ``plant.actuator.bandwidth: null``). ``match`` are the columns a
    trial shares with its reference (the variant, and the swept keys the reference does not
    fix).
    """
    import pandas as pd

    if not reference:
        return np.full(len(df), np.nan)
    missing = [k for k in (*reference, *match) if k not in df.columns]
    if missing:
        raise KeyError(f"reference_iae: no column {missing[0]!r} in the table")
    is_ref = (df["status"] == "ok").to_numpy().copy()
    for k, v in reference.items():
        # ``null`` names the option switched off (e.g. no low-pass filter): a missing cell
        is_ref &= (df[k].isna() if v is None else df[k] == v).to_numpy()
    ref = df[is_ref]
    if ref.empty:
        return np.full(len(df), np.nan)
    keys = list(match)
    if not keys:
        return np.full(len(df), float(ref[value].astype(float).mean()))
    means = ref.groupby(keys, dropna=False)[value].mean().rename("__ref__").reset_index()
    merged = pd.merge(df[keys].reset_index(drop=True), means, on=keys, how="left")
    return merged["__ref__"].to_numpy(float)


@dataclass(frozen=True)
class CountTest:
    """Lost-tracking counts of two groups and Fisher's exact test of their difference.

    The unit is the trial: each trial is one draw of what the replicates vary (the noise
    seed at least), so the counts estimate how often a condition loses tracking.
    """

    lost_a: int
    n_a: int
    lost_b: int
    n_b: int
    odds_ratio: float
    p: float
    unit: str = "trial"
    test: str = "Fisher exact (two-sided)"

    @property
    def rate_a(self) -> float:
        return self.lost_a / self.n_a if self.n_a else float("nan")

    @property
    def rate_b(self) -> float:
        return self.lost_b / self.n_b if self.n_b else float("nan")


def count_test(lost_a: int, n_a: int, lost_b: int, n_b: int) -> CountTest:
    """Fisher's exact test (two-sided) of ``lost_a / n_a`` against ``lost_b / n_b``.

    ``p = 1`` when neither or both groups lose everything (no difference to test).
    """
    for name, k, n in (("a", lost_a, n_a), ("b", lost_b, n_b)):
        if not 0 <= k <= n:
            raise ValueError(f"group {name}: need 0 <= lost <= n, got {k} of {n}")
    if n_a == 0 or n_b == 0:
        return CountTest(lost_a, n_a, lost_b, n_b, float("nan"), float("nan"))
    res = st.fisher_exact([[lost_a, n_a - lost_a], [lost_b, n_b - lost_b]])
    return CountTest(lost_a, n_a, lost_b, n_b, float(res.statistic), float(res.pvalue))


@dataclass(frozen=True)
class LostCount:
    """One group's counts: trials, ok (kept), lost (of which diverged), errors."""

    group: tuple
    trials: int
    kept: int
    lost: int
    diverged: int
    errors: int


def lost_counts(df: Any, by: Sequence[str], lost: Sequence[bool] | np.ndarray) -> list[LostCount]:
    """Counts per group of the columns ``by`` (sorted), given the lost mask of each row."""
    mask = np.asarray(lost, dtype=bool)
    if mask.shape != (len(df),):
        raise ValueError(f"lost mask needs {len(df)} entries, got {mask.shape}")
    d = df.assign(__lost__=mask)
    out = []
    for key, g in d.groupby(list(by), sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        err = int((g["status"] == "error").sum())
        n_lost = int(g["__lost__"].sum())
        out.append(
            LostCount(
                group=key, trials=len(g), kept=len(g) - n_lost - err, lost=n_lost,
                diverged=int((g["status"] == "diverged").sum()), errors=err,
            )
        )  # fmt: skip
    return out


def kept(df: Any, lost: Sequence[bool] | np.ndarray) -> Any:
    """The rows that enter accuracy statistics: status ok and not lost."""
    mask = np.asarray(lost, dtype=bool)
    return df[(df["status"] == "ok").to_numpy() & ~mask]
