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
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from scararepro.config import TrialConfig
from scararepro.controllers import SMC
from scararepro.model import (
    ArmParams,
    forward_dynamics,
    forward_kinematics,
    nominal_params,
    with_payload,
)
from scararepro.trajectories import reference, reference_range

#: Columns of :meth:`SimResult.to_pandas`, the stored series layout (schema 1).
SERIES_COLUMNS = (
    "t", "q1", "q2", "dq1", "dq2", "q1_ref", "q2_ref", "dq1_ref", "dq2_ref",
    "e1", "e2", "r1", "r2", "u1", "u2", "delta_hat1", "delta_hat2",
    "w_norm_a", "w_norm_b", "x", "y", "x_ref", "y_ref",
)  # fmt: skip


@dataclass
class SimResult:
    """Time series of one trial (rows = samples) plus its status.

    ``q``/``dq`` are the true plant states; ``e`` and ``r`` are what the controller saw.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    e: np.ndarray
    r: np.ndarray
    u: np.ndarray
    delta_hat: np.ndarray
    w_norms: np.ndarray
    links: tuple[float, float]
    status: str = "ok"
    diverged_at: float | None = None
    reason: str | None = None
    loop_fallbacks: int = 0
    extra: dict = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """The series as a DataFrame with :data:`SERIES_COLUMNS`."""
        xy = forward_kinematics(self.q, self.links)
        xy_ref = forward_kinematics(self.q_ref, self.links)
        cols = [
            self.t[:, None], self.q, self.dq, self.q_ref, self.dq_ref, self.e, self.r,
            self.u, self.delta_hat, self.w_norms, xy, xy_ref,
        ]  # fmt: skip
        return pd.DataFrame(np.hstack(cols), columns=list(SERIES_COLUMNS))


def plant_params(cfg: TrialConfig, mass: float) -> ArmParams:
    """True-plant parameters for a tip payload ``mass`` [kg]."""
    pc = cfg.plant
    consistent = pc.coriolis == "consistent"
    base = nominal_params("consistent" if consistent else "printed")
    s = pc.inertia_scale
    base = replace(base, a=base.a * s, b=base.b * s, d=base.d * s)
    if consistent:
        base = replace(base, c11=-base.b, c12=-base.b, c21=base.b)
    f = pc.friction
    base = replace(
        base,
        v1=base.v1 * f.viscous_scale,
        v2=base.v2 * f.viscous_scale,
        fc1=base.fc1 * f.coulomb_scale,
        fc2=base.fc2 * f.coulomb_scale,
        coulomb_width=f.coulomb_width,
    )
    return with_payload(base, mass, pc.link_lengths, consistent=consistent)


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


def n_samples(cfg: TrialConfig) -> int:
    """Number of applied control samples ``K = round(T / Ts)``."""
    return int(round(cfg.timing.T / cfg.timing.Ts))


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


def fault_mask(cfg: TrialConfig, n: int) -> np.ndarray:
    """Boolean (n,) array: True where sample k is hit by a communication fault.

    A fault starts with probability ``faults.rate`` at a sample with no active fault and
    covers ``hold_samples`` samples. Sample 0 is never faulty (nothing to hold yet).
    """
    f = cfg.faults
    mask = np.zeros(n, dtype=bool)
    if f.rate <= 0.0:
        return mask
    draws = np.random.default_rng(f.seed).random(n)
    k = 1
    while k < n:
        if draws[k] < f.rate:
            mask[k : k + f.hold_samples] = True
            k += f.hold_samples
        else:
            k += 1
    return mask


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Run one simulated trial of ``cfg`` and return its :class:`SimResult`.

    ``progress``, if given, is called as ``progress(k, K)`` every 1000 samples.
    """
    ts, sub = cfg.timing.Ts, cfg.timing.substeps
    k_total = n_samples(cfg)
    t = np.arange(k_total + 1) * ts
    q_ref, dq_ref, ddq_ref = reference(cfg.trajectory, t)
    lo, hi = reference_range(cfg.trajectory, cfg.timing.T)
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
        out["r"][k], out["u"][k], out["dh"][k] = de + alpha * e, u, co.delta_hat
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
