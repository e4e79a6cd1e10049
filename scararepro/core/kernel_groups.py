"""The compiled loop's numbers in named, typed groups: one ``NamedTuple`` per part of a trial.

:func:`scararepro.core.kernel.run_trial` takes a trial as these groups (built from a config
by :func:`scararepro.core.engine.prepare`) instead of numbered slots: the stage that reads
``law.alpha`` or ``drive.wc`` says what it reads. Each parameter group names the config
keys whose effect it carries (:func:`reads`); the set of keys the kernel implements,
:data:`scararepro.core.engine.KNOWN_KEYS`, is their union (:func:`known_keys`), so that a
new group, or a new key read by one, is supported by declaring it here and nowhere else.

Why ``NamedTuple`` (measured, ``make bench``; see docs/extending.md): numba passes a
namedtuple of scalars and arrays by value, keeps its scalars in registers and its type is a
plain tuple type, so the kernel stays cached on disk (``cache=True``) and one compiled
signature serves every trial. A ``jitclass`` cannot be cached on disk (5-8 s of compilation
in every process); numpy structured records can, but a scalar read from a record is a load
from memory at every use.

Parameter groups are read-only in the kernel. The mutable state of a trial (the plant's,
the sensor's, the weights) is in the state groups at the end, made of small arrays that the
stages update in place; :func:`scararepro.core.kernel.run_trial` allocates them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

#: Config keys each group reads, by group class (filled by :func:`reads`).
GROUP_KEYS: dict[type, tuple[str, ...]] = {}
#: The values of the schema's ``Literal`` options that a group implements, by key path.
GROUP_CHOICES: dict[tuple[str, ...], tuple[str, ...]] = {}


def reads(*keys: str, choices: dict[tuple[str, ...], tuple[str, ...]] | None = None):
    """Class decorator: the config keys (a key path, or a subtree's root) whose effect the
    group carries, and the ``Literal`` values of its options the kernel implements."""

    def mark(cls: type) -> type:
        GROUP_KEYS[cls] = tuple(keys)
        GROUP_CHOICES.update(choices or {})
        return cls

    return mark


#: Keys that change nothing the loop computes: labels and what is computed afterwards.
NO_EFFECT: tuple[str, ...] = ("name", "notes", "source", "metrics")


def known_keys() -> frozenset[str]:
    """Every key the groups read, with :data:`NO_EFFECT`: what the kernel implements."""
    return frozenset(NO_EFFECT).union(*GROUP_KEYS.values())


# ----------------------------------------------------------------------------- parameters
@reads("timing.T", "timing.Ts", "timing.substeps")
class Timing(NamedTuple):
    """The sample grid and the plant's integration step."""

    ts: float  # sample time Ts [s]
    h: float  # RK4 step Ts / substeps [s]
    k: int  # K = round(T / Ts): samples k = 0 .. K
    sub: int  # RK4 substeps per sample


@reads(
    "trajectory.amplitude", "trajectory.centre", "trajectory.elbow", "trajectory.initial_error",
    "trajectory.initial_velocity_error", "trajectory.link_lengths", "trajectory.omega",
    "trajectory.phase", "trajectory.smooth_start", "trajectory.space",
)  # fmt: skip
class Reference(NamedTuple):
    """The reference on the sample grid (``scenario.reference_arrays``) and the start."""

    t: np.ndarray  # (K + 1) sample times [s]
    q: np.ndarray  # (K + 1, 2) q_ref [rad]
    dq: np.ndarray  # (K + 1, 2) dq_ref [rad/s]
    ddq: np.ndarray  # (K + 1, 2) ddq_ref [rad/s^2]
    q0: np.ndarray  # (2) initial q: q_ref(0) + trajectory.initial_error [rad]
    dq0: np.ndarray  # (2) initial dq [rad/s]


@reads(
    "controller.gains.alpha", "controller.gains.xi", "controller.gains.b1",
    "controller.gains.b2", "controller.law_form", "controller.loop",
    "controller.model_coriolis", "controller.nominal", "saturation.kind",
)  # fmt: skip
class Law(NamedTuple):
    """The control law (eq. 13) and how its algebraic loop with the observer is closed."""

    alpha: np.ndarray  # (2) alpha_i [1/s] (eq. 6)
    xi: np.ndarray  # (2) switching gains xi_i
    b1: float
    b2: float
    textbook: bool  # law_form textbook: the law also cancels alpha de
    solve: bool  # loop solve (else previous: delta^ with the last u)
    det_min: float  # controllers.LOOP_DET_MIN (passed at run time, not frozen in the cache)
    model: np.ndarray  # (11) the controller's nominal model, ARM_FIELDS order


@reads(
    "controller.kind",
    choices={("controller", "grnn", "input_coupling"): ("full", "diagonal")},
)
class Observer(NamedTuple):
    """The observer's structure (``OBS_*``): GRNN centres or MLP initial weights, scales."""

    kind: int  # ControllerKind.engine_code (kernel.OBS_*)
    diagonal: bool  # GRNN input_coupling diagonal
    spread: float  # GRNN spread [grid spacings]
    in_off: np.ndarray  # (4) input offset: GRNN origin / MLP mid
    in_scale: np.ndarray  # (4) input scale: GRNN spacing / MLP half-range
    chi_off: np.ndarray  # (2) GRNN chi origin
    chi_scale: np.ndarray  # (2) GRNN chi spacing
    cen: np.ndarray  # (N, 4) GRNN Psi centres (scaled)
    chi_cen: np.ndarray  # (M, 2) GRNN chi centres
    w1: np.ndarray  # (H, 4) MLP initial hidden weights
    c: np.ndarray  # (H) MLP initial hidden biases
    feature_scale: float  # MLPObserver.feature_scale
    hidden_gain: float  # MLP hidden-layer gain


@reads(
    "controller.gains.b3", "controller.gains.b4", "controller.adaptation_signal",
    "controller.robust",
    choices={("controller", "adaptation_signal"): ("saturation", "sin_atan", "linear")},
)  # fmt: skip
class Adaptation(NamedTuple):
    """The weight laws (eqs. 29-30, forward Euler) and their robust modification."""

    g3: float  # Ts * b3
    g4: float  # Ts * b4
    gh: float  # Ts * MLP hidden_gain
    robust: int  # RobustLaw.engine_code (kernel.R_*)
    sigma: float  # sigma-modification leakage [1/s]
    nu: float  # e-modification gain
    d0: float  # dead zone on max |r_i| [rad/s]
    bound: float  # projection bound on ||W||_F (inf: none)


@reads(
    "plant.delay", "plant.noise.q_std", "plant.noise.dq_std", "plant.quantisation.q_step",
    "plant.quantisation.dq_step", "plant.velocity", "timing.seed",
)  # fmt: skip
class Sensing(NamedTuple):
    """What reaches the controller: delay, encoder side, noise, quantisation, velocity."""

    delay: int  # plant.delay.measurement [samples]
    at_motor: bool  # an elastic joint's encoder reads the motor
    noisy: bool  # noise on (``noise`` has a row per measurement taken)
    noise: np.ndarray  # (K + 1, 4) standard normal draws, default_rng(timing.seed)
    q_std: float  # [rad]
    dq_std: float  # [rad/s]
    q_step: float  # quantisation [rad] (0: none)
    dq_step: float  # quantisation [rad/s] (0: none)
    difference: bool  # velocity.estimate difference: dq from the received angles
    beta: float  # its low-pass gain hardware.lowpass_gain (1: unfiltered)


@reads(
    "faults.rate", "faults.hold_samples", "faults.target", "faults.seed",
    choices={("faults", "target"): ("measurement", "command")},
)  # fmt: skip
class Faults(NamedTuple):
    """Communication faults: ``scenario.fault_mask`` and what a fault holds."""

    mask: np.ndarray  # (K + 1) int8, or empty when no sample is faulty
    stale: bool  # a fault holds the measurement (else the command)


@reads("plant.u_max", "plant.delay")
class Command(NamedTuple):
    """What happens to the command on its way to the drive."""

    clip: bool  # u_max set
    u_max: float
    delay: int  # plant.delay.command [samples]


@reads(
    "plant.dynamics", "plant.coriolis", "plant.friction.coulomb_scale",
    "plant.friction.coulomb_width", "plant.friction.viscous_scale", "plant.inertia_scale",
    "plant.link_lengths", "plant.payload.mass", "plant.payload.change", "plant.engine",
)  # fmt: skip
class Plant(NamedTuple):
    """The true plant: which one (``PLANT_*``) and its parameters before / after the change."""

    kind: int  # kernel.PLANT_RIGID, PLANT_ELASTIC, PLANT_STICK or PLANT_MUJOCO
    rows: np.ndarray  # (2, 11) ArmParams before and after the payload change (ARM_FIELDS)
    t_change: float  # payload change time [s] (inf: none)


@reads("plant.actuator")
class Drive(NamedTuple):
    """The drive (hardware.Drive): first-order lag and rate limit of the torque."""

    on: bool  # not ideal: the torque follows u through hardware.lag_torque
    wc: np.ndarray  # (2) 2 pi f_c [rad/s] (inf: no lag)
    rate: np.ndarray  # (2) torque rate limit [1/s] (inf: none)


@reads("plant.elasticity")
class Elastic(NamedTuple):
    """Two-mass joints (hardware.elastic_rhs)."""

    k: np.ndarray  # (2) joint stiffness K
    d: np.ndarray  # (2) joint damping D
    jm: np.ndarray  # (2) motor inertia J_m


@reads("plant.friction.stick")
class Stick(NamedTuple):
    """Stick-slip dry friction (hardware.stick_substep)."""

    static_scale: float  # f_s / f_c
    stribeck_velocity: float  # v_s [rad/s]
    smooth: np.ndarray  # (2, 11) the plant rows without their dry friction (hardware._smooth)


@reads("plant.dq_max", "plant.e_max", "plant.w_max")
class Limits(NamedTuple):
    """The divergence bounds (docs/model.md 2.6)."""

    dq_max: float  # on |dq_i| [rad/s]
    e_max: float  # on |e_i| and an elastic joint's twist [rad]
    w_max: float  # on each observer weight norm


@reads("plant.engine")
class Mujoco(NamedTuple):
    """MuJoCo's data as numpy views, and the addresses ``mj_step`` is called with."""

    addr: np.ndarray  # (3) int64: model before, model after the payload change, data
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    bad: np.ndarray  # MujocoArm.bad_values (int32, strided)


class Trial(NamedTuple):
    """Every parameter group of one trial, in the order the stages use them."""

    timing: Timing
    ref: Reference
    law: Law
    obs: Observer
    adapt: Adaptation
    sense: Sensing
    faults: Faults
    cmd: Command
    plant: Plant
    drive: Drive
    elastic: Elastic
    stick: Stick
    limits: Limits
    mujoco: Mujoco


# ----------------------------------------------------------------------------- state
class ArmState(NamedTuple):
    """The true plant's state, updated in place by the plant stages."""

    q: np.ndarray  # (2) link angles [rad]
    dq: np.ndarray  # (2) [rad/s]
    th: np.ndarray  # (2) motor angles of two-mass joints (springs relaxed at first)
    dth: np.ndarray  # (2)
    tau: np.ndarray  # (2) drive torque at the start of the sample (zero at first)
    stuck: np.ndarray  # (2) bool: stick-slip joint at rest (hardware.StickState)
    sdir: np.ndarray  # (2) the direction each slipping joint's friction opposes
    sp: np.ndarray  # (5) hardware.StickParams of the current row: fc0, fc1, fs0, fs1, vs
    dv: np.ndarray  # (8) the drive for the stick step: tau0, tau1, u0, u1, wc0, wc1, rt0, rt1


class SenseState(NamedTuple):
    """The sensor side: delay line, the measurement held, the velocity estimator."""

    line: np.ndarray  # (delay, 4) sensed states not yet delivered (the initial one first)
    at: np.ndarray  # (1) int64: next slot of ``line``
    qm: np.ndarray  # (2) the angles the controller holds [rad]
    dqm: np.ndarray  # (2) the velocities it holds [rad/s]
    taken: np.ndarray  # (1) int64: measurements taken (rows of ``Sensing.noise`` used)
    vq: np.ndarray  # (2) the last angle received by the velocity estimator
    vy: np.ndarray  # (2) its filtered estimate
    gap: np.ndarray  # (1) int64: samples since the last angle received


class ControlState(NamedTuple):
    """The controller's memory: weights, features of this sample, commands, loop counts."""

    wa: np.ndarray  # (N, 2) W_MN (Psi weights)
    wb: np.ndarray  # (M, 2, 2) W_M (chi weights)
    w1: np.ndarray  # (H, 4) MLP hidden weights
    cb: np.ndarray  # (H) MLP hidden biases
    x: np.ndarray  # (4) scaled observer input
    xc: np.ndarray  # (2) scaled chi input
    psi: np.ndarray  # (N) Psi features
    chi: np.ndarray  # (M) chi features
    dh: np.ndarray  # (H) MLP backpropagated error
    u_prev: np.ndarray  # (2) last unclipped u (loop previous, fallback)
    u_held: np.ndarray  # (2) last command sent (a lost command keeps it)
    line: np.ndarray  # (delay, 2) commands not yet delivered (zeros first)
    at: np.ndarray  # (1) int64: next slot of ``line``
    fallbacks: np.ndarray  # (1) int64: samples where the loop fell back to the previous u


def empty(shape: Any, dtype: Any = np.float64) -> np.ndarray:
    """A zero array (the groups' fields that a trial does not use are empty of this)."""
    return np.zeros(shape, dtype=dtype)
