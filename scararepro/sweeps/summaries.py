"""One summary of a stored sweep, shared by the CLI, the report and the claims.

Every mean here is over the same subset, the **kept trials** (status ok and tracking not
lost, :mod:`scararepro.core.exclusion`), with the same interval (the bootstrap percentile
interval of :func:`scararepro.core.stats.bootstrap_mean_ci`, which stays within the samples'
range, so an IAE interval is never below 0), beside the median. Rows are grouped by the
variant and every grid or zip key; the draws of a ``random`` axis and the replicates are
pooled on purpose, and :func:`pooled_over` says so in words.

* :func:`study_spec` - the spec of a stored sweep (from its manifest);
* :func:`lost_mask` - the tracking-lost mask of each row under the study's stated rule;
* :func:`summary_rows` - the per-level table;
* :func:`group_keys`, :func:`pooled_over` - what a row is over.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from scararepro.core.exclusion import LostCount, lost_counts, reference_iae, tracking_lost
from scararepro.core.stats import BOOTSTRAP_METHOD, MeanCI, bootstrap_mean_ci
from scararepro.sweeps.spec import SweepSpec

#: The subset every summary mean is over.
KEPT = "kept trials (status ok, tracking not lost)"
#: The interval every summary mean carries.
INTERVAL = f"95 % {BOOTSTRAP_METHOD}"


def study_spec(manifest: Mapping[str, Any], df: Any = None) -> SweepSpec:
    """The :class:`SweepSpec` a stored sweep was run with.

    A manifest without a stored spec (older ones) gets its ``swept_keys`` as grid keys, so
    that nothing is pooled over them silently, and the replicate count of ``df``.
    """
    sweep = manifest.get("sweep") or {}
    raw = dict(sweep.get("spec") or {})
    known = set(SweepSpec.model_fields)
    spec = SweepSpec.model_validate({k: v for k, v in raw.items() if k in known})
    if spec.grid or spec.zip or spec.random is not None:
        return spec
    keys = [k for k in sweep.get("swept_keys") or [] if df is None or k in df.columns]
    if not keys:
        return spec
    reps = int(df["seed"].nunique()) if df is not None and "seed" in df and len(df) else 1
    return SweepSpec.model_validate({**raw, "grid": {k: [None] for k in keys},
                                     "replicates": reps})  # fmt: skip


def _axes(spec: SweepSpec) -> list[list[str]]:
    """The spec's axes: each grid key alone, all zip keys together, all random keys."""
    axes = [[k] for k in spec.grid]
    if spec.zip:
        axes.append(list(spec.zip))
    if spec.random is not None:
        axes.append(list(spec.random.params))
    return axes


def reference_match(spec: SweepSpec, columns: Sequence[str]) -> list[str]:
    """Columns a trial shares with its reference: the variant and the swept keys on an axis
    that the reference point does not fix."""
    ref = set(spec.exclusion.reference)
    match = ["variant"]
    for axis in _axes(spec):
        if not ref.intersection(axis):
            match += [k for k in axis if k in columns]
    return match


def lost_mask(df: Any, spec: SweepSpec) -> np.ndarray:
    """Which rows lost tracking under the study's stated rule (docs/sweeps.md)."""
    ex = spec.exclusion
    ref = None
    if ex.reference:
        ref = reference_iae(df, ex.reference, reference_match(spec, list(df.columns)))
    # a sweep stopped before any trial was stored (a lost cluster) has no metric columns
    iae = df["IAE"].astype(float) if "IAE" in df else pd.Series(np.nan, index=df.index)
    status = df["status"] if "status" in df else pd.Series("error", index=df.index)
    return tracking_lost(status, iae, ref, ex.factor)


def rule_text(spec: SweepSpec) -> str:
    """The study's tracking-lost rule in one sentence."""
    ex = spec.exclusion
    if not ex.reference:
        return (
            "Tracking lost: the trial diverged or its IAE is not finite (the study states no "
            "reference point, so no IAE multiple applies)."
        )
    point = ", ".join(f"{k} = {v}" for k, v in ex.reference.items())
    return (
        f"Tracking lost: the trial diverged, its IAE is not finite, or its IAE exceeds "
        f"{ex.factor:g} times the mean IAE of the ok trials at the reference point ({point}) "
        "with the same variant and other keys."
    )


def group_keys(spec: SweepSpec, df: Any) -> list[str]:
    """The variant and every grid or zip key that varies (random axes are pooled)."""
    keys = ["variant"]
    for k in (*spec.grid, *spec.zip):
        if k in df.columns and df[k].nunique(dropna=False) > 1:
            keys.append(k)
    return keys


def pooled_over(spec: SweepSpec, df: Any) -> str:
    """What each summary row pools, in words."""
    parts = []
    if spec.random is not None:
        parts.append(f"the {spec.random.n} random draws of {', '.join(spec.random.params)}")
    reps = spec.replicates
    if reps > 1:
        what = (
            "noise seeds only" if not spec.drawn_keys
            else "seeds and draws of " + ", ".join(spec.drawn_keys)
        )  # fmt: skip
        parts.append(f"{reps} replicates ({what})")
    return "pooled over " + " and ".join(parts) if parts else "one trial per row"


@dataclass(frozen=True)
class SummaryRow(LostCount):
    """One group of the per-level table: the counts of
    :class:`~scararepro.core.exclusion.LostCount` (one definition of them), the mean IAE of
    the kept trials with its bootstrap interval, and their median."""

    mean: MeanCI
    median: float


def summary_rows(df: Any, spec: SweepSpec, lost: np.ndarray | None = None,
                 keys: Sequence[str] | None = None) -> list[SummaryRow]:  # fmt: skip
    """Per group of ``keys`` (default :func:`group_keys`): counts
    (:func:`scararepro.core.exclusion.lost_counts`), and the mean IAE of the kept trials
    with its bootstrap interval and the median. Groups come in the order the study lists
    them (first appearance in the table, which is in trial order), not sorted as strings
    (``elastic K 300`` before ``elastic K 1000``)."""
    mask = lost_mask(df, spec) if lost is None else np.asarray(lost, dtype=bool)
    keys = list(keys) if keys is not None else group_keys(spec, df)
    counts = lost_counts(df, keys, mask)
    d = df.assign(__lost__=mask)
    out = []
    for c, (_key, g) in zip(counts, d.groupby(keys, sort=True, dropna=False), strict=True):
        keep = (g["status"] == "ok") & ~g["__lost__"]
        v = g.loc[keep, "IAE"].to_numpy(float)
        out.append(
            SummaryRow(
                **asdict(c), mean=bootstrap_mean_ci(v),
                median=float(np.median(v)) if v.size else float("nan"),
            )
        )  # fmt: skip
    # the sorted groups, put in the order of their first row (NaN keys included)
    first = dict.fromkeys(d.groupby(keys, sort=True, dropna=False).ngroup().tolist())
    return [out[i] for i in first]


def fmt(x: float, digits: int = 4) -> str:
    """A number for a summary cell (``-`` when not finite)."""
    return f"{x:.{digits}g}" if np.isfinite(x) else "-"


def mean_text(c: MeanCI) -> str:
    """``mean [low, high]``, or the one value, or ``-``."""
    if c.n == 0:
        return "-"
    if c.n == 1 or not np.isfinite(c.low):
        return fmt(c.mean)
    return f"{fmt(c.mean)} [{fmt(c.low)}, {fmt(c.high)}]"
