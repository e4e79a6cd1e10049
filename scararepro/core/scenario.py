"""The scenario of one simulated trial, shared by both loops (``sim`` and ``engine``).

Everything here is fixed by the config before the first sample: the true-plant
parameters (:func:`plant_params`), the sample count (:func:`n_samples`), the sample grid
and the reference on it (:func:`reference_arrays`), the communication-fault mask
(:func:`fault_mask`), and the layout of what a loop returns (:class:`SimResult`,
:data:`SERIES_COLUMNS`). ``sim.py`` (the readable reference loop) and ``engine.py`` (the
compiled loop) are peers over this module; neither imports the other. Nothing is written
to disk here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from scararepro.config import (
    MAX_SAMPLES,
    CartesianLissajous,
    JointLissajous,
    PluginTrajectory,
    TimingConfig,
    TrialConfig,
    joint_vector,
)
from scararepro.core.hardware import elastic_step_limit, elastic_stiffness_limit
from scararepro.core.model import (
    ArmParams,
    forward_kinematics,
    inertia_problem,
    nominal_params,
    with_dynamics,
    with_payload,
)
from scararepro.core.trajectories import reference, reference_range

#: Columns of :meth:`SimResult.to_pandas`, the stored series layout (schema 1).
SERIES_COLUMNS = (
    "t", "q1", "q2", "dq1", "dq2", "q1_ref", "q2_ref", "dq1_ref", "dq2_ref",
    "e1", "e2", "r1", "r2", "u1", "u2", "delta_hat1", "delta_hat2", "delta1", "delta2",
    "w_norm_a", "w_norm_b", "x", "y", "x_ref", "y_ref",
)  # fmt: skip


#: Why a loop stopped (docs/model.md 2.6), the same codes in both loops. The first four
#: are found at sample ``k`` (before the plant is advanced: ``diverged_at = t_k``), the
#: others after the plant was advanced over sample ``k`` (``diverged_at = t_{k+1}``).
OK = 0
NONFINITE_U = 1  # the command u (at t_k)
E_RANGE = 2  # the tracking error e: |e_i| > plant.e_max or not finite (at t_k)
W_RANGE = 3  # an observer weight norm > plant.w_max or not finite (at t_k)
NONFINITE_VEL = 4  # the velocity estimate (plant.velocity.estimate: difference) (at t_k)
NONFINITE_STATE = 5  # the link's q, dq
NONFINITE_MOTOR = 6  # an elastic joint's motor angle or velocity
NONFINITE_DRIVE = 7  # the drive's torque (plant.actuator)
DQ_MAX = 8  # |dq_i| > plant.dq_max
MOTOR_DQ_MAX = 9  # an elastic joint's |motor velocity| > plant.dq_max
TWIST = 10  # an elastic joint's |th_i - q_i| > plant.e_max
MUJOCO_RESET = 11  # MuJoCo met a non-finite or huge value and reset its state or zeroed u
#: The codes found at t_k (the others at t_{k+1}).
AT_SAMPLE = frozenset({NONFINITE_U, E_RANGE, W_RANGE, NONFINITE_VEL})


def divergence_reason(code: int, value: float, cfg: TrialConfig) -> str:
    """The one-line reason a trial stopped with ``code`` (``value``: the offending one)."""
    pc = cfg.plant
    reasons = {
        NONFINITE_U: "non-finite control u",
        E_RANGE: f"|e| = {value:.3g} rad > e_max = {pc.e_max:.4g}",
        W_RANGE: f"observer weight norm {value:.3g} > w_max = {pc.w_max:g}",
        NONFINITE_VEL: "non-finite velocity estimate",
        NONFINITE_STATE: "non-finite state",
        NONFINITE_MOTOR: "non-finite motor state (elastic joint)",
        NONFINITE_DRIVE: "non-finite drive torque",
        DQ_MAX: f"|dq| = {value:.3g} rad/s > dq_max = {pc.dq_max:g}",
        MOTOR_DQ_MAX: f"|motor dq| = {value:.3g} rad/s > dq_max = {pc.dq_max:g}",
        TWIST: f"|motor q - link q| = {value:.3g} rad > e_max = {pc.e_max:.4g}",
        MUJOCO_RESET: "MuJoCo met a non-finite or huge qpos, qvel, qacc or ctrl and reset "
        "its state or zeroed the command",
    }
    return reasons[code]


def outside(a: float, b: float, bound: float) -> float:
    """The larger of ``|a|, |b|`` if it is not within ``bound`` (NaN counts as outside),
    else -1.0. Plain float arithmetic, so that both loops (one compiled) share it."""
    if abs(a) <= bound and abs(b) <= bound:
        return -1.0
    if a != a:
        return a
    if b != b:
        return b
    return max(abs(a), abs(b))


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
    #: A described arm's tip point ``x, y, z`` [m] and its reference (None: the SR-800's
    #: planar forward kinematics of ``links``).
    tip: np.ndarray | None = None
    tip_ref: np.ndarray | None = None

    #: The true mismatch ``delta`` of eq. (15) at each sample (rad/s^2), beside its estimate
    #: ``delta_hat``; set by :func:`scararepro.core.loop.run` (both loops), NaN when unknown
    #: (a described arm).
    delta: np.ndarray | None = None

    def to_pandas(self) -> pd.DataFrame:
        """The series as a DataFrame with :func:`series_columns` (:data:`SERIES_COLUMNS` on
        the SR-800)."""
        if self.tip is None or self.tip_ref is None:
            xy = forward_kinematics(self.q, self.links)
            xy_ref = forward_kinematics(self.q_ref, self.links)
        else:
            xy, xy_ref = self.tip, self.tip_ref
        delta = self.delta if self.delta is not None else np.full_like(self.delta_hat, np.nan)
        cols = [
            self.t[:, None], self.q, self.dq, self.q_ref, self.dq_ref, self.e, self.r,
            self.u, self.delta_hat, delta, self.w_norms, xy, xy_ref,
        ]  # fmt: skip
        names = series_columns(self.q.shape[1], xy.shape[1])
        return pd.DataFrame(np.hstack(cols), columns=list(names))


def series_columns(n: int = 2, tip: int = 2) -> tuple[str, ...]:
    """The stored series' columns for ``n`` joints and a ``tip``-D tip point (2: ``x, y``;
    3: ``x, y, z``). ``series_columns()`` is :data:`SERIES_COLUMNS`.

    >>> series_columns() == SERIES_COLUMNS
    True
    """
    j = range(1, n + 1)
    axes = ("x", "y", "z")[:tip]
    out = ["t"]
    for stem in ("q", "dq"):
        out += [f"{stem}{i}" for i in j]
    for stem in ("q", "dq"):
        out += [f"{stem}{i}_ref" for i in j]
    for stem in ("e", "r", "u", "delta_hat", "delta"):
        out += [f"{stem}{i}" for i in j]
    out += ["w_norm_a", "w_norm_b", *axes, *(f"{a}_ref" for a in axes)]
    return tuple(out)


def plant_params(cfg: TrialConfig, mass: float) -> ArmParams:
    """True-plant parameters for a tip payload ``mass`` [kg]: eq. (4), or the arm's own
    numbers (``plant.dynamics``), then the scales, then the payload."""
    pc = cfg.plant
    consistent = pc.coriolis == "consistent"
    base = nominal_params("consistent" if consistent else "printed")
    base = with_dynamics(base, pc.dynamics, consistent)  # the arm's own numbers, if given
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


#: The schema's cap on ``timing.substeps`` (advice never asks for more).
MAX_SUBSTEPS: int = next(
    m.le for m in TimingConfig.model_fields["substeps"].metadata if getattr(m, "le", None)
)


def _down(x: float) -> str:
    """``x`` to 3 significant digits, rounded towards zero (a bound that still holds)."""
    if not (math.isfinite(x) and x > 0):
        return f"{x:.3g}"
    x *= 1.0 - 1e-9  # strictly inside the bound it states
    e = math.floor(math.log10(x)) - 2
    return f"{math.floor(x / 10.0**e) * 10.0**e:.3g}"


def _step_advice(what: str, limit: float, need: float, cfg: TrialConfig, fix: str) -> str:
    """``what`` needs an RK4 step below ``limit`` and ``need`` substeps: the substeps, or,
    above :data:`MAX_SUBSTEPS`, that the setting is out of reach at this Ts and what is."""
    ts, T = cfg.timing.Ts, cfg.timing.T
    h = ts / cfg.timing.substeps
    head = f"{what} needs an RK4 step below {limit:.3g} s, Ts/substeps is {h:.3g} s"
    if need <= MAX_SUBSTEPS:
        return f"{head}; set timing.substeps to at least {int(need)}"
    ts_fix = MAX_SUBSTEPS * limit
    shorter = f"set timing.Ts <= {_down(ts_fix)} s with timing.substeps: {MAX_SUBSTEPS}, or "
    if not T / ts_fix <= MAX_SAMPLES:  # that Ts is out of reach too
        shorter = ""
    return (
        f"{head}: out of reach at Ts = {ts:g} s (timing.substeps <= {MAX_SUBSTEPS}); {shorter}{fix}"
    )


@dataclass(frozen=True)
class RobotSetup:
    """The arm of a ``robot:`` description in one trial: the cleaned description, the
    controller's nominal model (Pinocchio), the true plant's fields before and after the
    payload change, and the joint-space trajectory with one value per joint."""

    desc: Any
    nominal: Any
    before: Any
    after: Any
    trajectory: JointLissajous | CartesianLissajous


def robot_setup(cfg: TrialConfig) -> RobotSetup | None:
    """:class:`RobotSetup` of ``cfg``, None for the SR-800. Raises ``RobotError`` or
    ``ValueError`` (one line); :func:`robot_problem` gives the same line without raising."""
    if cfg.robot == "sr800":
        return None
    from scararepro.core import robot as rb

    why = rb.missing()
    if why:
        raise rb.RobotError(why)
    desc = rb.load(cfg.robot)
    nominal = rb.PinocchioNominal(desc)
    rb.check_inertias(desc, nominal)
    n = desc.n
    pc, mis = cfg.plant, cfg.robot.plant
    try:
        if isinstance(cfg.trajectory, JointLissajous):
            trj: JointLissajous | CartesianLissajous = cfg.trajectory.vectors(n)
        else:
            c = cfg.trajectory
            assert isinstance(c, CartesianLissajous)  # a plugin's reference: SR-800 only
            if c.posture is None:
                raise ValueError(
                    f"trajectory.posture: a Cartesian path needs the IK's starting posture "
                    f"({n} joint angles)"
                )
            joint_vector(c.posture, n, "trajectory.posture")
            trj = c.model_copy(update={
                k: joint_vector(getattr(c, k), n, f"trajectory.{k}")
                for k in ("initial_error", "initial_velocity_error")
            })  # fmt: skip
        g = cfg.controller.gains
        for k in ("alpha", "xi", "b1", "b2"):
            g.vector(k, n)
        damping = np.add(desc.damping * pc.friction.viscous_scale,
                         joint_vector(mis.damping, n, "robot.plant.damping"))  # fmt: skip
        fl = np.add(desc.friction * pc.friction.coulomb_scale,
                    joint_vector(mis.frictionloss, n, "robot.plant.frictionloss"))  # fmt: skip
        arm = joint_vector(mis.armature, n, "robot.plant.armature")
    except ValueError as exc:
        raise ValueError(f"{desc.file}: {exc}") from None
    tc = None
    bw = pc.actuator.bandwidth
    if bw is not None:
        if bw[0] != bw[1]:
            raise ValueError("plant.actuator.bandwidth: one value for a robot description")
        tc = 1.0 / (2.0 * math.pi * bw[0])
    fields = dict(
        mass_scale=pc.inertia_scale, damping=tuple(damping), frictionloss=tuple(fl),
        armature=tuple(arm), actuator_tc=tc,
    )  # fmt: skip
    before = rb.PlantFields(payload=pc.payload.mass, **fields)  # type: ignore[arg-type]
    after = before
    if pc.payload.change is not None:
        after = rb.PlantFields(payload=pc.payload.change.mass, **fields)  # type: ignore[arg-type]
    return RobotSetup(desc, nominal, before, after, trj)


def robot_problem(cfg: TrialConfig) -> str | None:
    """Why the ``robot:`` arm of ``cfg`` cannot run as configured (one line naming the
    file and the element or key), or None. Part of :func:`plant_problem`: the reach of a
    Cartesian path and the joint limits are checked on the whole reference."""
    from scararepro.core.robot import RobotError

    pc = cfg.plant
    default = type(pc)()
    for key, why in (
        ("coriolis", "a description's Coriolis terms are the consistent ones; leave it out"),
        ("link_lengths", "the description gives the links; leave it out"),
        ("engine", "a robot description's true plant is always MuJoCo; leave it out"),
    ):
        if getattr(pc, key) != getattr(default, key):
            return f"plant.{key}: {why}"
    if not pc.dynamics.is_off():
        return "plant.dynamics: eq. (4)'s SR-800 numbers; a description gives its own inertias"
    if not cfg.controller.nominal.is_off():  # (model_coriolis: a description's is consistent)
        return (
            "controller.nominal: the SR-800's nominal numbers; a described arm's nominal model "
            "is Pinocchio on its description (docs/model.md 2.10); leave it out"
        )
    if not pc.elasticity.is_off():
        return (
            "plant.elasticity is not built for robot descriptions (a two-mass joint needs a "
            "motor DOF per joint in the MuJoCo model); leave it off"
        )
    if pc.friction.stick is not None:
        return (
            "plant.friction.stick: a robot's dry friction is MuJoCo's frictionloss, which "
            "sticks below its level: set robot.plant.frictionloss instead"
        )
    if pc.actuator.rate_limit is not None:
        return "plant.actuator.rate_limit has no MuJoCo actuator; leave it null"
    try:
        setup = robot_setup(cfg)
    except (RobotError, ValueError) as exc:
        return str(exc)
    assert setup is not None
    d, n = setup.desc, setup.desc.n
    if any(f > 0.0 for f in setup.before.frictionloss or ()) and pc.friction.coulomb_width > 0:
        return (
            "plant.friction.coulomb_width: a robot's dry friction is MuJoCo's frictionloss "
            "constraint, not a tanh; set coulomb_width: 0 (or coulomb_scale: 0)"
        )
    grnn = cfg.controller.grnn
    if cfg.controller.kind == "grnn" and grnn.centres == "grid":
        if len(grnn.points) != 2 * n or len(grnn.chi_points) != n:
            return (
                f"controller.grnn.points: a grid over the {2 * n} inputs of {n} joints needs "
                f"{2 * n} counts and chi_points {n} (or centres: reference)"
            )
    try:
        q = reference_arrays(cfg)[1]
    except RobotError as exc:
        return str(exc)
    q0 = q[0] + np.asarray(setup.trajectory.initial_error)
    for i, name in enumerate(d.joints):
        lo, hi = float(q[:, i].min()), float(q[:, i].max())
        lo, hi = min(lo, q0[i]), max(hi, q0[i])
        if lo < d.lower[i] or hi > d.upper[i]:
            return (
                f"{d.file}: joint {name!r}: the reference spans [{lo:.4g}, {hi:.4g}], outside "
                f"its limits [{d.lower[i]:.4g}, {d.upper[i]:.4g}] (trajectory)"
            )
    return None


def plant_problem(cfg: TrialConfig) -> str | None:
    """Why the true plant of ``cfg`` cannot be simulated as configured, in one line naming
    the key, or None. Checked before anything runs (:mod:`scararepro.results.prerun`)."""
    if cfg.robot != "sr800":
        return robot_problem(cfg)
    pc = cfg.plant
    h = cfg.timing.Ts / cfg.timing.substeps
    if not pc.dynamics.is_off():
        why = inertia_problem(plant_params(cfg, 0.0))
        if why:
            return f"plant.dynamics: {why}"
    if not cfg.controller.nominal.is_off():
        from scararepro.core.controllers import nominal_model

        why = inertia_problem(nominal_model(cfg.controller))
        if why:
            return f"controller.nominal: {why}"
    if not pc.elasticity.is_off():
        el = pc.elasticity
        masses = [pc.payload.mass] + ([pc.payload.change.mass] if pc.payload.change else [])
        limit = min(
            elastic_step_limit(plant_params(cfg, m), el.stiffness, el.motor_inertia) for m in masses
        )
        if h > limit:
            need = -(-cfg.timing.Ts // limit) if limit > 0 else math.inf
            h_min = cfg.timing.Ts / MAX_SUBSTEPS
            top = [
                elastic_stiffness_limit(plant_params(cfg, m), el.motor_inertia, h_min)
                for m in masses
            ]
            stiff = el.stiffness or (math.inf, math.inf)
            kmax = [min(t[i] for t in top) for i in (0, 1)]
            k = ", ".join(
                f"{stiff[i]:g}" if stiff[i] <= kmax[i] else _down(kmax[i]) for i in (0, 1)
            )
            return "plant.elasticity: " + _step_advice(
                "the stiffest joint mode", limit, need, cfg,
                f"set plant.elasticity.stiffness <= [{k}] N m/rad (or a larger motor_inertia)",
            )  # fmt: skip
    bw = pc.actuator.bandwidth
    if bw is not None and pc.engine == "analytic":
        # RK4 samples the drive's torque at 0, h/2, h: Simpson's rule on exp(-wc s), within
        # 0.5 % of the lag's integral while wc h <= 2, and a spurious lag of ~h/6 beyond.
        wc = 2.0 * math.pi * max(bw)
        if wc * h > 2.0:
            top_bw = 2.0 * MAX_SUBSTEPS / (2.0 * math.pi * cfg.timing.Ts)
            return "plant.actuator.bandwidth: " + _step_advice(
                f"a {max(bw):g} Hz lag", 2.0 / wc, math.ceil(wc * cfg.timing.Ts / 2.0), cfg,
                f"set plant.actuator.bandwidth <= {_down(top_bw)} Hz",
            )  # fmt: skip
    if pc.engine == "mujoco":
        why = None
        if pc.coriolis != "consistent":
            why = "plant.coriolis 'printed' is not a physical arm; use 'consistent'"
        elif pc.actuator.rate_limit is not None:
            why = "plant.actuator.rate_limit has no MuJoCo actuator; leave it null"
        elif not pc.elasticity.is_off():
            why = "plant.elasticity is not built into the MuJoCo model; leave it off"
        elif (
            pc.friction.stick is None
            and max(plant_params(cfg, 0.0).fc1, plant_params(cfg, 0.0).fc2) > 0.0
            and pc.friction.coulomb_width > 0.0
        ):
            why = (
                "plant.friction.coulomb_width: MuJoCo's dry friction is its frictionloss "
                "constraint, not a tanh; set coulomb_width: 0 (or friction.stick: "
                "{static_scale: 1}, or coulomb_scale: 0)"
            )
        elif pc.friction.stick is not None and pc.friction.stick.static_scale != 1.0:
            why = (
                "plant.friction.stick.static_scale: MuJoCo's frictionloss has no Stribeck "
                "curve; use 1"
            )
        if why:
            return f"plant.engine mujoco: {why}"
        from scararepro.core.mujoco_plant import missing

        return missing()
    return None


def mujoco_arm(cfg: TrialConfig, p: ArmParams):
    """The MuJoCo arm (:class:`scararepro.core.mujoco_plant.MujocoArm`) of ``cfg``'s true
    plant ``p``: RK4 at ``Ts / substeps``, the drive's lag as MuJoCo's filter actuators, the
    Coulomb term as the sign law (frictionloss: :func:`plant_problem` admits only
    ``coulomb_width`` 0 or ``friction.stick`` with ``static_scale`` 1). The one builder of
    both loops; :meth:`~scararepro.core.mujoco_plant.MujocoArm.model_for` gives the model
    after a payload change."""
    from scararepro.core.mujoco_plant import MujocoArm

    bw = cfg.plant.actuator.bandwidth
    tc = None if bw is None else (1 / (2 * math.pi * bw[0]), 1 / (2 * math.pi * bw[1]))
    h = cfg.timing.Ts / cfg.timing.substeps
    return MujocoArm(mujoco_params(p), cfg.plant.link_lengths, h, actuator_tc=tc)


def mujoco_params(p: ArmParams) -> ArmParams:
    """``p`` as the MuJoCo arm takes it after a payload change (the sign-law Coulomb term)."""
    return replace(p, coulomb_width=0.0)


def n_samples(cfg: TrialConfig) -> int:
    """Number of applied control samples ``K = round(T / Ts)``."""
    return int(round(cfg.timing.T / cfg.timing.Ts))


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


Trajectory = JointLissajous | CartesianLissajous | PluginTrajectory


#: Reference arrays kept per process (see :func:`reference_arrays`): at most this many,
#: each of at most CACHE_MAX_SAMPLES samples (7 float64 columns: 28 MB at the bound).
CACHE_ENTRIES = 4
CACHE_MAX_SAMPLES = 500_000
_CACHE: dict[tuple, tuple[np.ndarray, ...]] = {}


def _reference_arrays(trj: Trajectory, T: float, Ts: float) -> tuple[np.ndarray, ...]:
    k_total = int(round(T / Ts))
    t = np.arange(k_total + 1) * Ts
    q_ref, dq_ref, ddq_ref = reference(trj, t)
    lo, hi = reference_range(trj, T)
    out = tuple(
        np.ascontiguousarray(a, dtype=np.float64) for a in (t, q_ref, dq_ref, ddq_ref, lo, hi)
    )
    for a in out:
        a.flags.writeable = False
    return out


def _robot_cartesian_arrays(
    setup: RobotSetup, trj: CartesianLissajous, T: float, Ts: float
) -> tuple[np.ndarray, ...]:
    """The Cartesian "8" on a described arm: the tip point on ``x, y`` of the Lissajous and
    ``z = height`` (the posture's tip height when null), joints by :func:`robot.tip_ik`;
    ``dq, ddq`` by second-order central differences on the sample grid (error O(Ts^2));
    the observer's range over ``[0, T]``."""
    from scararepro.core import robot as rb
    from scararepro.core.trajectories import _lissajous

    k_total = int(round(T / Ts))
    t = np.arange(k_total + 1) * Ts
    posture = np.asarray(trj.posture, dtype=float)
    xy = _lissajous(t, trj)[0]
    z = trj.height
    if z is None:
        z = float(rb.tip_position(setup.desc, setup.nominal, posture)[2])
    p = np.column_stack([xy, np.full(len(t), z)])
    q = rb.tip_ik(setup.desc, setup.nominal, p, posture, t)
    dq = np.gradient(q, Ts, axis=0, edge_order=2)
    ddq = np.gradient(dq, Ts, axis=0, edge_order=2)
    x = np.hstack([q, dq])
    out = tuple(
        np.ascontiguousarray(a, dtype=np.float64)
        for a in (t, q, dq, ddq, x.min(axis=0), x.max(axis=0))
    )
    for a in out:
        a.flags.writeable = False
    return out


def reference_arrays(cfg: TrialConfig) -> tuple[np.ndarray, ...]:
    """``(t, q_ref, dq_ref, ddq_ref, lo, hi)`` of ``cfg``: the sample grid ``k Ts``, the
    reference on it (each (K + 1, 2)) and the observer's input range (each (4,)).

    They depend only on ``trajectory``, ``T`` and ``Ts``, so the last few are kept per
    process (read-only arrays; :data:`CACHE_ENTRIES`): the trials of a sweep that share a
    trajectory compute it once per worker.
    """
    trj = cfg.trajectory
    if cfg.robot != "sr800":
        setup = robot_setup(cfg)
        assert setup is not None
        trj = setup.trajectory
    key: tuple = (trj, cfg.timing.T, cfg.timing.Ts)
    if isinstance(trj, CartesianLissajous) and cfg.robot != "sr800":
        key = (*key, cfg.robot)  # the IK depends on the arm
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    if len(key) == 4:
        assert setup is not None and isinstance(trj, CartesianLissajous)
        out = _robot_cartesian_arrays(setup, trj, cfg.timing.T, cfg.timing.Ts)
    else:
        out = _reference_arrays(trj, cfg.timing.T, cfg.timing.Ts)
    if n_samples(cfg) < CACHE_MAX_SAMPLES:
        if len(_CACHE) >= CACHE_ENTRIES:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = out
    return out
