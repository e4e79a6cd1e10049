"""The discrete-time closed loop: the readable reference implementation.

At each sample ``t_k = k Ts`` (``k = 0 .. K``, ``K = round(T / Ts)``):

1. measure ``q, dq`` (with optional seeded noise and quantisation);
2. compute ``e = q - q_ref`` (eq. 5), ``de``, ``r = de + alpha e`` (eq. 6);
3. the controller returns ``u`` (held constant over the sample: zero-order hold) and
   adapts its observer;
4. the plant is integrated over ``[t_k, t_k + Ts]`` with ``substeps`` fixed RK4 steps.

The last sample ``k = K`` is measured and recorded but its ``u`` is not applied. A trial
in which any state (link, motor, drive, velocity estimate, observer weights, tracking
error) leaves the finite or plausible range (docs/model.md 2.6) stops and is returned as
diverged, with the time and the reason. Nothing is written to disk here.

The scenario (true plant, sample grid, reference, fault mask, result layout) comes from
:mod:`scararepro.core.scenario`, shared with the compiled loop :mod:`scararepro.core.engine`.
"""

from __future__ import annotations

import math

import numpy as np

from scararepro.config import TrialConfig
from scararepro.core import hardware as hw
from scararepro.core import scenario as sc
from scararepro.core.controllers import SMC, sliding_variable
from scararepro.core.model import ArmParams, forward_dynamics
from scararepro.core.scenario import (
    SimResult,
    fault_mask,
    mujoco_arm,
    mujoco_params,
    n_samples,
    plant_params,
    plant_problem,
    reference_arrays,
    robot_setup,
)


def rk4_step(
    q: np.ndarray, dq: np.ndarray, u: np.ndarray, p: ArmParams, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``(q, dq)' = (dq, M^-1 (u - N))`` with ``u`` held."""
    return _rk4(q, dq, u, u, u, p, h)


def _rk4(q, dq, t0, tm, t1, p: ArmParams, h: float) -> tuple[np.ndarray, np.ndarray]:
    """RK4 with the joint torque ``t0, tm, t1`` at the step's start, middle and end."""
    k1q, k1v = dq, forward_dynamics(q, dq, t0, p)
    k2q = dq + 0.5 * h * k1v
    k2v = forward_dynamics(q + 0.5 * h * k1q, k2q, tm, p)
    k3q = dq + 0.5 * h * k2v
    k3v = forward_dynamics(q + 0.5 * h * k2q, k3q, tm, p)
    k4q = dq + h * k3v
    k4v = forward_dynamics(q + h * k3q, k4q, t1, p)
    q_new = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
    dq_new = dq + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q_new, dq_new


def _measure(
    q: np.ndarray, dq: np.ndarray, cfg: TrialConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    nz, qz = cfg.plant.noise, cfg.plant.quantisation
    qm, dqm = q, dq
    n = len(q)
    if nz.q_std > 0.0 or nz.dq_std > 0.0:
        w = rng.standard_normal(2 * n)
        qm = qm + nz.q_std * w[:n]
        dqm = dqm + nz.dq_std * w[n:]
    if qz.q_step > 0.0:
        qm = np.round(qm / qz.q_step) * qz.q_step
    if qz.dq_step > 0.0:
        dqm = np.round(dqm / qz.dq_step) * qz.dq_step
    return qm, dqm


class _TruePlant:
    """The true plant of one trial: its state and how it is advanced over a sample.

    ``rigid`` (eq. 1 with the plant options of 2.3), ``elastic`` (2.3e), ``stick`` (2.3a)
    or ``mujoco`` (docs/mujoco.md); the drive (2.3b) shapes the torque inside the sample.
    """

    def __init__(self, cfg: TrialConfig, q: np.ndarray, dq: np.ndarray, p, robot=None):
        pc = cfg.plant
        self.cfg, self.p = cfg, p
        self.q, self.dq = q, dq
        self.drive = hw.make_drive(pc.actuator)
        el = pc.elasticity
        self.kind = "rigid"
        if robot is not None:  # a described arm: MuJoCo, the lag its filter actuators
            from scararepro.core.robot import RobotPlant

            self.kind = "robot"
            h = cfg.timing.Ts / cfg.timing.substeps
            self.robot = RobotPlant(robot.desc, h, robot.before, robot.after)
            self.after = robot.after
            self.robot.reset(q, dq)
            self.drive = hw.make_drive(None)
        elif pc.engine == "mujoco":
            self.kind = "mujoco"
            self.mj = mujoco_arm(cfg, p)
            self.mj.reset(q, dq)
            self.drive = hw.make_drive(None)  # the lag is MuJoCo's filter actuator
        elif not el.is_off():
            self.kind = "elastic"
            self.k = np.array(el.stiffness, dtype=float)
            self.d = np.array(el.damping, dtype=float)
            self.jm = np.array(el.motor_inertia, dtype=float)
            self.y = np.concatenate([q, dq, q, dq])  # the springs start relaxed
        elif pc.friction.stick is not None:
            self.kind = "stick"
            self.stick = pc.friction.stick
            self.st = hw.initial_stick_state(dq)
            self.sp = hw.stick_params(p, self.stick)

    def sensed(self) -> tuple[np.ndarray, np.ndarray]:
        """The state the encoder reads: the link, or the motor of an elastic joint."""
        if self.kind == "elastic" and self.cfg.plant.elasticity.measure == "motor":
            return self.y[4:6].copy(), self.y[6:8].copy()
        return self.q, self.dq

    def runaway(self) -> tuple[int, float]:
        """The divergence test after a sample (docs 2.6): ``(code, value)``, ``code`` 0 if
        every state of the plant is finite and within its range."""
        pc = self.cfg.plant
        q, dq = self.q, self.dq
        if self.kind == "mujoco" and self.mj.bad_values.any():
            return sc.MUJOCO_RESET, math.nan
        if self.kind == "robot" and self.robot.bad_values.any():
            return sc.MUJOCO_RESET, math.nan
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            return sc.NONFINITE_STATE, math.nan
        if self.kind == "elastic" and not np.all(np.isfinite(self.y[4:8])):
            return sc.NONFINITE_MOTOR, math.nan
        if not np.all(np.isfinite(self.drive.tau)):
            return sc.NONFINITE_DRIVE, math.nan
        v = _outside(dq, pc.dq_max)
        if v != -1.0:
            return sc.DQ_MAX, v
        if self.kind == "elastic":
            y = self.y
            v = sc.outside(y[6], y[7], pc.dq_max)
            if v != -1.0:
                return sc.MOTOR_DQ_MAX, v
            v = sc.outside(y[4] - y[0], y[5] - y[1], pc.e_max)
            if v != -1.0:
                return sc.TWIST, v
        return sc.OK, 0.0

    def advance(self, u: np.ndarray, p: ArmParams, ts: float, sub: int) -> None:
        """Integrate one sample ``ts`` with command ``u`` held (zero-order hold)."""
        h = ts / sub
        drive = self.drive
        if self.kind == "robot":
            self.q, self.dq = self.robot.step(u, sub, after=p is self.after)
        elif self.kind == "mujoco":
            if p is not self.p:
                self.mj.set_params(mujoco_params(p))
            self.q, self.dq = self.mj.step(u, sub)
        elif self.kind == "elastic":
            for i in range(sub):
                self.y = hw.rk4_elastic(self.y, drive, u, i * h, h, p, self.k, self.d, self.jm)
            self.q, self.dq = self.y[0:2].copy(), self.y[2:4].copy()
        elif self.kind == "stick":
            if p is not self.p:  # the payload change: the friction levels of the new plant
                self.sp = hw.stick_params(p, self.stick)
            for i in range(sub):
                self.q, self.dq = hw.stick_substep(
                    self.q, self.dq, drive, u, i * h, h, p, self.sp, self.st
                )
        else:  # rigid: rk4_drive is rk4_step's arithmetic when the drive is ideal
            for i in range(sub):
                self.q, self.dq = rk4_drive(self.q, self.dq, drive, u, i * h, h, p)
        self.p = p
        drive.end_sample(u, ts)


def _outside(x: np.ndarray, bound: float) -> float:
    """:func:`scenario.outside` over every joint of ``x`` (2 on the SR-800: the same call)."""
    if len(x) == 2:
        return sc.outside(x[0], x[1], bound)
    a = np.abs(np.asarray(x, dtype=float))
    if np.all(a <= bound):
        return -1.0
    if np.any(np.isnan(a)):
        return math.nan
    return float(a.max())


def _at_sample(u, e, w, vel, pc) -> tuple[int, float]:
    """The divergence test at a sample (docs 2.6): the command, the tracking error, the
    observer's weight norms and the velocity estimate; ``(code, value)``, 0 if all pass."""
    if not np.all(np.isfinite(u)):
        return sc.NONFINITE_U, math.nan
    v = _outside(e, pc.e_max)
    if v != -1.0:
        return sc.E_RANGE, v
    v = sc.outside(w[0], w[1], pc.w_max)
    if v != -1.0:
        return sc.W_RANGE, v
    if vel is not None and not (np.all(np.isfinite(vel.y)) and np.all(np.isfinite(vel.q_prev))):
        return sc.NONFINITE_VEL, math.nan
    return sc.OK, 0.0


def rk4_drive(q, dq, drive: hw.Drive, u, s0: float, h: float, p: ArmParams):
    """:func:`rk4_step` with the drive's torque at each stage's time ``s0 + c h``."""
    t0, tm, t1 = drive.torque(u, s0), drive.torque(u, s0 + 0.5 * h), drive.torque(u, s0 + h)
    return _rk4(q, dq, t0, tm, t1, p, h)


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Run one simulated trial of ``cfg`` and return its :class:`SimResult`.

    ``progress``, if given, is called as ``progress(k, K)`` every 1000 samples.
    """
    why = plant_problem(cfg)
    if why:
        raise ValueError(why)
    ts, sub = cfg.timing.Ts, cfg.timing.substeps
    k_total = n_samples(cfg)
    t, q_ref, dq_ref, ddq_ref, lo, hi = reference_arrays(cfg)
    robot = robot_setup(cfg)
    nominal = None if robot is None else robot.nominal
    trj = cfg.trajectory if robot is None else robot.trajectory
    ref = np.hstack([q_ref, dq_ref])
    ctrl = SMC(cfg.controller, cfg.saturation.kind, lo, hi, nominal=nominal, reference=ref)
    alpha = ctrl.alpha
    rng = np.random.default_rng(cfg.timing.seed)
    nj = q_ref.shape[1]

    pay = cfg.plant.payload
    if robot is None:
        p_before = plant_params(cfg, pay.mass)
        p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    else:
        p_before, p_after = robot.before, robot.after
    t_change = pay.change.time if pay.change is not None else np.inf
    u_max = cfg.plant.u_max

    n = k_total + 1
    out = {k: np.zeros((n, nj)) for k in ("q", "dq", "e", "r", "u", "dh")}
    out["w"] = np.zeros((n, 2))
    q = q_ref[0] + np.asarray(trj.initial_error)
    dq = dq_ref[0] + np.asarray(trj.initial_velocity_error)
    plant = _TruePlant(cfg, q, dq, p_before, robot)
    status, when, reason, fallbacks = "ok", None, None, 0
    last = n
    faulty = fault_mask(cfg, n)
    stale_meas = cfg.faults.target == "measurement"
    delay = cfg.plant.delay
    sensor_line = hw.DelayLine(delay.measurement, plant.sensed())
    command_line = hw.DelayLine(delay.command, np.zeros(nj))
    vel = None
    if cfg.plant.velocity.estimate == "difference":
        beta = hw.lowpass_gain(cfg.plant.velocity.cutoff, ts)
        vel = hw.VelocityEstimator(beta, ts, *plant.sensed())
    qm, dqm = q, dq
    u_sent = np.zeros(nj)
    effects = hw.make_effects(cfg.plant.effects, ts, nj)  # added effects (plugins), in order
    for k in range(n):
        q, dq = plant.q, plant.dq
        seen = sensor_line.push(plant.sensed())  # what reaches the controller at k
        for eff in effects:
            seen = eff.measure(seen[0], seen[1], float(t[k]))
        if faulty[k] and stale_meas:
            if vel is not None:  # the controller keeps the last measurement it received
                vel.missed()
        else:
            qm, dqm = _measure(seen[0], seen[1], cfg, rng)
            if vel is not None:
                dqm = vel.received(qm)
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
        code, val = _at_sample(u, e, out["w"][k], vel, cfg.plant)
        if code != sc.OK:
            status, when, last = "diverged", float(t[k]), k + 1
            reason = sc.divergence_reason(code, val, cfg)
            break
        if k == k_total:
            break
        applied = command_line.push(u)  # what the drive applies over this sample
        for eff in effects:
            applied = eff.command(applied, float(t[k]))
        plant.advance(applied, p_before if t[k] < t_change else p_after, ts, sub)
        code, val = plant.runaway()
        if code != sc.OK:
            status, when, last = "diverged", float(t[k + 1]), k + 1
            reason = sc.divergence_reason(code, val, cfg)
            break
        if progress is not None and k % 1000 == 0:
            progress(k, k_total)
    sl = slice(0, last)
    tip = tip_ref = None
    if robot is not None:
        tip, tip_ref = plant.robot.tip(out["q"][sl]), plant.robot.tip(q_ref[sl])
    return SimResult(
        t=t[sl], q=out["q"][sl], dq=out["dq"][sl], q_ref=q_ref[sl], dq_ref=dq_ref[sl],
        e=out["e"][sl], r=out["r"][sl], u=out["u"][sl], delta_hat=out["dh"][sl],
        w_norms=out["w"][sl], links=cfg.plant.link_lengths, status=status,
        diverged_at=when, reason=reason, loop_fallbacks=fallbacks, tip=tip, tip_ref=tip_ref,
    )  # fmt: skip
