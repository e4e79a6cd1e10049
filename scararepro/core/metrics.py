"""Pure performance metrics of a trial (eq. 48 and the figures' error norm).

All integrals use the composite trapezoidal rule over the recorded samples ``t_0 .. t_K``
(error O(Ts^2) for smooth errors). Errors are converted to ``units`` (rad or deg) before
integrating; ``u`` is in the paper's normalised command units.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 1001)
>>> e = np.stack([np.ones_like(t), np.zeros_like(t)], 1)
>>> round(iae(t, e), 12), round(itae(t, e), 12)
(1.0, 0.5)
"""

from __future__ import annotations

import numpy as np

from scararepro.config import MetricsConfig
from scararepro.core.metric_registry import METRICS as METRICS
from scararepro.core.metric_registry import Metric as Metric
from scararepro.core.metric_registry import register_metric as register_metric

#: Version of the metrics.json layout (``results.records``): bump it with the keys of
#: :func:`compute`, which ``tests/test_metrics.py`` pins with it.
METRICS_SCHEMA = 1
#: The settings :func:`compute` takes when not given: the schema's own defaults (one place).
_DEFAULTS = MetricsConfig()


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.trapezoid(y, t)) if len(t) > 1 else 0.0


def _row_sum(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=1)`` of an (N, n) array, column by column: the same left-to-right sum
    (numpy adds fewer than 8 elements of a row in order), several times faster for n = 2.

    >>> x = np.random.default_rng(0).normal(size=(1000, 7))
    >>> bool(np.array_equal(_row_sum(x), x.sum(axis=1)))
    True
    """
    if x.shape[1] == 0 or x.shape[1] >= 8:
        return x.sum(axis=1)
    out = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        out += x[:, j]
    return out


def iae(t: np.ndarray, e: np.ndarray) -> float:
    """``int_0^T (|e_1| + |e_2|) dt`` (eq. 48)."""
    return _trapz(np.abs(e).sum(axis=1), t)


def running_iae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``int_0^t (|e_1| + |e_2|) dt'`` at every sample ``t_k`` (eq. 48 up to ``t_k``).

    The cumulative trapezoidal sum of :func:`iae`'s integrand, so its last value is
    :func:`iae` (to round-off) and its first is 0; the figures' running IAE ratio.

    >>> t = np.linspace(0.0, 2.0, 201); e = np.stack([np.ones_like(t), -np.ones_like(t)], 1)
    >>> r = running_iae(t, e); float(r[0]), round(float(r[100]), 12), round(float(r[-1]), 12)
    (0.0, 2.0, 4.0)
    """
    y = np.abs(e).sum(axis=1)
    out = np.zeros(len(t))
    if len(t) > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def itae(t: np.ndarray, e: np.ndarray) -> float:
    """``int_0^T t (|e_1| + |e_2|) dt`` (eq. 48)."""
    return _trapz(t * np.abs(e).sum(axis=1), t)


def error_norm(e: np.ndarray) -> np.ndarray:
    """``||e|| = sqrt(e_1^2 + e_2^2)`` per sample, the figures' quantity (Figs. 6, 11)."""
    return np.sqrt((e * e).sum(axis=1))


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of each column over ``window`` samples.

    The window spans ``2 (window // 2) + 1`` samples centred on each sample; near the
    ends it shrinks *symmetrically* (half-width ``min(window // 2, k, N - 1 - k)``), so a
    linear signal is reproduced exactly everywhere. (A one-sided shrink biased the ends by
    half the window times the slope, which the chatter metric read as chattering.)

    >>> moving_average(np.arange(5.0)[:, None], 3).ravel().tolist()
    [0.0, 1.0, 2.0, 3.0, 4.0]
    """
    if window <= 1:
        return x.copy()
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    n = len(x)
    h = window // 2
    if n <= 2 * h:  # every sample near an end
        k = np.arange(n)
        half = np.minimum(np.minimum(h, k), n - 1 - k)
        lo, hi = k - half, k + half + 1
        return (c[hi] - c[lo]) / (hi - lo)[:, None]
    out = np.empty((n, x.shape[1]))
    # interior, full window: slices (the same operations as the ends' gathers, bit for bit)
    out[h : n - h] = (c[2 * h + 1 : n + 1] - c[: n - 2 * h]) / float(2 * h + 1)
    k = np.concatenate([np.arange(h), np.arange(n - h, n)])
    half = np.minimum(k, n - 1 - k)
    lo, hi = k - half, k + half + 1
    out[k] = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


def chatter_window_empty(t: np.ndarray, chatter_skip: float) -> bool:
    """Whether the chattering window ``t >= t_0 + chatter_skip`` holds a single sample of
    several (``T = chatter_skip``: only the last one). There the centred average is the
    sample itself and the index would be round-off, so :func:`compute` gives NaN. (A skip
    longer than the trial keeps every sample instead.)

    >>> t = np.linspace(0.0, 1.0, 11)
    >>> chatter_window_empty(t, 1.0), chatter_window_empty(t, 0.9), chatter_window_empty(t, 5.0)
    (True, False, False)
    """
    t = np.asarray(t, dtype=float)
    return len(t) > 1 and int(np.count_nonzero(t >= t[0] + chatter_skip)) == 1


def compute(
    t: np.ndarray,
    e_rad: np.ndarray,
    u: np.ndarray,
    *,
    units: str = _DEFAULTS.units,
    chatter_window: float = _DEFAULTS.chatter_window,
    chatter_skip: float = _DEFAULTS.chatter_skip,
) -> dict[str, float]:
    """All scalar metrics of one trial as a flat dict of floats.

    Parameters
    ----------
    t : sample times [s], shape (N,).
    e_rad : tracking error ``q - q_ref`` [rad], shape (N, n) (n = 2 on the SR-800).
    u : control action, shape (N, n).
    units : ``"rad"`` or ``"deg"``: the unit of every error metric.
    chatter_window : moving-average window [s] separating chattering from the signal.
    chatter_skip : initial time [s] excluded from the chattering percentage.

    The defaults are :class:`~scararepro.config.MetricsConfig`'s (``metrics:`` in a config).

    ``chatter_pct_u{i}`` is ``100 * P99(|u_i - movavg(u_i)|) / max|u_i|`` over ``t >= t_0 +
    chatter_skip``: the amplitude of the high-frequency part of u relative to its maximum,
    the quantity of the paper's "about 10 %" claim (the 99th percentile, not the maximum,
    so that isolated switching events such as a payload step do not dominate).

    Then one key per entry of :data:`METRICS` (an added metric), computed on the same ``t``,
    ``e`` (in ``units``) and ``u``.
    """
    scale = 180.0 / np.pi if units == "deg" else 1.0
    # contiguous copies first: a loop's e and u are column views of its series (a stride of
    # 14 floats), on which every reduction below was 3-8 times slower (issue 22's speed)
    t = np.ascontiguousarray(t, dtype=float)
    e = np.ascontiguousarray(e_rad, dtype=float) * scale
    u = np.ascontiguousarray(u, dtype=float)
    abs_e = np.abs(e)
    abs_sum = _row_sum(abs_e)  # = abs_e.sum(axis=1), as iae() and itae() integrate
    dur = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    en = np.sqrt(_row_sum(e * e))  # = error_norm(e)
    out: dict[str, float] = {
        "IAE": _trapz(abs_sum, t),
        "ITAE": _trapz(t * abs_sum, t),
        "duration": dur,
        "e_norm_max": float(en.max()),
        "e_norm_mean": _trapz(en, t) / dur if dur > 0 else float(en[0]),
        "u_sq_integral": _trapz(_row_sum(u * u), t),
    }
    out["ITAE_over_IAE"] = out["ITAE"] / out["IAE"] if out["IAE"] > 0 else float("nan")
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    win = max(1, int(round(chatter_window / dt)))
    hf = u - moving_average(u, win)
    keep = t >= t[0] + chatter_skip
    if not np.any(keep):
        keep = np.ones_like(t, dtype=bool)
    empty_window = chatter_window_empty(t, chatter_skip)
    for j in range(e.shape[1]):  # per joint: 2 on the SR-800, n on a described arm
        i = j + 1
        out[f"IAE_{i}"] = _trapz(abs_e[:, j], t)
        out[f"rms_e{i}"] = float(np.sqrt(_trapz(e[:, j] ** 2, t) / dur)) if dur > 0 else 0.0
        out[f"max_abs_e{i}"] = float(abs_e[:, j].max())
        out[f"u{i}_max_abs"] = float(np.abs(u[:, j]).max())
        # chattering: total variation of u per second, and the high-frequency part's
        # peak as a percentage of max |u| (the paper's "about 10%" claim)
        out[f"tv_u{i}_per_s"] = float(np.abs(np.diff(u[:, j])).sum() / dur) if dur > 0 else 0.0
        umax = out[f"u{i}_max_abs"]
        amp = float(np.percentile(np.abs(hf[keep, j]), 99.0))
        out[f"chatter_pct_u{i}"] = (
            float("nan") if empty_window else (100.0 * amp / umax if umax else 0.0)
        )
    for name, entry in METRICS.items():  # the added metrics (docs/extending.md)
        if name in out:
            raise ValueError(f"metric {name!r} (registered) would replace a built-in metric")
        out[name] = float(entry.fn(t, e, u))
    return out


def compute_for(cfg: MetricsConfig, t: np.ndarray, e_rad: np.ndarray, u: np.ndarray) -> dict:
    """:func:`compute` with every setting of a trial's ``metrics:`` section.

    Passes ``cfg.model_dump()`` whole, so a new :class:`~scararepro.config.MetricsConfig`
    field reaches :func:`compute` (which raises TypeError for a field it does not take).
    """
    return compute(t, e_rad, u, **cfg.model_dump())
