"""The discrete-time closed loop: the readable reference implementation.

At each sample ``t_k = k Ts`` (``k = 0 .. K``, ``K = round(T / Ts)``):

1. measure ``q, dq`` (with optional seeded noise and quantisation);
2. compute ``e = q - q_ref`` (eq. 5), ``de``, ``r = de + alpha e`` (eq. 6);
3. the controller returns ``u`` (held constant over the sample: zero-order hold) and
   adapts its observer;
4. the plant is integrated over ``[t_k, t_k + Ts]`` with ``substeps`` fixed RK4 steps.

The last sample ``k = K`` is measured and recorded but its ``u`` is not applied. A trial
that produces a non-finite state or ``|dq_i| > dq_max`` stops and is returned as
diverged, with the time and the reason. Nothing is written to disk here.

The scenario (true plant, sample grid, reference, fault mask, result layout) comes from
:mod:`scararepro.core.scenario`, shared with the compiled loop :mod:`scararepro.core.engine`.
"""

from __future__ import annotations

import numpy as np

from scararepro.config import TrialConfig
from scararepro.core.controllers import SMC, sliding_variable
from scararepro.core.model import ArmParams, forward_dynamics
from scararepro.core.scenario import (
    SimResult,
    fault_mask,
    n_samples,
    plant_params,
    reference_arrays,
)


def rk4_step(
    q: np.ndarray, dq: np.ndarray, u: np.ndarray, p: ArmParams, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``(q, dq)' = (dq, M^-1 (u - N))`` with ``u`` held."""
    k1q, k1v = dq, forward_dynamics(q, dq, u, p)
    k2q = dq + 0.5 * h * k1v
    k2v = forward_dynamics(q + 0.5 * h * k1q, k2q, u, p)
    k3q = dq + 0.5 * h * k2v
    k3v = forward_dynamics(q + 0.5 * h * k2q, k3q, u, p)
    k4q = dq + h * k3v
    k4v = forward_dynamics(q + h * k3q, k4q, u, p)
    q_new = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
    dq_new = dq + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q_new, dq_new


def _measure(
    q: np.ndarray, dq: np.ndarray, cfg: TrialConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    nz, qz = cfg.plant.noise, cfg.plant.quantisation
    qm, dqm = q, dq
    if nz.q_std > 0.0 or nz.dq_std > 0.0:
        w = rng.standard_normal(4)
        qm = qm + nz.q_std * w[:2]
        dqm = dqm + nz.dq_std * w[2:]
    if qz.q_step > 0.0:
        qm = np.round(qm / qz.q_step) * qz.q_step
    if qz.dq_step > 0.0:
        dqm = np.round(dqm / qz.dq_step) * qz.dq_step
    return qm, dqm


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Run one simulated trial of ``cfg`` and return its :class:`SimResult`.

    ``progress``, if given, is called as ``progress(k, K)`` every 1000 samples.
    """
    ts, sub = cfg.timing.Ts, cfg.timing.substeps
    k_total = n_samples(cfg)
    t, q_ref, dq_ref, ddq_ref, lo, hi = reference_arrays(cfg)
    ctrl = SMC(cfg.controller, cfg.saturation.kind, lo, hi)
    alpha = ctrl.alpha
    rng = np.random.default_rng(cfg.timing.seed)

    pay = cfg.plant.payload
    p_before = plant_params(cfg, pay.mass)
    p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    t_change = pay.change.time if pay.change is not None else np.inf
    u_max = cfg.plant.u_max
    dq_max = cfg.plant.dq_max

    n = k_total + 1
    out = {k: np.zeros((n, 2)) for k in ("q", "dq", "e", "r", "u", "dh", "w")}
    q = q_ref[0] + np.asarray(cfg.trajectory.initial_error)
    dq = dq_ref[0] + np.asarray(cfg.trajectory.initial_velocity_error)
    status, when, reason, fallbacks = "ok", None, None, 0
    last = n
    faulty = fault_mask(cfg, n)
    stale_meas = cfg.faults.target == "measurement"
    qm, dqm = q, dq
    u_sent = np.zeros(2)
    for k in range(n):
        if faulty[k] and stale_meas:
            pass  # the controller keeps the last measurement it received
        else:
            qm, dqm = _measure(q, dq, cfg, rng)
        e = qm - q_ref[k]
        de = dqm - dq_ref[k]
        co = ctrl.step(qm, dqm, ddq_ref[k], e, de, ts)
        u = co.u if u_max is None else np.clip(co.u, -u_max, u_max)
        if faulty[k] and not stale_meas:
            u = u_sent  # the command is lost: the drive keeps the last one it received
        u_sent = u
        fallbacks += int(co.loop_fallback)
        out["q"][k], out["dq"][k], out["e"][k] = q, dq, e
        out["r"][k], out["u"][k], out["dh"][k] = sliding_variable(e, de, alpha), u, co.delta_hat
        out["w"][k] = ctrl.observer.weight_norms()
        if not np.all(np.isfinite(u)):
            status, when, reason, last = "diverged", float(t[k]), "non-finite control u", k + 1
            break
        if k == k_total:
            break
        p = p_before if t[k] < t_change else p_after
        h = ts / sub
        for _ in range(sub):
            q, dq = rk4_step(q, dq, u, p, h)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            status, when, reason, last = "diverged", float(t[k + 1]), "non-finite state", k + 1
            break
        if np.max(np.abs(dq)) > dq_max:
            status, when, last = "diverged", float(t[k + 1]), k + 1
            reason = f"|dq| = {np.max(np.abs(dq)):.3g} rad/s > dq_max = {dq_max:g}"
            break
        if progress is not None and k % 1000 == 0:
            progress(k, k_total)
    sl = slice(0, last)
    return SimResult(
        t=t[sl], q=out["q"][sl], dq=out["dq"][sl], q_ref=q_ref[sl], dq_ref=dq_ref[sl],
        e=out["e"][sl], r=out["r"][sl], u=out["u"][sl], delta_hat=out["dh"][sl],
        w_norms=out["w"][sl], links=cfg.plant.link_lengths, status=status,
        diverged_at=when, reason=reason, loop_fallbacks=fallbacks,
    )  # fmt: skip
