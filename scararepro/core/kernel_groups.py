"""The compiled loop's numbers in named, typed groups: one ``NamedTuple`` per part of a trial.

:func:`scararepro.core.kernel.run_trial` takes a trial as these groups (built from a config
by :func:`scararepro.core.engine.prepare`) instead of numbered slots: the stage that reads
``law.alpha`` or ``drive.wc`` says what it reads. Each parameter group names the config
keys whose effect it carries (:func:`reads`); the set of keys the kernel implements,
:data:`scararepro.core.engine.KNOWN_KEYS`, is their union (:func:`known_keys`), so that a
new group, or a new key read by one, is supported by declaring it here and nowhere else.

Why these types (measured by the kernel / C ratio of ``make bench``'s 50 s GRNN-SMC trial,
kernel and C alternating in one run): parameter groups are ``NamedTuple`` classes of scalars and
tuples, values that numba passes without reference counting, caches on disk (``cache=True``)
and types as one signature for every trial; arrays only where a trial has many numbers (the
reference, the centres, the noise, the fault mask). The mutable state is numpy records: a
record passes as a pointer, while every array passed to a function or taken out of a tuple
costs an atomic incref / decref at each call. A first cut with the state as namedtuples of
small arrays, passed whole to each stage, ran at 3.07x the C loop (1.99x with
``inline="always"``, which took 42 s to compile); records, tuples and the arrays hoisted
once in ``run_trial``: 1.16x. A ``jitclass`` cannot be cached on disk (its compilation would
be paid in every process) and was not tried.

Parameter groups are read-only in the kernel; their small vectors are tuples (values, like
their scalars). The mutable state of a trial is :class:`State`: three numpy records with
named fields (the plant's, the sensor's, the controller's scalars; numba passes a record as
a pointer, without the reference counting that an array taken out of a tuple costs at each
use) and the work arrays (weights, features, delay lines).
"""

from __future__ import annotations

from typing import NamedTuple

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
#: Keys whose effect reaches the kernel through the registries it checks: the plugins a
#: trial loads (what they register is checked by ``engine.check_supported``).
VIA_REGISTRIES: tuple[str, ...] = ("plugins",)


def known_keys() -> frozenset[str]:
    """Every key the groups read, with :data:`NO_EFFECT` and :data:`VIA_REGISTRIES`: what
    the kernel implements."""
    return frozenset(NO_EFFECT + VIA_REGISTRIES).union(*GROUP_KEYS.values())


# ----------------------------------------------------------------------------- parameters
class ArmRow(NamedTuple):
    """One arm's parameters (model.ArmParams), as the kernel's dynamics read them."""

    a: float
    b: float
    d: float
    c11: float
    c12: float
    c21: float
    v1: float
    v2: float
    fc1: float
    fc2: float
    coulomb_width: float


Pair = tuple[float, float]
Quad = tuple[float, float, float, float]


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
    "trajectory.options",  # a plugin reference's options: it arrives as arrays on the grid
)  # fmt: skip
class Reference(NamedTuple):
    """The reference on the sample grid (``scenario.reference_arrays``) and the start."""

    t: np.ndarray  # (K + 1) sample times [s]
    q: np.ndarray  # (K + 1, 2) q_ref [rad]
    dq: np.ndarray  # (K + 1, 2) dq_ref [rad/s]
    ddq: np.ndarray  # (K + 1, 2) ddq_ref [rad/s^2]
    q0: Pair  # initial q: q_ref(0) + trajectory.initial_error [rad]
    dq0: Pair  # initial dq [rad/s]


@reads(
    "controller.gains.alpha", "controller.gains.xi", "controller.gains.b1",
    "controller.gains.b2", "controller.law_form", "controller.loop",
    "controller.model_coriolis", "controller.nominal", "saturation.kind",
)  # fmt: skip
class Law(NamedTuple):
    """The control law (eq. 13) and how its algebraic loop with the observer is closed."""

    alpha: Pair  # alpha_i [1/s] (eq. 6)
    xi: Pair  # switching gains xi_i
    b1: float
    b2: float
    textbook: bool  # law_form textbook: the law also cancels alpha de
    solve: bool  # loop solve (else previous: delta^ with the last u)
    det_min: float  # controllers.LOOP_DET_MIN (passed at run time, not frozen in the cache)
    model: ArmRow  # the controller's nominal model


@reads(
    "controller.kind",
    choices={("controller", "grnn", "input_coupling"): ("full", "diagonal")},
)
class Observer(NamedTuple):
    """The observer (``OBS_*``): its scales and gains (its arrays are :class:`Network`)."""

    kind: int  # ControllerKind.engine_code (kernel.OBS_*)
    diagonal: bool  # GRNN input_coupling diagonal
    spread: float  # GRNN spread [grid spacings]
    in_off: Quad  # input offset: GRNN origin / MLP mid
    in_scale: Quad  # input scale: GRNN spacing / MLP half-range
    chi_off: Pair  # GRNN chi origin
    chi_scale: Pair  # GRNN chi spacing
    feature_scale: float  # MLPObserver.feature_scale
    hidden_gain: float  # MLP hidden-layer gain


class Network(NamedTuple):
    """The observer's arrays: GRNN centres, MLP initial hidden layer (empty when unused)."""

    cen: np.ndarray  # (N, 4) GRNN Psi centres (scaled)
    chi_cen: np.ndarray  # (M, 2) GRNN chi centres
    w1: np.ndarray  # (H, 4) MLP initial hidden weights
    c: np.ndarray  # (H) MLP initial hidden biases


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
    rows: tuple[ArmRow, ArmRow]  # the true plant before and after the payload change
    t_change: float  # payload change time [s] (inf: none)


@reads("plant.actuator")
class Drive(NamedTuple):
    """The drive (hardware.Drive): first-order lag and rate limit of the torque."""

    on: bool  # not ideal: the torque follows u through hardware.lag_torque
    wc: Pair  # 2 pi f_c [rad/s] (inf: no lag)
    rate: Pair  # torque rate limit [1/s] (inf: none)


@reads("plant.elasticity")
class Elastic(NamedTuple):
    """Two-mass joints (hardware.elastic_rhs)."""

    k: Pair  # joint stiffness K
    d: Pair  # joint damping D
    jm: Pair  # motor inertia J_m


@reads("plant.friction.stick")
class Stick(NamedTuple):
    """Stick-slip dry friction (hardware.stick_substep)."""

    static_scale: float  # f_s / f_c
    stribeck_velocity: float  # v_s [rad/s]
    smooth: tuple[ArmRow, ArmRow]  # Plant.rows without their dry friction (hardware._smooth)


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
    net: Network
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
def _record(*fields: str, ints: tuple[str, ...] = ()) -> np.dtype:
    return np.dtype([(f, np.float64) for f in fields] + [(f, np.int64) for f in ints], align=True)


#: The true plant's state (a numpy record: named fields, no refcounting in the kernel).
ARM_STATE = _record(
    "q0", "q1", "dq0", "dq1",  # link angles [rad], velocities [rad/s]
    "th0", "th1", "dth0", "dth1",  # motor side of two-mass joints (springs relaxed at first)
    "tau0", "tau1",  # drive torque at the start of the sample (zero at first)
)  # fmt: skip
#: The sensor side: the measurement the controller holds, the velocity estimator, counters.
SENSE_STATE = _record(
    "qm0", "qm1", "dqm0", "dqm1",  # the measurement held [rad, rad/s]
    "vq0", "vq1", "vy0", "vy1",  # the estimator's last angle received, its filtered dq
    ints=("gap", "at", "taken"),  # samples since the last angle; next delay-line slot;
)  # measurements taken (rows of Sensing.noise used)  # fmt: skip
#: The controller's scalar memory: the last unclipped u, the last command sent, counters.
CONTROL_STATE = _record("up0", "up1", "uh0", "uh1", ints=("at", "fallbacks"))


class State(NamedTuple):
    """A trial's mutable state: three records (one element each) and the work arrays,
    allocated by :func:`new_state`, (re)initialised by ``kernel.initial_state``."""

    arm: np.ndarray  # (1) ARM_STATE
    sense: np.ndarray  # (1) SENSE_STATE
    control: np.ndarray  # (1) CONTROL_STATE
    wa: np.ndarray  # (N, 2) W_MN (Psi weights)
    wb: np.ndarray  # (M, 2, 2) W_M (chi weights)
    w1: np.ndarray  # (H, 4) MLP hidden weights
    cb: np.ndarray  # (H) MLP hidden biases
    x: np.ndarray  # (4) scaled observer input
    xc: np.ndarray  # (2) scaled chi input
    psi: np.ndarray  # (N) Psi features
    chi: np.ndarray  # (M) chi features
    dh: np.ndarray  # (H) MLP backpropagated error
    sline: np.ndarray  # (Sensing.delay, 4) sensed states not yet delivered
    cline: np.ndarray  # (Command.delay, 2) commands not yet delivered
    stuck: np.ndarray  # (2) bool: stick-slip joint at rest (hardware.StickState)
    sdir: np.ndarray  # (2) the direction each slipping joint's friction opposes
    sp: np.ndarray  # (5) hardware.StickParams of the current row: fc0, fc1, fs0, fs1, vs
    dv: np.ndarray  # (8) the drive for the stick step: tau0, tau1, u0, u1, wc0, wc1, rt0, rt1


def new_state(na: int, nb: int, nh: int, sense_delay: int, command_delay: int) -> State:
    """The state arrays of a trial with ``na`` Psi / ``nb`` chi features and ``nh`` MLP
    hidden units (0 when unused) and the two delays [samples]."""
    z = np.zeros
    return State(
        z(1, ARM_STATE), z(1, SENSE_STATE), z(1, CONTROL_STATE), z((na, 2)), z((nb, 2, 2)),
        z((nh, 4)), z(nh), z(4), z(2), z(na), z(nb), z(nh), z((sense_delay, 4)),
        z((command_delay, 2)), z(2, dtype=np.bool_), z(2), z(5), z(8),
    )  # fmt: skip
