"""The one builder of a trial's ``metrics.json`` record: simulated, logged or errored.

Every record carries the same identity fields (:func:`identity`) and the metrics of
:func:`scararepro.core.metrics.compute_for`; a new metric or identity field is added here once,
and the runner, the sweeps and logged trials all get it. Pure: builds dicts, writes
nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from scararepro.config import LogTrialConfig, TrialConfig
from scararepro.core import metrics as metrics_mod

if TYPE_CHECKING:
    from scararepro.core.scenario import SimResult
    from scararepro.results.logs import LogData


def identity(cfg: TrialConfig | LogTrialConfig, *, T: float, Ts: float) -> dict[str, Any]:
    """What names a trial in its record: config hash, variant, units, ``T``, ``Ts`` [s]."""
    return {
        "config_hash": cfg.config_hash(),
        "controller": cfg.controller.kind,
        "saturation": cfg.saturation.kind,
        "law_form": cfg.controller.law_form,
        "units": cfg.metrics.units,
        "T": T,
        "Ts": Ts,
    }


def _record(
    cfg: TrialConfig | LogTrialConfig,
    *,
    source: str,
    status: str,
    T: float,
    Ts: float,
    seed: int | None,
    diverged_at: float | None = None,
    reason: str | None = None,
    body: dict[str, Any] | None = None,
) -> dict[str, Any]:
    return {
        "schema_version": metrics_mod.METRICS_SCHEMA,
        "trial": cfg.name,
        "source": source,
        "status": status,
        "diverged_at": diverged_at,
        "reason": reason,
        "complete": status == "ok",
        "seed": seed,
        **identity(cfg, T=T, Ts=Ts),
        **(body or {}),
    }


def weight_metrics(w_norms: np.ndarray) -> dict[str, float]:
    """Final and largest observer weight norms (``a``- and ``B``-weights): weight drift."""
    if len(w_norms) == 0:
        return {}
    return {
        "w_norm_a_final": float(w_norms[-1, 0]),
        "w_norm_b_final": float(w_norms[-1, 1]),
        "w_norm_a_max": float(w_norms[:, 0].max()),
        "w_norm_b_max": float(w_norms[:, 1].max()),
    }


def sim_record(cfg: TrialConfig, result: SimResult, engine: str) -> dict[str, Any]:
    """The record of a simulated trial run on ``engine`` (``numba`` or ``reference``)."""
    m = metrics_mod.compute_for(cfg.metrics, result.t, result.e, result.u)
    body = {
        "loop_fallbacks": result.loop_fallbacks,
        **m,
        **weight_metrics(result.w_norms),
        "engine": engine,
    }
    return _record(
        cfg, source="sim", status=result.status, T=cfg.timing.T, Ts=cfg.timing.Ts,
        seed=cfg.timing.seed, diverged_at=result.diverged_at, reason=result.reason, body=body,
    )  # fmt: skip


def error_record(cfg: TrialConfig, reason: str) -> dict[str, Any]:
    """The record of a trial that raised (status ``error``; no metrics)."""
    return _record(
        cfg, source="sim", status="error", T=cfg.timing.T, Ts=cfg.timing.Ts,
        seed=cfg.timing.seed, reason=reason,
    )  # fmt: skip


def log_record(cfg: LogTrialConfig, data: LogData, metrics: dict[str, float]) -> dict[str, Any]:
    """The record of a logged trial, with the metrics computed when its log was read."""
    body = {
        "loop_fallbacks": 0,
        "metadata": cfg.metadata.model_dump(mode="json"),
        "log": {
            "path": str(data.path),
            "format": data.format,
            "sha256": data.sha256,
            "rows": data.rows_read,
            "samples": len(data.t),
            "t0_s": data.t0,
            "resampled": data.resampled,
            "derived": list(data.derived),
            "angle_unit": cfg.units.angle,
            "time_unit": cfg.units.time,
            "warnings": list(data.warnings),
        },
        **metrics,
    }
    return _record(
        cfg, source="log", status="ok", T=float(data.t[-1]), Ts=data.dt, seed=None, body=body
    )
