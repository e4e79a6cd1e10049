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
    from scararepro.results.logdata import LogData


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


def used_plugins(cfg: TrialConfig | LogTrialConfig) -> list[dict[str, Any]]:
    """The plugins behind a trial's record: those its config names (``cfg.plugins``) and
    those that registered a metric it carries (:data:`scararepro.core.metrics.METRICS`)."""
    from scararepro import plugins

    out = [r.model_dump(mode="json") for r in getattr(cfg, "plugins", ())]
    seen = {(r["source"], r["name"], r.get("path")) for r in out}
    for name in metrics_mod.METRICS:
        p = plugins.origin("metric", name)
        if p is not None and (p.source, p.name, p.path) not in seen:
            seen.add((p.source, p.name, p.path))
            rec = p.record()
            out.append({k: rec[k] for k in ("source", "name", "version", "sha256", "path",
                                             "distribution")})  # fmt: skip
    return out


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
    used = used_plugins(cfg)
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
        **({"plugins": used} if used else {}),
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


#: Bin width [s] of the envelope of ``||e||`` stored around a payload step (:func:`payload_step`).
PAYLOAD_BIN_S = 0.1


def payload_step(
    t: np.ndarray, e_rad: np.ndarray, change_time: float, bin_s: float = PAYLOAD_BIN_S
) -> dict[str, Any] | None:
    """The envelope of ``||e||`` [rad] around a payload step: its max per ``bin_s`` bin.

    Bin ``k`` covers ``[change_time + k bin_s, change_time + (k + 1) bin_s)``; the list
    ``e_norm_max_rad`` starts at bin ``first_bin`` (negative: before the change) and ends
    with the bin of the last sample; a bin without samples is None. Threshold-free, so the
    report applies the recovery rule of ``robustness-payload`` (scararepro/data/claims.yaml)
    to a sweep's table without the series. Values keep 4 significant digits.

    >>> t = np.arange(0.0, 0.45, 0.05)
    >>> e = np.stack([np.where(t >= 0.2, 2.0, 1.0), 0.0 * t], 1)
    >>> payload_step(t, e, 0.2)
    {'time': 0.2, 'bin_s': 0.1, 'first_bin': -2, 'e_norm_max_rad': [1.0, 1.0, 2.0, 2.0, 2.0]}
    """
    if len(t) == 0:
        return None
    en = metrics_mod.error_norm(np.ascontiguousarray(e_rad, float))
    k = np.floor((np.asarray(t, float) - change_time) / bin_s + 1e-9).astype(int)
    k0 = int(k.min())
    env = np.full(int(k.max()) - k0 + 1, -np.inf)
    if np.all(k[1:] >= k[:-1]):  # times in order (every loop's): one max per run of a bin
        starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
        env[k[starts] - k0] = np.maximum.reduceat(en, starts)
    else:
        np.maximum.at(env, k - k0, en)
    return {
        "time": float(change_time),
        "bin_s": float(bin_s),
        "first_bin": k0,
        "e_norm_max_rad": [float(f"{x:.4g}") if np.isfinite(x) else None for x in env],
    }


def sim_record(cfg: TrialConfig, result: SimResult, engine: str) -> dict[str, Any]:
    """The record of a simulated trial run on ``engine`` (``numba`` or ``reference``).

    ``engine`` is the closed loop; ``plant_engine`` the engine that integrated the true
    plant (``analytic``: our equations; ``mujoco``: MuJoCo, whose version the manifest
    records, :data:`scararepro.results.provenance.PACKAGES`).

    A trial with a payload step (``plant.payload.change``) also records
    :func:`payload_step`, the envelope of ``||e||`` around it.
    """
    m = metrics_mod.compute_for(cfg.metrics, result.t, result.e, result.u)
    body: dict[str, Any] = {
        "loop_fallbacks": result.loop_fallbacks,
        **m,
        **weight_metrics(result.w_norms),
        "engine": engine,
        # a described arm's true plant is always MuJoCo (docs/model.md 2.10)
        "plant_engine": cfg.plant.engine if cfg.robot == "sr800" else "mujoco",
    }
    change = cfg.plant.payload.change
    if change is not None:
        body["payload_step"] = payload_step(result.t, result.e, float(change.time))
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
