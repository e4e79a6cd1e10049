"""Logged tracking runs: read one (CSV, Parquet or ROS bag) and derive the stored result shape.

:func:`read_log` is the dispatcher: a ROS bag goes to :mod:`scararepro.results.bags`, a CSV
or Parquet file to :mod:`scararepro.results.tables`; both validate their columns through
:func:`scararepro.results.logdata.from_columns` (format and rules in docs/logs.md), which
checks the whole log before anything is returned, converts units to rad and s, resamples
(if asked) and derives the missing velocities. :func:`to_series` and
:func:`scararepro.results.records.log_record` turn the result into the same
``series.parquet`` and ``metrics.json`` payloads as a simulated trial. Nothing here writes
files.

Every problem is raised as :class:`~scararepro.results.logdata.LogError`, whose message is
one line naming the file, the row or column, and what was expected. The shared names of
:mod:`scararepro.results.logdata` are importable from here too.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from scararepro.config import BagMapping, LogTrialConfig
from scararepro.core import metrics as metrics_mod
from scararepro.core.controllers import sliding_variable
from scararepro.results import bags, tables
from scararepro.results.logdata import (
    DT_TOLERANCE,
    LOG_ANGLE_LIMIT,
    LOG_COLUMNS,
    MAX_ABS_ANGLE,
    MAX_ABS_COMMAND,
    MAX_ABS_VELOCITY,
    MAX_ROWS,
    MIN_ROWS,
    OPTIONAL,
    REQUIRED,
    LogData,
    LogError,
    check_sampling,
    derivative,
    first_not_increasing,
    from_columns,
    printable,
    resample_linear,
    show,
)

__all__ = [
    "DT_TOLERANCE", "LOG_ANGLE_LIMIT", "LOG_COLUMNS", "MAX_ABS_ANGLE", "MAX_ABS_COMMAND",
    "MAX_ABS_VELOCITY", "MAX_ROWS", "MIN_ROWS", "OPTIONAL", "REQUIRED", "LogData", "LogError",
    "check_sampling", "derivative", "first_not_increasing", "from_columns", "printable",
    "read_log", "read_trial_log", "resample_linear", "show", "to_series", "tracking_errors",
    "trial_metrics",
]  # fmt: skip


def read_log(
    path: Path,
    *,
    fmt: str = "auto",
    angle: str = "rad",
    time: str = "s",
    resample: str = "refuse",
    unit_check: str = "warn",
    bag: BagMapping | None = None,
) -> LogData:
    """Read, validate and complete one log file (see docs/logs.md for every rule).

    Parameters
    ----------
    path : CSV or Parquet file, or a ROS bag (a rosbag2 folder, ``.mcap``, ``.db3``, ``.bag``).
    fmt : ``"auto"`` (from the suffix), ``"csv"``, ``"parquet"`` or ``"bag"``.
    angle : unit of the angle columns, ``"rad"`` or ``"deg"`` (velocities: angle per time).
    time : unit of ``t``, ``"s"`` or ``"ms"``.
    resample : ``"refuse"`` an irregular log, or interpolate it ``"linear"``-ly.
    unit_check : ``"warn"`` or ``"error"`` when ``|angle| > LOG_ANGLE_LIMIT`` with rad.
    bag : how a ROS bag maps to the columns (``fmt="bag"``, or a bag folder or suffix);
        None: the layout ``scararepro export --format mcap|rosbag2`` writes.

    Returns
    -------
    LogData in rad, rad/s and s, ``t`` shifted to start at 0.

    Raises
    ------
    LogError
        With a one-line message naming the file, row or column, and what was expected.
    """
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: log file does not exist")
    if fmt == "bag" or (fmt == "auto" and bags.is_bag(path)):
        return bags.read_bag(path, bag, angle=angle, resample=resample, unit_check=unit_check)
    if bag is not None:
        raise LogError(
            f"{path}: the trial has a bag: section but this is not a ROS bag (expected a "
            "rosbag2 folder, .mcap, .db3 or .bag; or set format: bag)"
        )
    return tables.read_table(
        path, fmt=fmt, angle=angle, time=time, resample=resample, unit_check=unit_check
    )


def tracking_errors(
    q: np.ndarray, dq: np.ndarray, q_ref: np.ndarray, dq_ref: np.ndarray, alpha
) -> tuple[np.ndarray, np.ndarray]:
    """``e = q - q_ref`` (eq. 5) and ``r = de + alpha e`` (eq. 6) with ``de = dq - dq_ref``."""
    e = q - q_ref
    return e, sliding_variable(e, dq - dq_ref, alpha)


def read_trial_log(cfg: LogTrialConfig, *, strict: bool = False) -> LogData:
    """:func:`read_log` with a log trial's settings; ``strict`` turns unit warnings to errors.

    The trial's metrics are computed once here too, so that a log whose metrics come out
    non-finite is refused before anything is written (:func:`trial_metrics`).
    """
    data = read_log(
        Path(cfg.path),
        fmt=cfg.format,
        angle=cfg.units.angle,
        time=cfg.units.time,
        resample=cfg.resample,
        unit_check="error" if strict else cfg.unit_check,
        bag=cfg.bag,
    )
    data.metrics = trial_metrics(cfg, data)
    return data


# --------------------------------------------------------------------------- result shape
def to_series(data: LogData, alpha, links: tuple[float, float]) -> pd.DataFrame:
    """The stored series (``scararepro.core.scenario.SERIES_COLUMNS``) of a log.

    ``e``, ``r`` are derived with ``alpha``; x, y by forward kinematics with ``links`` [m];
    ``delta_hat`` is NaN when not logged; ``delta`` (the true mismatch), ``w_norm_a`` and
    ``w_norm_b`` are always NaN (a log knows neither the true plant nor the weights).
    """
    from scararepro.core.model import forward_kinematics
    from scararepro.core.scenario import SERIES_COLUMNS

    e, r = tracking_errors(data.q, data.dq, data.q_ref, data.dq_ref, alpha)
    n = len(data.t)
    dh = data.delta_hat if data.delta_hat is not None else np.full((n, 2), np.nan)
    cols = [
        data.t[:, None], data.q, data.dq, data.q_ref, data.dq_ref, e, r, data.u, dh,
        np.full((n, 2), np.nan), np.full((n, 2), np.nan), forward_kinematics(data.q, links),
        forward_kinematics(data.q_ref, links),
    ]  # fmt: skip
    return pd.DataFrame(np.hstack(cols), columns=list(SERIES_COLUMNS))


#: Metrics that are NaN by definition in a case, and the case: ITAE/IAE when IAE = 0.
_NAN_BY_DEFINITION = {"ITAE_over_IAE": lambda m: m["IAE"] == 0}
#: The log columns each metric is computed from (for messages).
_METRIC_COLUMNS = {"u": "t, u1, u2", "tv_u": "t, u1, u2", "chatter": "t, u1, u2"}


def trial_metrics(cfg: LogTrialConfig, data: LogData) -> dict[str, float]:
    """:func:`scararepro.core.metrics.compute` of a logged trial, refused when not finite.

    Raises
    ------
    LogError
        When a metric overflows (e.g. ``t`` spans 1e300 s), naming the metric.
    """
    e = data.q - data.q_ref
    try:
        with np.errstate(all="ignore"):  # overflow is reported below, not as a warning
            m = metrics_mod.compute_for(cfg.metrics, data.t, e, data.u)
    except OverflowError as exc:  # e.g. the chatter window in samples overflows an int
        raise LogError(
            f"{data.path}: the metrics cannot be computed ({exc}); "
            f"the time step dt = {data.dt:.4g} s is not a sampling step"
        ) from None
    for k, v in m.items():
        if math.isfinite(v) or (k in _NAN_BY_DEFINITION and _NAN_BY_DEFINITION[k](m)):
            continue
        if k.startswith("chatter_pct_u") and metrics_mod.chatter_window_empty(
            data.t, cfg.metrics.chatter_skip
        ):  # a window of one sample: not a number by definition (docs/model.md, Metrics)
            continue
        src = next((c for p, c in _METRIC_COLUMNS.items() if k.startswith(p)), "t, q, q_ref")
        raise LogError(
            f"{data.path}: metric {k!r} = {v} is not finite (from columns {src}; t spans "
            f"{float(data.t[-1]):.4g} s); expected finite metrics: are t and its units right?"
        )
    return m
