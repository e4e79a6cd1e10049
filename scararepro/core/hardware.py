"""What a real arm has and the ideal plant lacks (issue 14; docs/model.md 2.3a-2.3e).

Each effect is a ``plant.*`` option of the config, off by default:

* the drive (``plant.actuator``): a first-order lag and a rate limit between the command and
  the joint torque, solved exactly over the held sample (:func:`lag_torque`);
* transport delay (``plant.delay``): whole samples on the command and on the measurement
  (:class:`DelayLine`);
* the velocity the controller sees (``plant.velocity``): the sensor's, or the filtered
  backward difference of the received angle (:class:`VelocityEstimator`);
* joint elasticity (``plant.elasticity``): a two-mass model per axis (:func:`elastic_rhs`);
* dry friction that sticks (``plant.friction.stick``): Stribeck slip friction and stiction,
  with the velocity zero crossings located inside the RK4 step (:func:`stick_substep`).

Pure numpy/math: no I/O. The scalar functions here (:func:`lag_torque`,
:func:`stribeck`) are the one definition: the compiled engine (:mod:`scararepro.core.engine`)
compiles these same functions with numba. What works on arrays and state (:func:`elastic_rhs`,
:func:`stick_substep` and its helpers) the engine re-expresses as scalar code, step by step in
this order; ``tests/test_engine.py`` holds the two equal.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from scararepro.core.model import ArmParams, bias, mass_matrix

# ----------------------------------------------------------------------------- the drive


def lag_torque(tau0: float, u: float, s: float, wc: float, rate: float) -> float:
    """Torque ``s`` seconds into a sample of held command ``u``, from ``tau0``.

    Solves ``tau' = clip(wc (u - tau), -rate, rate)`` exactly: a ramp at ``rate`` while the
    lag would ask for more, then the exponential ``u - (u - tau) exp(-wc s)``. ``wc = inf``
    is no lag (a pure rate limit: ramp, then ``u``), ``rate = inf`` no rate limit.
    """
    e0 = u - tau0
    sg = 1.0 if e0 >= 0.0 else -1.0
    ae = abs(e0)
    if math.isinf(wc):
        if math.isinf(rate):
            return u
        return u if rate * s >= ae else tau0 + sg * rate * s
    knee = rate / wc  # |u - tau| below which the lag, not the rate limit, sets tau'
    if ae <= knee:
        return u - e0 * math.exp(-wc * s)
    s1 = (ae - knee) / rate
    if s <= s1:
        return tau0 + sg * rate * s
    return u - sg * knee * math.exp(-wc * (s - s1))


@dataclass
class Drive:
    """The torque path of both joints: ``wc = 2 pi f_c`` [rad/s] and ``rate`` per joint
    (``inf`` = that part absent). ``tau`` is the torque at the start of the sample."""

    wc: tuple[float, float]
    rate: tuple[float, float]
    tau: np.ndarray
    #: Neither a lag nor a rate limit: the torque is the command (fixed at construction).
    ideal: bool = field(init=False)

    def __post_init__(self) -> None:
        pairs = zip(self.wc, self.rate, strict=True)
        self.ideal = all(math.isinf(w) and math.isinf(r) for w, r in pairs)

    def torque(self, u: np.ndarray, s: float) -> np.ndarray:
        """The joint torque ``s`` seconds into the sample with held command ``u``."""
        if self.ideal:
            return u
        return np.array(
            [lag_torque(self.tau[i], u[i], s, self.wc[i], self.rate[i]) for i in (0, 1)]
        )

    def end_sample(self, u: np.ndarray, ts: float) -> None:
        self.tau = self.torque(u, ts)


def make_drive(actuator) -> Drive:
    """The :class:`Drive` of a ``plant.actuator`` section (``None``: the ideal drive)."""
    inf = math.inf
    bw = actuator.bandwidth if actuator is not None else None
    rl = actuator.rate_limit if actuator is not None else None
    wc = (2 * math.pi * bw[0], 2 * math.pi * bw[1]) if bw is not None else (inf, inf)
    rate = tuple(rl) if rl is not None else (inf, inf)
    return Drive(wc=wc, rate=rate, tau=np.zeros(2))  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- delays


class DelayLine:
    """A FIFO of ``n`` samples: :meth:`push` returns what was pushed ``n`` pushes ago (the
    ``fill`` value until then; ``n = 0`` returns its argument)."""

    def __init__(self, n: int, fill):
        self.n = n
        self._buf = [fill] * n
        self._i = 0

    def push(self, x):
        if self.n == 0:
            return x
        out = self._buf[self._i]
        self._buf[self._i] = x
        self._i = (self._i + 1) % self.n
        return out


# ----------------------------------------------------------------------------- sensing


def lowpass_gain(cutoff_hz: float | None, ts: float) -> float:
    """``beta`` of ``y += beta (x - y)``: the exact discretisation of a first-order
    low-pass of ``cutoff_hz`` for an input held over ``ts`` (1 = no filter)."""
    if cutoff_hz is None:
        return 1.0
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * ts)


class VelocityEstimator:
    """``dq`` as the controller computes it from the angles it receives: the backward
    difference over the time since the previous received angle, low-passed (docs 2.3d).

    It starts as if it had been running on the initial motion: previous angle
    ``q0 - ts dq0``, output ``dq0``.
    """

    def __init__(self, beta: float, ts: float, q0: np.ndarray, dq0: np.ndarray):
        self.beta, self.ts = beta, ts
        self.q_prev = np.asarray(q0, dtype=float) - ts * np.asarray(dq0, dtype=float)
        self.y = np.asarray(dq0, dtype=float).copy()
        self.gap = 1

    def received(self, qm: np.ndarray) -> np.ndarray:
        x = (qm - self.q_prev) / (self.gap * self.ts)
        self.y = self.y + self.beta * (x - self.y)
        self.q_prev = qm
        self.gap = 1
        return self.y

    def missed(self) -> None:
        """A sample without a received angle (a communication fault)."""
        self.gap += 1


# ----------------------------------------------------------------------------- elasticity


def elastic_rhs(
    y: np.ndarray, tau: np.ndarray, p: ArmParams, k: np.ndarray, d: np.ndarray, jm: np.ndarray
) -> np.ndarray:
    """Derivative of ``y = [q, dq, th, dth]`` (8,) of the two-mass arm (docs 2.3e).

    Link: ``M(q) q'' + N(q, q') = K (th - q) + D (th' - q')``; motor:
    ``J_m th'' = tau - K (th - q) - D (th' - q')``.
    """
    q, dq, th, dth = y[0:2], y[2:4], y[4:6], y[6:8]
    ts = k * (th - q) + d * (dth - dq)
    ddq = np.linalg.solve(mass_matrix(q, p), ts - bias(q, dq, p))
    ddth = (tau - ts) / jm
    return np.concatenate([dq, ddq, dth, ddth])


def rk4_elastic(y, drive: Drive, u, s0: float, h: float, p, k, d, jm) -> np.ndarray:
    """One RK4 step of :func:`elastic_rhs`, the torque from ``drive`` at ``s0 + c h``."""
    t0, tm, t1 = drive.torque(u, s0), drive.torque(u, s0 + 0.5 * h), drive.torque(u, s0 + h)
    k1 = elastic_rhs(y, t0, p, k, d, jm)
    k2 = elastic_rhs(y + 0.5 * h * k1, tm, p, k, d, jm)
    k3 = elastic_rhs(y + 0.5 * h * k2, tm, p, k, d, jm)
    k4 = elastic_rhs(y + h * k3, t1, p, k, d, jm)
    return y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def elastic_step_limit(p: ArmParams, k, jm) -> float:
    """The largest RK4 step that resolves the stiffest joint mode: ``h < 0.5 / omega``
    with ``omega^2 = K (1/J_m + 1/M_ii)`` at the smallest link inertia (``M_11 = d``)."""
    m_link = (p.a - 2.0 * abs(p.b), p.d)
    om = max(math.sqrt(k[i] * (1.0 / jm[i] + 1.0 / max(m_link[i], 1e-12))) for i in (0, 1))
    return 0.5 / om


def elastic_stiffness_limit(p: ArmParams, jm, h: float) -> tuple[float, float]:
    """The largest stiffness per joint whose mode an RK4 step ``h`` resolves: the inverse
    of :func:`elastic_step_limit`, ``K_i < (0.5 / h)^2 / (1/J_m,i + 1/M_ii)``."""
    m_link = (p.a - 2.0 * abs(p.b), p.d)
    w2 = (0.5 / h) ** 2
    k0, k1 = (w2 / (1.0 / jm[i] + 1.0 / max(m_link[i], 1e-12)) for i in (0, 1))
    return k0, k1


# ----------------------------------------------------------------------------- stick-slip


def stribeck(v: float, fc: float, fs: float, vs: float) -> float:
    """Magnitude of the slipping dry friction at speed ``v``:
    ``f_c + (f_s - f_c) exp(-(v / v_s)^2)`` (``f_s`` at rest, ``f_c`` fast)."""
    x = v / vs
    return fc + (fs - fc) * math.exp(-x * x)


@dataclass(frozen=True)
class StickParams:
    """Dry-friction levels per joint: ``fc`` (Coulomb), ``fs`` (static), ``vs`` (Stribeck)."""

    fc: tuple[float, float]
    fs: tuple[float, float]
    vs: float


def stick_params(p: ArmParams, stick) -> StickParams:
    """The :class:`StickParams` of ``plant.friction.stick`` on the true plant ``p``."""
    fc = (p.fc1, p.fc2)
    return StickParams(
        fc=fc,
        fs=(fc[0] * stick.static_scale, fc[1] * stick.static_scale),
        vs=stick.stribeck_velocity,
    )


@dataclass
class StickState:
    """Which joints stick, and the direction each slipping joint's friction opposes."""

    stuck: list[bool]
    direction: list[float]


def initial_stick_state(dq: np.ndarray) -> StickState:
    return StickState(
        stuck=[bool(dq[i] == 0.0) for i in (0, 1)],
        direction=[float(np.sign(dq[i])) for i in (0, 1)],
    )


def _smooth(p: ArmParams) -> ArmParams:
    """``p`` without its dry friction: ``bias`` is then Coriolis plus viscous only."""
    return replace(p, fc1=0.0, fc2=0.0)


def _accel_and_hold(q, dq, tau, p0: ArmParams, sp: StickParams, st: StickState):
    """Accelerations of the constrained arm and, for each stuck joint, the friction
    torque that holds it (nan for a slipping joint)."""
    m = mass_matrix(q, p0)
    n = bias(q, dq, p0)
    f = np.zeros(2)
    for i in (0, 1):
        if not st.stuck[i]:
            f[i] = st.direction[i] * stribeck(abs(dq[i]), sp.fc[i], sp.fs[i], sp.vs)
    rhs = tau - n - f
    hold = np.full(2, np.nan)
    if st.stuck[0] and st.stuck[1]:
        return np.zeros(2), rhs.copy()
    if st.stuck[0] or st.stuck[1]:
        i = 0 if st.stuck[0] else 1
        j = 1 - i
        ddq = np.zeros(2)
        ddq[j] = rhs[j] / m[j, j]
        hold[i] = rhs[i] - m[i, j] * ddq[j]
        return ddq, hold
    return np.linalg.solve(m, rhs), hold


def _rk4_stick(q, dq, drive, u, s0, h, p0, sp, st):
    def acc(qq, vv, s):
        return _accel_and_hold(qq, vv, drive.torque(u, s), p0, sp, st)[0]

    k1v = acc(q, dq, s0)
    k2q = dq + 0.5 * h * k1v
    k2v = acc(q + 0.5 * h * dq, k2q, s0 + 0.5 * h)
    k3q = dq + 0.5 * h * k2v
    k3v = acc(q + 0.5 * h * k2q, k3q, s0 + 0.5 * h)
    k4q = dq + h * k3v
    k4v = acc(q + h * k3q, k4q, s0 + h)
    qn = q + h / 6.0 * (dq + 2 * k2q + 2 * k3q + k4q)
    vn = dq + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    for i in (0, 1):
        if st.stuck[i]:
            qn[i], vn[i] = q[i], 0.0
    return qn, vn


def _update_stiction(q, dq, tau, p0, sp, st) -> None:
    """Release a stuck joint whose holding torque exceeds ``f_s`` (it slips towards the
    net torque); a holding torque of exactly ``f_s`` holds (docs/model.md 2.3a)."""
    for _ in range(2):  # releasing one joint changes the other's holding torque
        _, hold = _accel_and_hold(q, dq, tau, p0, sp, st)
        changed = False
        for i in (0, 1):
            if st.stuck[i] and abs(hold[i]) > sp.fs[i]:
                st.stuck[i] = False
                st.direction[i] = 1.0 if hold[i] > 0.0 else -1.0
                changed = True
        if not changed:
            return


def stick_substep(q, dq, drive: Drive, u, s0: float, h: float, p: ArmParams, sp, st):
    """One step ``h`` of the stick-slip arm from ``s0`` into the sample (docs 2.3a).

    A slipping joint whose velocity changes sign inside the step is an event: the step is
    repeated up to the crossing (located by the secant of the velocity), the velocity set
    to exactly 0, the joint stuck if the holding torque is within ``f_s`` (else it slips
    back), and the rest of the step integrated in the new mode. Returns ``(q, dq)``;
    ``st`` is updated in place.
    """
    p0 = _smooth(p)
    left, s = h, s0
    for _ in range(8):  # at most a few events per step; then accept the step as it is
        _update_stiction(q, dq, drive.torque(u, s), p0, sp, st)
        qn, vn = _rk4_stick(q, dq, drive, u, s, left, p0, sp, st)
        cross = [i for i in (0, 1) if not st.stuck[i] and vn[i] * st.direction[i] < 0.0]
        if not cross:
            return qn, vn
        # the earliest crossing, by the secant of each crossing joint's velocity
        frac = {i: dq[i] / (dq[i] - vn[i]) for i in cross}
        i = min(frac, key=lambda j: frac[j])
        hc = left * min(max(frac[i], 0.0), 1.0)
        if hc > 0.0:
            q, dq = _rk4_stick(q, dq, drive, u, s, hc, p0, sp, st)
        dq = dq.copy()
        dq[i] = 0.0
        st.stuck[i] = True  # at rest: _update_stiction releases it if it cannot hold
        left -= hc  # the rest of the step (0 only by rounding: then a step of length 0)
        s += hc
    return qn, vn


# ----------------------------------------------------------------------------- registry
class Effect(Protocol):
    """One trial's instance of a registered hardware effect (:data:`EFFECTS`).

    Both methods are called once per sample ``t`` [s] by the reference loop
    (``sim.simulate``), in the order the ``plant.effects`` list gives: ``measure`` on the
    angles and velocities the encoder reads (after ``plant.delay``'s measurement delay,
    before noise and quantisation), ``command`` on the command the drive applies (after
    the command delay). Each returns new arrays of the same shapes and never changes its
    arguments; an effect that acts on one side returns the other unchanged.
    """

    def measure(self, q: np.ndarray, dq: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """What the controller receives of the sensed ``q`` [rad], ``dq`` [rad/s]."""
        ...

    def command(self, u: np.ndarray, t: float) -> np.ndarray:
        """The torque the drive applies over the sample for the command ``u``."""
        ...


#: ``factory(options, ts, n) -> Effect``: ``options`` the entry's defaults updated with the
#: config's (``{name: value}``), ``ts`` the sample time [s], ``n`` the number of joints.
EffectFactory = Callable[[Mapping[str, Any], float, int], Effect]


@dataclass(frozen=True)
class HardwareEffect:
    """A hardware effect added to the true plant by an entry of ``plant.effects``.

    Attributes
    ----------
    name : its ``plant.effects[i].kind``.
    factory : builds the trial's :class:`Effect` (:data:`EffectFactory`).
    options : the options it takes and their defaults (``plant.effects[i].options`` may
        set these keys only; the config validates them).
    description : one line.

    The built-in effects (``plant.actuator``, ``plant.delay``, ...) are config sections
    the compiled engine implements; an entry here runs on the reference loop only
    (``engine.check_supported`` declines it).
    """

    name: str
    factory: EffectFactory
    options: Mapping[str, Any]
    description: str = ""


#: ``{kind: HardwareEffect}``; add one with :func:`register_effect` (docs/extending.md).
EFFECTS: dict[str, HardwareEffect] = {}


def register_effect(
    name: str,
    factory: EffectFactory,
    options: Mapping[str, Any] | None = None,
    description: str = "",
) -> HardwareEffect:
    """Add a hardware effect (see :class:`HardwareEffect`); refuses to overwrite one."""
    if name in EFFECTS:
        raise ValueError(f"hardware effect {name!r} is already registered")
    entry = HardwareEffect(name, factory, dict(options or {}), description)
    EFFECTS[name] = entry
    return entry


def make_effects(effects, ts: float, n: int) -> list[Effect]:
    """The :class:`Effect` of each ``plant.effects`` entry, in order (kinds validated)."""
    out = []
    for e in effects:
        entry = EFFECTS[e.kind]
        out.append(entry.factory({**entry.options, **dict(e.options)}, ts, n))
    return out
