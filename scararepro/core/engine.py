"""Fast closed loop: the equations of :func:`scararepro.core.sim.simulate`, compiled with numba.

This module is a second implementation of the reference loop (``sim.simulate`` with
``controllers.SMC`` and its ``NoObserver`` / ``GRNNObserver`` / ``MLPObserver``), written
as scalar code in one ``@njit(cache=True)`` kernel, :func:`_run`. ``sim.py`` and this
module are peers over :mod:`scararepro.core.scenario` (true plant, sample grid and reference,
fault mask, result layout). Everything that is not the per-sample recursion is done in
Python with the reference's own code and passed in as arrays:

* the reference trajectory on the sample grid (``scenario.reference_arrays``, kept per
  process for trials that share a trajectory);
* the observer's structure (GRNN centres, origins, scales; MLP initial weights and
  feature scale) read from an ``SMC`` built exactly as the reference builds it;
* the measurement noise, drawn with ``numpy.random.default_rng(seed)`` as a
  ``(K + 1, 4)`` array: the reference draws one ``standard_normal(4)`` per measurement
  taken, the same stream; the kernel consumes one row per measurement taken;
* the communication-fault mask, ``scenario.fault_mask``;
* the two saturations, as compiled first-class functions: each registry entry of
  :mod:`scararepro.core.saturation` gives a scalar form that is compiled here as it is
  (:func:`compiled_saturation`), so a newly registered saturation runs compiled too;
* with ``plant.engine: mujoco``, the true plant: the ``MujocoArm`` the reference builds, the
  model after the payload change (``MujocoArm.model_for``) and MuJoCo's C ``mj_step`` as a
  first-class function of a run-time address (:func:`mujoco_step`; docs/mujoco.md), which
  the kernel calls in its step 5 with the models' and the data's addresses. An address is an
  argument, never a constant of the compiled code, so ``_run`` stays cached on disk; other
  trials pass a no-op of the same type and need no mujoco.

The variants' codes come from their registries (``controllers.CONTROLLERS[...]
.engine_code``, ``ROBUST_LAWS``, ``LAW_FORMS``, ``LOOPS``); the kernel's branches are the
``OBS_*`` / ``R_*`` / ``LAW_*`` / ``LOOP_*`` constants below, which the registries' own tests
(``tests/test_observers.py``) hold them to.

The contract is ``tests/test_engine.py``: IAE equal to the reference's to 1e-12 relative
and series to 1e-10 absolute, for every controller x saturation x law form x loop mode
and every option. The two implementations differ only in the summation order inside
numpy's matmul / einsum / BLAS (the kernel uses plain loops), a few ulp per sample, and in
``np.linalg.solve`` (two-mass joints, stick friction), whose LAPACK forms two products with
FMA where :func:`_solve2` does not: an ulp of the larger term.

What the kernel does not implement (a controller kind with ``engine_code=None``, a
saturation without a scalar form or whose scalar form numba cannot compile, a config key
added to the schema after this module and set away from its default) is reported by
:func:`check_supported`, the one test used by :func:`available` and :func:`prepare`;
:func:`run` (the one place that chooses the loop) then falls back to the reference with
``engine="auto"`` and raises :class:`EngineUnsupported` (one line) with ``"numba"``.

Cost. Compilation is cached on disk (``__pycache__``): the first use in a checkout
compiles the kernel in ~5-8 s (and each saturation in ~0.1 s); later processes load it
in ~0.5 s (plus ~0.5 s to import numba). Warm, one sample of the paper's GRNN-SMC (45
neurons) takes ~1 us, like the same loop in C at ``gcc -O2``.

Memory: a trial holds its series, ``(K + 1) x 14`` float64 plus the reference
``(K + 1) x 7``: a 50 s trial at 1 kHz is 50 001 x 21 x 8 B = 8.4 MB (the returned
:class:`~scararepro.core.scenario.SimResult` arrays are 7.6 MB).

Examples
--------
>>> from scararepro.config import TrialConfig
>>> cfg = TrialConfig(name="demo", timing={"T": 0.05})
>>> res = simulate(cfg)
>>> res.status, res.e.shape
('ok', (51, 2))
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, get_args

import numpy as np
from numba import cfunc, njit, types
from numba.core.types.function_type import WrapperAddressProtocol
from pydantic import BaseModel

from scararepro.config import TrialConfig
from scararepro.core import controllers as ctl
from scararepro.core import hardware as hw
from scararepro.core import saturation as satmod
from scararepro.core import scenario as sc
from scararepro.core.scenario import (
    SimResult,
    fault_mask,
    plant_params,
    plant_problem,
    reference_arrays,
)


class EngineUnsupported(Exception):
    """The compiled engine cannot run this config; ``str()`` is one line saying why."""


# ----------------------------------------------------------------------------- slots
# Float parameters of one trial (array ``fp``).
F_TS = 0  # sample time Ts [s]
F_H = 1  # RK4 step Ts / substeps [s]
F_ALPHA = 2  # alpha_1, alpha_2 (2 slots) [1/s]
F_XI = 4  # xi_1, xi_2 (2 slots)
F_B1 = 6
F_B2 = 7
F_B3 = 8
F_B4 = 9
F_TCHANGE = 10  # payload change time [s] (inf: none)
F_UMAX = 11  # actuator limit (used when I_UMAX)
F_DQMAX = 12  # divergence bound on |dq_i| [rad/s]
F_QSTD = 13  # noise std [rad]
F_DQSTD = 14  # noise std [rad/s]
F_QSTEP = 15  # quantisation [rad]
F_DQSTEP = 16  # quantisation [rad/s]
F_SPREAD = 17  # GRNN spread [grid spacings]
F_HGAIN = 18  # MLP hidden-layer gain
F_Q0 = 19  # initial q (2 slots) [rad]
F_DQ0 = 21  # initial dq (2 slots) [rad/s]
F_INOFF = 23  # observer input offset (4): GRNN origin / MLP mid
F_INSCALE = 27  # observer input scale (4): GRNN spacing / MLP half-range
F_CHIOFF = 31  # GRNN chi origin (2)
F_CHISCALE = 33  # GRNN chi spacing (2)
F_DETMIN = 35  # controllers.LOOP_DET_MIN (passed at run time, not frozen in the cache)
F_FSCALE = 36  # MLP feature scale (MLPObserver.feature_scale)
F_RSIGMA = 37  # robust adaptation: sigma-modification leakage [1/s]
F_RNU = 38  # robust adaptation: e-modification gain
F_RD0 = 39  # robust adaptation: dead zone on max |r_i| [rad/s]
F_RBOUND = 40  # robust adaptation: projection bound on ||W||_F
F_VBETA = 41  # velocity difference: low-pass gain hardware.lowpass_gain (1: unfiltered)
F_WC = 42  # drive lag 2 pi f_c (2 slots) [rad/s] (inf: no lag)
F_RATE = 44  # drive torque rate limit (2 slots) [1/s] (inf: none)
F_EK = 46  # joint stiffness K (2 slots) (used when I_ELASTIC)
F_ED = 48  # joint damping D (2 slots)
F_EJM = 50  # motor inertia J_m (2 slots)
F_SSCALE = 52  # stick friction: f_s / f_c (plant.friction.stick.static_scale)
F_SVS = 53  # stick friction: Stribeck velocity v_s [rad/s]
F_EMAX = 54  # divergence bound on |e_i| and on an elastic joint's twist [rad]
F_WMAX = 55  # divergence bound on each observer weight norm
NF = 56

# Integer parameters (array ``ip``).
I_K = 0  # K = round(T / Ts)
I_SUB = 1  # RK4 substeps per sample
I_OBS = 2  # observer: ControllerKind.engine_code (OBS_* below)
I_SAT = 3  # saturation of the law: Saturation.code (the C benchmark's SAT_*)
I_ASAT = 4  # saturation of the adaptation signal (same codes)
I_LAW = 5  # controllers.LAW_FORMS[...].engine_code (LAW_* below)
I_LOOP = 6  # controllers.LOOPS[...].engine_code (LOOP_* below)
I_DIAG = 7  # GRNN input_coupling diagonal
I_NOISE = 8  # noise enabled (the noise array has K + 1 rows)
I_UMAX = 9  # u_max enabled
I_STALE = 10  # faults hold the measurement (1) or the command (0)
I_ROBUST = 11  # robust adaptation: controllers.ROBUST_LAWS[...].engine_code (R_* below)
I_DCMD = 12  # plant.delay.command [samples]
I_DMEAS = 13  # plant.delay.measurement [samples]
I_VDIFF = 14  # plant.velocity.estimate: 0 measured, 1 difference
I_DRIVE = 15  # plant.actuator on: the torque follows u through hardware.lag_torque
I_ELASTIC = 16  # plant.elasticity: 0 rigid, 1 two-mass joints read at the link, 2 at the motor
I_STICK = 17  # plant.friction.stick on: stick-slip dry friction (hardware.stick_substep)
I_MUJOCO = 18  # plant.engine mujoco: the plant is MuJoCo's mj_step (docs/mujoco.md)
NI = 19

#: The kernel's observer branches; ``ControllerKind.engine_code`` names one of them.
OBS_NONE, OBS_GRNN, OBS_MLP = 0, 1, 2
#: The kernel's robust-adaptation branches; ``RobustLaw.engine_code`` names one of them.
R_NONE, R_SIGMA, R_EMOD, R_DEADZONE, R_PROJECTION = 0, 1, 2, 3, 4
#: The kernel's law forms and loop closures; ``LAW_FORMS[...]`` / ``LOOPS[...].engine_code``.
LAW_PAPER, LAW_TEXTBOOK = 0, 1
LOOP_SOLVE, LOOP_PREVIOUS = 0, 1

# Rows of the parameter matrix ``arm`` (3 x 11): controller model, plant before, after.
ARM_FIELDS = ("a", "b", "d", "c11", "c12", "c21", "v1", "v2", "fc1", "fc2", "coulomb_width")

#: Series columns written by the kernel, in order.
KERNEL_COLUMNS = (
    "q1", "q2", "dq1", "dq2", "e1", "e2", "r1", "r2", "u1", "u2",
    "delta_hat1", "delta_hat2", "w_norm_a", "w_norm_b",
)  # fmt: skip
NCOL = len(KERNEL_COLUMNS)

#: Status codes of the kernel: :mod:`scararepro.core.scenario`'s, shared with the reference.
OK, NONFINITE_U, NONFINITE_STATE, DQ_MAX = sc.OK, sc.NONFINITE_U, sc.NONFINITE_STATE, sc.DQ_MAX
E_RANGE, W_RANGE, NONFINITE_VEL = sc.E_RANGE, sc.W_RANGE, sc.NONFINITE_VEL
NONFINITE_MOTOR, NONFINITE_DRIVE = sc.NONFINITE_MOTOR, sc.NONFINITE_DRIVE
MOTOR_DQ_MAX, TWIST, MUJOCO_RESET = sc.MOTOR_DQ_MAX, sc.TWIST, sc.MUJOCO_RESET

#: Values of the schema's ``Literal`` options that the kernel implements.
KNOWN_CHOICES = {
    ("controller", "adaptation_signal"): ("saturation", "sin_atan", "linear"),
    ("controller", "grnn", "input_coupling"): ("full", "diagonal"),
    ("faults", "target"): ("measurement", "command"),
}

#: Config keys whose effect the kernel implements (a key path, or a subtree's root),
#: besides the sections of the registered observers (:func:`known_keys`). A key added to
#: the schema later runs here only while it has its default value.
KNOWN_KEYS = frozenset(
    {
        "name", "notes", "source", "metrics",
        "controller.adaptation_signal", "controller.gains.alpha", "controller.gains.b1",
        "controller.gains.b2", "controller.gains.b3", "controller.gains.b4",
        "controller.gains.xi", "controller.kind",
        "controller.law_form", "controller.loop", "controller.model_coriolis",
        "controller.nominal", "controller.robust", "plant.dynamics",
        "plant.actuator", "plant.coriolis", "plant.delay", "plant.dq_max", "plant.e_max",
        "plant.elasticity",
        "plant.engine",
        "plant.friction.coulomb_scale",
        "plant.friction.coulomb_width", "plant.friction.stick", "plant.friction.viscous_scale",
        "plant.inertia_scale",
        "plant.link_lengths", "plant.noise.dq_std", "plant.noise.q_std", "plant.payload.change",
        "plant.payload.mass", "plant.quantisation.dq_step", "plant.quantisation.q_step",
        "plant.u_max", "plant.velocity", "plant.w_max", "saturation.kind", "timing.T",
        "timing.Ts", "timing.seed",
        "timing.substeps", "trajectory.amplitude", "trajectory.centre", "trajectory.elbow",
        "trajectory.initial_error", "trajectory.initial_velocity_error",
        "trajectory.link_lengths", "trajectory.omega", "trajectory.phase",
        "trajectory.smooth_start", "trajectory.space", "faults.rate", "faults.hold_samples",
        "faults.target", "faults.seed",
        # the plugins a trial uses (what they register is checked in check_supported), and
        # a plugin reference's options: it reaches the kernel as arrays on the sample grid
        "plugins", "trajectory.options",
    }
)  # fmt: skip


#: Keys of the schema the kernel does not implement: off their default, ``auto`` runs the
#: reference loop and says so (``result.extra["engine_fallback"]``), ``numba`` refuses.
REFERENCE_ONLY: frozenset[str] = frozenset(
    {"robot", "trajectory.posture", "trajectory.height"}  # a described arm (docs/model.md 2.10)
    # Python objects of plugins: a hardware effect, an observer's settings (docs/extending.md)
    | {"plant.effects", "controller.options"}
)


def known_keys() -> frozenset[str]:
    """:data:`KNOWN_KEYS` plus ``controller.<section>`` of every registered observer.

    A compiled observer's section is implemented by the kernel; an uncompiled one's only
    matters when its ``kind`` is chosen, which :func:`check_supported` refuses already.
    """
    sections = {f"controller.{e.section}" for e in ctl.CONTROLLERS.values() if e.section}
    return KNOWN_KEYS | sections


# ----------------------------------------------------------------------------- kernel
#: The drive's torque inside a held sample: the reference's one definition, compiled.
_lag_torque = njit(cache=True)(hw.lag_torque)
#: The slipping dry friction's Stribeck curve: the reference's one definition, compiled.
_stribeck = njit(cache=True)(hw.stribeck)
#: The divergence test's range check: the reference's one definition, compiled.
_outside = njit(cache=True)(sc.outside)


@njit(cache=True)
def _pw_block(a, lo, n):
    """numpy's pairwise-sum leaf for ``n <= 128`` (8 accumulators), exact order."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _pairwise_sum(a, lo, n):
    """``a[lo:lo + n].sum()`` in numpy's exact pairwise order (8 accumulators, block 128).

    The recursion ``sum(left n2) + sum(rest)``, ``n2 = n // 2 - (n // 2) % 8``, runs on an
    explicit stack (numba's on-disk cache of recursive functions is not reliable).
    """
    if n <= 128:
        return _pw_block(a, lo, n)
    st_lo = np.empty(192, dtype=np.int64)
    st_n = np.empty(192, dtype=np.int64)  # -1 marks "add the top two values"
    vals = np.empty(96)
    sp = 0
    nv = 0
    st_lo[0] = lo
    st_n[0] = n
    sp = 1
    while sp > 0:
        sp -= 1
        clo = st_lo[sp]
        cn = st_n[sp]
        if cn < 0:
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
        elif cn <= 128:
            vals[nv] = _pw_block(a, clo, cn)
            nv += 1
        else:
            n2 = cn // 2
            n2 -= n2 % 8
            st_n[sp] = -1
            st_lo[sp + 1] = clo + n2
            st_n[sp + 1] = cn - n2
            st_lo[sp + 2] = clo
            st_n[sp + 2] = n2
            sp += 3
    return vals[0]


@njit(cache=True)
def _norm_gauss(x, cen, spread, out):
    """Normalised Gaussians of the scaled input ``x`` at ``cen`` into ``out`` (eq. 19)."""
    n, dim = cen.shape
    den = 2.0 * spread * spread
    zmax = -np.inf
    for k in range(n):
        d = cen[k, 0] - x[0]
        d2 = d * d
        for j in range(1, dim):
            d = cen[k, j] - x[j]
            d2 += d * d
        z = -d2 / den
        out[k] = z
        if z > zmax:
            zmax = z
    for k in range(n):
        out[k] = math.exp(out[k] - zmax)
    s = _pairwise_sum(out, 0, n)
    for k in range(n):
        out[k] = out[k] / s


@njit(cache=True)
def _project(w, bound):
    """Scale ``w`` back onto ``||w||_2 <= bound`` in place (projection modification)."""
    n2 = 0.0
    for k in range(w.shape[0]):
        n2 += w[k] * w[k]
    n = math.sqrt(n2)
    if n > bound:
        f = bound / n
        for k in range(w.shape[0]):
            w[k] *= f


@njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # 0.0, -0.0 or nan, as numpy.sign


@njit(cache=True)
def _bias(q1, dq0, dq1, p):
    """``N(q, dq) = C(q, dq) dq + f(dq)`` for parameter row ``p`` (model.bias)."""
    s2 = math.sin(q1)
    c00 = p[3] * s2 * dq1
    c01 = p[4] * s2 * (dq0 + dq1)
    c10 = p[5] * s2 * dq0
    w = p[10]
    if w > 0.0:
        g0 = math.tanh(dq0 / w)
        g1 = math.tanh(dq1 / w)
    else:
        g0 = _sign(dq0)
        g1 = _sign(dq1)
    n0 = (c00 * dq0 + c01 * dq1) + (p[6] * dq0 + p[8] * g0)
    n1 = (c10 * dq0 + 0.0 * dq1) + (p[7] * dq1 + p[9] * g1)
    return n0, n1


@njit(cache=True)
def _mass(q1, p):
    c2 = math.cos(q1)
    return p[0] + 2.0 * p[1] * c2, p[2] + p[1] * c2, p[2]


@njit(cache=True)
def _fdyn(q0, q1, dq0, dq1, u0, u1, p):
    """``ddq = M(q)^-1 (u - N(q, dq))`` (model.forward_dynamics)."""
    m00, m01, m11 = _mass(q1, p)
    n0, n1 = _bias(q1, dq0, dq1, p)
    r0 = u0 - n0
    r1 = u1 - n1
    det = m00 * m11 - m01 * m01
    return (m11 * r0 - m01 * r1) / det, (-m01 * r0 + m00 * r1) / det


@njit(cache=True)
def _solve2(m00, m01, m10, m11, r0, r1):
    """``M^-1 r`` for a 2x2 ``M`` as LAPACK's ``gesv`` (``np.linalg.solve``) forms it: LU
    with partial pivoting, the multiplier by the pivot's reciprocal (equal to it to an ulp:
    numpy's OpenBLAS 0.3.31 forms ``r1 - l r0`` and ``r0 - m01 x1`` with FMA, measured on
    random mass matrices to differ in ~1/4 of the calls)."""
    if abs(m10) > abs(m00):
        m00, m01, m10, m11 = m10, m11, m00, m01
        r0, r1 = r1, r0
    lf = m10 * (1.0 / m00)
    u11 = m11 - lf * m01
    x1 = (r1 - lf * r0) / u11
    return (r0 - m01 * x1) / m00, x1


@njit(cache=True)
def _erhs(q0, q1, dq0, dq1, th0, th1, dth0, dth1, tau0, tau1, p, ek, ed, jm):
    """Accelerations ``(ddq, ddth)`` of the two-mass arm (hardware.elastic_rhs); ``ek``,
    ``ed``, ``jm`` are the per-joint ``(K, D, J_m)`` pairs."""
    s0 = ek[0] * (th0 - q0) + ed[0] * (dth0 - dq0)
    s1 = ek[1] * (th1 - q1) + ed[1] * (dth1 - dq1)
    m00, m01, m11 = _mass(q1, p)
    n0, n1 = _bias(q1, dq0, dq1, p)
    a0, a1 = _solve2(m00, m01, m01, m11, s0 - n0, s1 - n1)
    return a0, a1, (tau0 - s0) / jm[0], (tau1 - s1) / jm[1]


# ----------------------------------------------------------------------------- stick-slip
# hardware.stick_substep and its helpers, as scalar code in the reference's order. The
# state of the joints is ``stuck`` (bool, 2) and ``sdir`` (the direction each slipping
# joint's friction opposes, 2), updated in place as hardware.StickState; ``sp`` is
# hardware.StickParams as ``(fc0, fc1, fs0, fs1, vs)``; ``p`` the true plant's row without
# its dry friction (hardware._smooth); ``dv`` the drive, ``(tau0, tau1, u0, u1, wc0, wc1,
# rate0, rate1)``, with the torque at the start of the sample.


@njit(cache=True)
def _drive_torque(dv, s, drive):
    """``Drive.torque(u, s)``: the held command, or the drive's torque ``s`` into the sample."""
    if not drive:
        return dv[2], dv[3]
    return _lag_torque(dv[0], dv[2], s, dv[4], dv[6]), _lag_torque(dv[1], dv[3], s, dv[5], dv[7])


@njit(cache=True)
def _stick_acc(q1, dq0, dq1, ta0, ta1, p, sp, stuck, sdir):
    """hardware._accel_and_hold: ``(ddq0, ddq1, hold0, hold1)``, hold nan for a slipping
    joint; both slipping, :func:`_solve2` for the reference's ``np.linalg.solve``."""
    m00, m01, m11 = _mass(q1, p)
    n0, n1 = _bias(q1, dq0, dq1, p)
    f0 = 0.0
    f1 = 0.0
    if not stuck[0]:
        f0 = sdir[0] * _stribeck(abs(dq0), sp[0], sp[2], sp[4])
    if not stuck[1]:
        f1 = sdir[1] * _stribeck(abs(dq1), sp[1], sp[3], sp[4])
    r0 = (ta0 - n0) - f0
    r1 = (ta1 - n1) - f1
    if stuck[0] and stuck[1]:
        return 0.0, 0.0, r0, r1
    if stuck[0]:
        a1 = r1 / m11
        return 0.0, a1, r0 - m01 * a1, np.nan
    if stuck[1]:
        a0 = r0 / m00
        return a0, 0.0, np.nan, r1 - m01 * a0
    a0, a1 = _solve2(m00, m01, m01, m11, r0, r1)
    return a0, a1, np.nan, np.nan


@njit(cache=True)
def _stick_rk4(q0, q1, dq0, dq1, s, h, p, sp, stuck, sdir, dv, drive):
    """hardware._rk4_stick: one RK4 step ``h`` from ``s`` into the sample, a stuck joint held."""
    hq = 0.5 * h
    ta0, ta1 = _drive_torque(dv, s, drive)
    tb0, tb1 = _drive_torque(dv, s + hq, drive)
    tc0, tc1 = _drive_torque(dv, s + h, drive)
    k1v0, k1v1, _, _ = _stick_acc(q1, dq0, dq1, ta0, ta1, p, sp, stuck, sdir)
    k2q0 = dq0 + hq * k1v0
    k2q1 = dq1 + hq * k1v1
    k2v0, k2v1, _, _ = _stick_acc(q1 + hq * dq1, k2q0, k2q1, tb0, tb1, p, sp, stuck, sdir)
    k3q0 = dq0 + hq * k2v0
    k3q1 = dq1 + hq * k2v1
    k3v0, k3v1, _, _ = _stick_acc(q1 + hq * k2q1, k3q0, k3q1, tb0, tb1, p, sp, stuck, sdir)
    k4q0 = dq0 + h * k3v0
    k4q1 = dq1 + h * k3v1
    k4v0, k4v1, _, _ = _stick_acc(q1 + h * k3q1, k4q0, k4q1, tc0, tc1, p, sp, stuck, sdir)
    h6 = h / 6.0
    nq0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0)
    nq1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1)
    nv0 = dq0 + h6 * (((k1v0 + 2.0 * k2v0) + 2.0 * k3v0) + k4v0)
    nv1 = dq1 + h6 * (((k1v1 + 2.0 * k2v1) + 2.0 * k3v1) + k4v1)
    if stuck[0]:
        nq0, nv0 = q0, 0.0
    if stuck[1]:
        nq1, nv1 = q1, 0.0
    return nq0, nq1, nv0, nv1


@njit(cache=True)
def _stick_update(q1, dq0, dq1, ta0, ta1, p, sp, stuck, sdir):
    """hardware._update_stiction: release a stuck joint whose holding torque exceeds
    ``f_s`` (towards the net torque), twice at most."""
    for _ in range(2):
        _, _, g0, g1 = _stick_acc(q1, dq0, dq1, ta0, ta1, p, sp, stuck, sdir)
        changed = False
        if stuck[0] and abs(g0) > sp[2]:
            stuck[0] = False
            sdir[0] = 1.0 if g0 > 0.0 else -1.0
            changed = True
        if stuck[1] and abs(g1) > sp[3]:
            stuck[1] = False
            sdir[1] = 1.0 if g1 > 0.0 else -1.0
            changed = True
        if not changed:
            return


@njit(cache=True, error_model="numpy")  # a secant over v1 = v0 gives inf / nan, as numpy
def _stick_substep(q0, q1, dq0, dq1, s0, h, p, sp, stuck, sdir, dv, drive):
    """hardware.stick_substep: one step ``h`` from ``s0`` with the velocity zero crossings
    located by the secant, step by step as the reference. Returns ``(q0, q1, dq0, dq1)``."""
    left = h
    s = s0
    nq0, nq1, nv0, nv1 = q0, q1, dq0, dq1
    for _ in range(8):
        ta0, ta1 = _drive_torque(dv, s, drive)
        _stick_update(q1, dq0, dq1, ta0, ta1, p, sp, stuck, sdir)
        nq0, nq1, nv0, nv1 = _stick_rk4(q0, q1, dq0, dq1, s, left, p, sp, stuck, sdir, dv, drive)
        c0 = not stuck[0] and nv0 * sdir[0] < 0.0
        c1 = not stuck[1] and nv1 * sdir[1] < 0.0
        if not (c0 or c1):
            return nq0, nq1, nv0, nv1
        # the earliest crossing (min() keeps the first of equal fractions)
        fr0 = dq0 / (dq0 - nv0) if c0 else 0.0
        fr1 = dq1 / (dq1 - nv1) if c1 else 0.0
        i = 0 if c0 else 1
        fr = fr0 if c0 else fr1
        if c0 and c1 and fr1 < fr0:
            i = 1
            fr = fr1
        if 0.0 > fr:  # min(max(fr, 0.0), 1.0) with Python's max and min
            fr = 0.0
        if 1.0 < fr:
            fr = 1.0
        hc = left * fr
        if hc > 0.0:
            q0, q1, dq0, dq1 = _stick_rk4(q0, q1, dq0, dq1, s, hc, p, sp, stuck, sdir, dv, drive)
        if i == 0:
            dq0 = 0.0
        else:
            dq1 = 0.0
        stuck[i] = True  # at rest: _stick_update releases it if it cannot hold
        left -= hc  # as hardware.stick_substep: 0 only by rounding, then a step of length 0
        s += hc
    return nq0, nq1, nv0, nv1


@njit(cache=True)
def _rk4_rigid(q0, q1, dq0, dq1, ta0, ta1, tb0, tb1, tc0, tc1, p, h):
    """One RK4 step of the rigid arm (sim._rk4): the torque ``ta``, ``tb``, ``tc`` at the
    step's start, middle and end. Returns ``(q0, q1, dq0, dq1)``."""
    hq = 0.5 * h
    h6 = h / 6.0
    k1v0, k1v1 = _fdyn(q0, q1, dq0, dq1, ta0, ta1, p)
    k2q0 = dq0 + hq * k1v0
    k2q1 = dq1 + hq * k1v1
    k2v0, k2v1 = _fdyn(q0 + hq * dq0, q1 + hq * dq1, k2q0, k2q1, tb0, tb1, p)
    k3q0 = dq0 + hq * k2v0
    k3q1 = dq1 + hq * k2v1
    k3v0, k3v1 = _fdyn(q0 + hq * k2q0, q1 + hq * k2q1, k3q0, k3q1, tb0, tb1, p)
    k4q0 = dq0 + h * k3v0
    k4q1 = dq1 + h * k3v1
    k4v0, k4v1 = _fdyn(q0 + h * k3q0, q1 + h * k3q1, k4q0, k4q1, tc0, tc1, p)
    nq0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0)
    nq1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1)
    ndq0 = dq0 + h6 * (((k1v0 + 2.0 * k2v0) + 2.0 * k3v0) + k4v0)
    ndq1 = dq1 + h6 * (((k1v1 + 2.0 * k2v1) + 2.0 * k3v1) + k4v1)
    return nq0, nq1, ndq0, ndq1


@njit(cache=True)
def _run(
    fp, ip, arm, t, qr, dqr, ddqr, noise, fault, cen, chi_cen, w1_0, c_0, sat, asat,
    mjstep, mjaddr, mjqpos, mjqvel, mjctrl, mjbad, ser,
):  # fmt: skip
    """One trial; writes one row of ``ser`` (:data:`KERNEL_COLUMNS`) per sample.

    ``sat`` and ``asat`` are the saturations of the law and of the adaptation signal,
    compiled first-class functions ``float64(float64)`` (:func:`compiled_saturation`).

    The MuJoCo plant (``ip[I_MUJOCO]``): ``mjstep`` is MuJoCo's C ``mj_step`` as a
    first-class function ``void(intp, intp)`` (:func:`mujoco_step`), called with
    ``mjaddr = (model before, model after the payload change, data)`` addresses;
    ``mjqpos``, ``mjqvel``, ``mjctrl``, ``mjbad`` (``MujocoArm.bad_values``) are numpy
    views of that data's arrays. Otherwise
    ``mjstep`` is a no-op that is never called and the arrays are empty.

    ``noise`` has a row per measurement taken (the reference draws only then); ``fault``
    is ``scenario.fault_mask`` as int8, or empty when faults are off.

    Returns ``(code, last, fallbacks, value)``: ``last`` samples were recorded; ``code``
    is a :mod:`~scararepro.core.scenario` status code and ``value`` the offending value.
    """
    kk = ip[I_K]
    sub = ip[I_SUB]
    kind = ip[I_OBS]
    textbook = ip[I_LAW] == LAW_TEXTBOOK
    solve = ip[I_LOOP] == LOOP_SOLVE
    diag = ip[I_DIAG] == 1
    noisy = ip[I_NOISE] == 1
    clip = ip[I_UMAX] == 1
    ts = fp[F_TS]
    h = fp[F_H]
    al0, al1 = fp[F_ALPHA], fp[F_ALPHA + 1]
    xi0, xi1 = fp[F_XI], fp[F_XI + 1]
    b1, b2, b3, b4 = fp[F_B1], fp[F_B2], fp[F_B3], fp[F_B4]
    t_change = fp[F_TCHANGE]
    umax = fp[F_UMAX]
    dq_max = fp[F_DQMAX]
    e_max = fp[F_EMAX]
    w_max = fp[F_WMAX]
    q_std, dq_std = fp[F_QSTD], fp[F_DQSTD]
    q_step, dq_step = fp[F_QSTEP], fp[F_DQSTEP]
    spread = fp[F_SPREAD]
    hgain = fp[F_HGAIN]
    detmin = fp[F_DETMIN]
    fscale = fp[F_FSCALE]
    rkind = ip[I_ROBUST]
    rsigma, rnu, rd0, rbound = fp[F_RSIGMA], fp[F_RNU], fp[F_RD0], fp[F_RBOUND]
    model = arm[0]
    if kind == OBS_GRNN:
        na = cen.shape[0]
        nb = chi_cen.shape[0]
    elif kind == OBS_MLP:
        na = w1_0.shape[0]
        nb = na
    else:
        na = 0
        nb = 0
    wa = np.zeros((na, 2))
    wb = np.zeros((nb, 2, 2))
    psi = np.empty(na)
    chi = np.empty(nb)
    w1 = w1_0.copy()
    cb = c_0.copy()
    x = np.empty(4)
    xc = np.empty(2)
    dh = np.empty(na)
    hq = 0.5 * h
    h6 = h / 6.0
    g3 = ts * b3
    g4 = ts * b4
    gh = ts * hgain

    q0, q1 = fp[F_Q0], fp[F_Q0 + 1]
    dq0, dq1 = fp[F_DQ0], fp[F_DQ0 + 1]
    up0 = 0.0
    up1 = 0.0
    code = OK
    last = kk + 1
    fallbacks = 0
    dqv = 0.0
    faults = fault.shape[0] > 0
    stale_meas = ip[I_STALE] == 1
    n_meas = 0
    qm0, qm1, dqm0, dqm1 = q0, q1, dq0, dq1
    us0 = 0.0
    us1 = 0.0
    # two-mass joints (hardware.elastic_rhs): the motor side, the springs relaxed at first
    elastic = ip[I_ELASTIC] > 0
    at_motor = ip[I_ELASTIC] == 2
    ek = fp[F_EK : F_EK + 2]
    ed = fp[F_ED : F_ED + 2]
    jm = fp[F_EJM : F_EJM + 2]
    th0, th1, dth0, dth1 = q0, q1, dq0, dq1
    # transport delays (hardware.DelayLine): the sensor line holds the sensed state, filled
    # with the initial one; the command line holds what the controller sent, zeros first
    n_dm = ip[I_DMEAS]
    n_dc = ip[I_DCMD]
    sline = np.empty((n_dm, 4))
    for j in range(n_dm):
        sline[j, 0] = q0
        sline[j, 1] = q1
        sline[j, 2] = dq0
        sline[j, 3] = dq1
    cline = np.zeros((n_dc, 2))
    i_dm = 0
    i_dc = 0
    # velocity from the received angles (hardware.VelocityEstimator): started as if it had
    # been running on the initial motion
    vdiff = ip[I_VDIFF] == 1
    vbeta = fp[F_VBETA]
    vqp0 = q0 - ts * dq0
    vqp1 = q1 - ts * dq1
    vy0 = dq0
    vy1 = dq1
    vgap = 1
    # the drive (hardware.Drive): torque at the start of the sample, zero at first
    drive = ip[I_DRIVE] == 1
    wc0, wc1 = fp[F_WC], fp[F_WC + 1]
    rt0, rt1 = fp[F_RATE], fp[F_RATE + 1]
    tau0 = 0.0
    tau1 = 0.0
    # stick-slip dry friction (hardware.stick_substep): the state as
    # hardware.initial_stick_state, the plant rows without their dry friction (hardware._smooth)
    stick = ip[I_STICK] == 1
    sscale = fp[F_SSCALE]
    stuck = np.zeros(2, dtype=np.bool_)
    sdir = np.zeros(2)
    stuck[0] = dq0 == 0.0
    stuck[1] = dq1 == 0.0
    sdir[0] = _sign(dq0)
    sdir[1] = _sign(dq1)
    smooth = arm.copy()
    smooth[:, 8] = 0.0
    smooth[:, 9] = 0.0
    sp = np.empty(5)
    sp[4] = fp[F_SVS]
    dv = np.empty(8)
    dv[4], dv[5], dv[6], dv[7] = wc0, wc1, rt0, rt1
    mujoco = ip[I_MUJOCO] == 1
    for k in range(kk + 1):
        faulty = faults and fault[k] != 0
        # 0. what reaches the controller at k: the sensed state, n_dm samples late
        sq0, sq1, sdq0, sdq1 = q0, q1, dq0, dq1
        if at_motor:  # the encoder reads the motor
            sq0, sq1, sdq0, sdq1 = th0, th1, dth0, dth1
        if n_dm > 0:
            o0, o1, o2, o3 = sline[i_dm, 0], sline[i_dm, 1], sline[i_dm, 2], sline[i_dm, 3]
            sline[i_dm, 0] = sq0
            sline[i_dm, 1] = sq1
            sline[i_dm, 2] = sdq0
            sline[i_dm, 3] = sdq1
            i_dm = (i_dm + 1) % n_dm
            sq0, sq1, sdq0, sdq1 = o0, o1, o2, o3
        # 1. measurement (a stale-measurement fault keeps the last one received)
        if not (faulty and stale_meas):
            qm0, qm1, dqm0, dqm1 = sq0, sq1, sdq0, sdq1
            if noisy:
                qm0 = qm0 + q_std * noise[n_meas, 0]
                qm1 = qm1 + q_std * noise[n_meas, 1]
                dqm0 = dqm0 + dq_std * noise[n_meas, 2]
                dqm1 = dqm1 + dq_std * noise[n_meas, 3]
            n_meas += 1
            if q_step > 0.0:
                qm0 = np.rint(qm0 / q_step) * q_step
                qm1 = np.rint(qm1 / q_step) * q_step
            if dq_step > 0.0:
                dqm0 = np.rint(dqm0 / dq_step) * dq_step
                dqm1 = np.rint(dqm1 / dq_step) * dq_step
            if vdiff:  # the filtered backward difference over the gap since the last angle
                x0 = (qm0 - vqp0) / (vgap * ts)
                x1 = (qm1 - vqp1) / (vgap * ts)
                vy0 = vy0 + vbeta * (x0 - vy0)
                vy1 = vy1 + vbeta * (x1 - vy1)
                vqp0 = qm0
                vqp1 = qm1
                vgap = 1
                dqm0 = vy0
                dqm1 = vy1
        elif vdiff:  # no angle received at this sample
            vgap += 1
        # 2. errors (eqs. 5-6)
        e0 = qm0 - qr[k, 0]
        e1 = qm1 - qr[k, 1]
        de0 = dqm0 - dqr[k, 0]
        de1 = dqm1 - dqr[k, 1]
        r0 = de0 + al0 * e0
        r1 = de1 + al1 * e1
        # 3. control law (eq. 13)
        acc0 = ddqr[k, 0] - b1 * sat(b2 * r0) - xi0 * _sign(r0)
        acc1 = ddqr[k, 1] - b1 * sat(b2 * r1) - xi1 * _sign(r1)
        if textbook:
            acc0 = acc0 - al0 * de0
            acc1 = acc1 - al1 * de1
        m00, m01, m11 = _mass(qm1, model)
        n0, n1 = _bias(qm1, dqm0, dqm1, model)
        v0 = n0 + (m00 * acc0 + m01 * acc1)
        v1 = n1 + (m01 * acc0 + m11 * acc1)
        # observer terms delta^ = a + B u
        a0 = 0.0
        a1 = 0.0
        bb00 = 0.0
        bb01 = 0.0
        bb10 = 0.0
        bb11 = 0.0
        if kind == OBS_GRNN:
            x[0] = (qm0 - fp[F_INOFF]) / fp[F_INSCALE]
            x[1] = (qm1 - fp[F_INOFF + 1]) / fp[F_INSCALE + 1]
            x[2] = (dqm0 - fp[F_INOFF + 2]) / fp[F_INSCALE + 2]
            x[3] = (dqm1 - fp[F_INOFF + 3]) / fp[F_INSCALE + 3]
            xc[0] = (qm0 - fp[F_CHIOFF]) / fp[F_CHISCALE]
            xc[1] = (qm1 - fp[F_CHIOFF + 1]) / fp[F_CHISCALE + 1]
            _norm_gauss(x, cen, spread, psi)
            _norm_gauss(xc, chi_cen, spread, chi)
        elif kind == OBS_MLP:
            x[0] = (qm0 - fp[F_INOFF]) / fp[F_INSCALE]
            x[1] = (qm1 - fp[F_INOFF + 1]) / fp[F_INSCALE + 1]
            x[2] = (dqm0 - fp[F_INOFF + 2]) / fp[F_INSCALE + 2]
            x[3] = (dqm1 - fp[F_INOFF + 3]) / fp[F_INSCALE + 3]
            for j in range(na):
                pre = w1[j, 0] * x[0] + w1[j, 1] * x[1] + w1[j, 2] * x[2] + w1[j, 3] * x[3]
                psi[j] = math.tanh(pre + cb[j]) * fscale
                chi[j] = psi[j]
        for j in range(na):
            a0 += wa[j, 0] * psi[j]
            a1 += wa[j, 1] * psi[j]
        for j in range(nb):
            c = chi[j]
            bb00 += c * wb[j, 0, 0]
            bb01 += c * wb[j, 0, 1]
            bb10 += c * wb[j, 1, 0]
            bb11 += c * wb[j, 1, 1]
        if diag and kind == OBS_GRNN:
            bb01 = 0.0
            bb10 = 0.0
        # the algebraic loop u <-> delta^
        fallback = not solve
        u0 = u1 = dh0 = dh1 = 0.0
        if solve:
            k00 = 1.0 + (m00 * bb00 + m01 * bb10)
            k01 = 0.0 + (m00 * bb01 + m01 * bb11)
            k10 = 0.0 + (m01 * bb00 + m11 * bb10)
            k11 = 1.0 + (m01 * bb01 + m11 * bb11)
            det = k00 * k11 - k01 * k10
            if abs(det) >= detmin:
                rh0 = v0 - (m00 * a0 + m01 * a1)
                rh1 = v1 - (m01 * a0 + m11 * a1)
                u0 = (k11 * rh0 - k01 * rh1) / det
                u1 = (-k10 * rh0 + k00 * rh1) / det
                dh0 = a0 + (bb00 * u0 + bb01 * u1)
                dh1 = a1 + (bb10 * u0 + bb11 * u1)
            else:
                fallback = True
                fallbacks += 1
        if fallback:
            dh0 = a0 + (bb00 * up0 + bb01 * up1)
            dh1 = a1 + (bb10 * up0 + bb11 * up1)
            u0 = v0 - (m00 * dh0 + m01 * dh1)
            u1 = v1 - (m01 * dh0 + m11 * dh1)
        # adaptation (eqs. 29-30, forward Euler), with the unclipped u, and the robust
        # modification of config.RobustAdaptation (controllers.adapt)
        s0 = asat(b2 * r0)
        s1 = asat(b2 * r1)
        if not (rkind == R_DEADZONE and abs(r0) < rd0 and abs(r1) < rd0):
            if kind == OBS_MLP:
                for j in range(na):
                    dh[j] = (wa[j, 0] * s0 + wa[j, 1] * s1) + (
                        wb[j, 0, 0] * s0 * u0
                        + wb[j, 0, 1] * s0 * u1
                        + wb[j, 1, 0] * s1 * u0
                        + wb[j, 1, 1] * s1 * u1
                    )
            leak_a = 0.0
            leak_b = 0.0
            if rkind == R_SIGMA:
                leak_a = g3 * rsigma
                leak_b = g4 * rsigma
            elif rkind == R_EMOD:
                ns = math.sqrt(s0 * s0 + s1 * s1)
                leak_a = g3 * rnu * ns
                leak_b = g4 * rnu * ns
            leaky = rkind == R_SIGMA or rkind == R_EMOD
            for j in range(na):
                st0 = g3 * (psi[j] * s0)
                st1 = g3 * (psi[j] * s1)
                if leaky:
                    wa[j, 0] += st0 - leak_a * wa[j, 0]
                    wa[j, 1] += st1 - leak_a * wa[j, 1]
                else:
                    wa[j, 0] += st0
                    wa[j, 1] += st1
            offdiag = not (diag and kind == OBS_GRNN)
            for j in range(nb):
                c = chi[j]
                st00 = g4 * (c * s0 * u0)
                st11 = g4 * (c * s1 * u1)
                st01 = g4 * (c * s0 * u1) if offdiag else 0.0
                st10 = g4 * (c * s1 * u0) if offdiag else 0.0
                if leaky:
                    wb[j, 0, 0] += st00 - leak_b * wb[j, 0, 0]
                    wb[j, 0, 1] += st01 - leak_b * wb[j, 0, 1]
                    wb[j, 1, 0] += st10 - leak_b * wb[j, 1, 0]
                    wb[j, 1, 1] += st11 - leak_b * wb[j, 1, 1]
                else:
                    wb[j, 0, 0] += st00
                    wb[j, 0, 1] += st01
                    wb[j, 1, 0] += st10
                    wb[j, 1, 1] += st11
            if rkind == R_PROJECTION:
                _project(wa.reshape(na * 2), rbound)
                _project(wb.reshape(nb * 4), rbound)
            if kind == OBS_MLP and hgain > 0.0:
                for j in range(na):
                    th = psi[j] / fscale  # the unscaled tanh, as the reference recovers it
                    g = gh * dh[j] * fscale * (1.0 - th * th)
                    for i in range(4):
                        w1[j, i] += g * x[i]
                    cb[j] += g
        up0 = u0
        up1 = u1
        if clip:
            if u0 > umax:
                u0 = umax
            elif u0 < -umax:
                u0 = -umax
            if u1 > umax:
                u1 = umax
            elif u1 < -umax:
                u1 = -umax
        if faulty and not stale_meas:  # the command is lost: the drive keeps the last one
            u0 = us0
            u1 = us1
        us0 = u0
        us1 = u1
        # 4. record
        na2 = 0.0
        for j in range(na):
            na2 += wa[j, 0] * wa[j, 0] + wa[j, 1] * wa[j, 1]
        nb2 = 0.0
        for j in range(nb):
            for i in range(2):
                nb2 += wb[j, i, 0] * wb[j, i, 0] + wb[j, i, 1] * wb[j, i, 1]
        ser[k, 0] = q0
        ser[k, 1] = q1
        ser[k, 2] = dq0
        ser[k, 3] = dq1
        ser[k, 4] = e0
        ser[k, 5] = e1
        ser[k, 6] = r0
        ser[k, 7] = r1
        ser[k, 8] = u0
        ser[k, 9] = u1
        ser[k, 10] = dh0
        ser[k, 11] = dh1
        ser[k, 12] = math.sqrt(na2)
        ser[k, 13] = math.sqrt(nb2)
        # the divergence test at t_k (sim._at_sample): u, e, the weights, the estimate
        last = k + 1
        if not (math.isfinite(u0) and math.isfinite(u1)):
            code = NONFINITE_U
            break
        dqv = _outside(e0, e1, e_max)
        if dqv != -1.0:
            code = E_RANGE
            break
        dqv = _outside(ser[k, 12], ser[k, 13], w_max)
        if dqv != -1.0:
            code = W_RANGE
            break
        if vdiff and not (
            math.isfinite(vy0) and math.isfinite(vy1) and math.isfinite(vqp0)
            and math.isfinite(vqp1)
        ):  # fmt: skip
            code = NONFINITE_VEL
            break
        last = kk + 1
        if k == kk:
            break
        # 5. plant over one sample, zero-order hold, fixed-step RK4, with the command
        # of n_dc samples ago
        if n_dc > 0:
            ap0, ap1 = cline[i_dc, 0], cline[i_dc, 1]
            cline[i_dc, 0] = u0
            cline[i_dc, 1] = u1
            i_dc = (i_dc + 1) % n_dc
            u0, u1 = ap0, ap1
        row = 1 if t[k] < t_change else 2
        p = arm[row]
        if mujoco:  # sim._TruePlant.advance, kind "mujoco": MujocoArm.step(u, sub)
            mjctrl[0] = u0
            mjctrl[1] = u1
            maddr = mjaddr[row - 1]  # the model with MujocoArm.set_params(p) applied
            for _ in range(sub):
                mjstep(maddr, mjaddr[2])
            q0, q1 = mjqpos[0], mjqpos[1]
            dq0, dq1 = mjqvel[0], mjqvel[1]
        if stick:  # sim._TruePlant.advance, kind "stick": hardware.stick_params of p
            sp[0] = p[8]
            sp[1] = p[9]
            sp[2] = p[8] * sscale
            sp[3] = p[9] * sscale
            dv[0], dv[1], dv[2], dv[3] = tau0, tau1, u0, u1
            for i in range(sub):
                q0, q1, dq0, dq1 = _stick_substep(
                    q0, q1, dq0, dq1, i * h, h, smooth[row], sp, stuck, sdir, dv, drive
                )
        ta0, ta1, tb0, tb1, tc0, tc1 = u0, u1, u0, u1, u0, u1  # torque at s0, s0 + h/2, s0 + h
        for i in range(0 if stick or mujoco else sub):  # rigid or elastic
            if drive:  # sim.rk4_drive: the drive's torque at each stage's time
                s0 = i * h
                ta0 = _lag_torque(tau0, u0, s0, wc0, rt0)
                ta1 = _lag_torque(tau1, u1, s0, wc1, rt1)
                tb0 = _lag_torque(tau0, u0, s0 + hq, wc0, rt0)
                tb1 = _lag_torque(tau1, u1, s0 + hq, wc1, rt1)
                tc0 = _lag_torque(tau0, u0, s0 + h, wc0, rt0)
                tc1 = _lag_torque(tau1, u1, s0 + h, wc1, rt1)
            if elastic:  # hardware.rk4_elastic, the 8 states in the same order
                a10, a11, b10, b11 = _erhs(
                    q0, q1, dq0, dq1, th0, th1, dth0, dth1, ta0, ta1, p, ek, ed, jm
                )
                k2q0 = dq0 + hq * a10
                k2q1 = dq1 + hq * a11
                k2t0 = dth0 + hq * b10
                k2t1 = dth1 + hq * b11
                a20, a21, b20, b21 = _erhs(
                    q0 + hq * dq0, q1 + hq * dq1, k2q0, k2q1,
                    th0 + hq * dth0, th1 + hq * dth1, k2t0, k2t1, tb0, tb1, p, ek, ed, jm,
                )  # fmt: skip
                k3q0 = dq0 + hq * a20
                k3q1 = dq1 + hq * a21
                k3t0 = dth0 + hq * b20
                k3t1 = dth1 + hq * b21
                a30, a31, b30, b31 = _erhs(
                    q0 + hq * k2q0, q1 + hq * k2q1, k3q0, k3q1,
                    th0 + hq * k2t0, th1 + hq * k2t1, k3t0, k3t1, tb0, tb1, p, ek, ed, jm,
                )  # fmt: skip
                k4q0 = dq0 + h * a30
                k4q1 = dq1 + h * a31
                k4t0 = dth0 + h * b30
                k4t1 = dth1 + h * b31
                a40, a41, b40, b41 = _erhs(
                    q0 + h * k3q0, q1 + h * k3q1, k4q0, k4q1,
                    th0 + h * k3t0, th1 + h * k3t1, k4t0, k4t1, tc0, tc1, p, ek, ed, jm,
                )  # fmt: skip
                nq0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0)
                nq1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1)
                dq0 = dq0 + h6 * (((a10 + 2.0 * a20) + 2.0 * a30) + a40)
                dq1 = dq1 + h6 * (((a11 + 2.0 * a21) + 2.0 * a31) + a41)
                nt0 = th0 + h6 * (((dth0 + 2.0 * k2t0) + 2.0 * k3t0) + k4t0)
                nt1 = th1 + h6 * (((dth1 + 2.0 * k2t1) + 2.0 * k3t1) + k4t1)
                dth0 = dth0 + h6 * (((b10 + 2.0 * b20) + 2.0 * b30) + b40)
                dth1 = dth1 + h6 * (((b11 + 2.0 * b21) + 2.0 * b31) + b41)
                q0, q1, th0, th1 = nq0, nq1, nt0, nt1
                continue
            q0, q1, dq0, dq1 = _rk4_rigid(q0, q1, dq0, dq1, ta0, ta1, tb0, tb1, tc0, tc1, p, h)
        if drive:  # Drive.end_sample
            tau0 = _lag_torque(tau0, u0, ts, wc0, rt0)
            tau1 = _lag_torque(tau1, u1, ts, wc1, rt1)
        # the divergence test at t_{k+1} (sim._TruePlant.runaway): every state of the plant
        last = k + 1
        if mujoco:
            bad = False
            for i in range(mjbad.shape[0]):
                bad = bad or mjbad[i] > 0
            if bad:
                code = MUJOCO_RESET
                break
        if not (
            math.isfinite(q0) and math.isfinite(q1) and math.isfinite(dq0) and math.isfinite(dq1)
        ):
            code = NONFINITE_STATE
            break
        if elastic and not (
            math.isfinite(th0) and math.isfinite(th1) and math.isfinite(dth0)
            and math.isfinite(dth1)
        ):  # fmt: skip
            code = NONFINITE_MOTOR
            break
        if drive and not (math.isfinite(tau0) and math.isfinite(tau1)):
            code = NONFINITE_DRIVE
            break
        dqv = _outside(dq0, dq1, dq_max)
        if dqv != -1.0:
            code = DQ_MAX
            break
        if elastic:
            dqv = _outside(dth0, dth1, dq_max)
            if dqv != -1.0:
                code = MOTOR_DQ_MAX
                break
            dqv = _outside(th0 - q0, th1 - q1, e_max)
            if dqv != -1.0:
                code = TWIST
                break
        last = kk + 1
    return code, last, fallbacks, dqv


# ----------------------------------------------------------------------------- Python side
_SIG = types.float64(types.float64)
_COMPILED: dict[int, Any] = {}


def compiled_saturation(entry: satmod.Saturation) -> Any:
    """The scalar form of a registered saturation, compiled as a ``float64(float64)`` cfunc
    (cached on disk when its source file allows, else per process).

    Raises :class:`EngineUnsupported` if the entry has no scalar form or numba cannot
    compile it.
    """
    scalar = getattr(entry, "scalar", None)
    name = getattr(entry, "name", "?")
    if scalar is None:
        raise EngineUnsupported(f"saturation {name!r} has no scalar form to compile")
    key = id(scalar)
    hit = _COMPILED.get(key)
    if hit is not None and hit[0] is scalar:
        return hit[1]
    try:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # "cannot cache": retry without the disk cache
                fn = cfunc(_SIG, cache=True)(scalar)
        except Exception:
            fn = cfunc(_SIG, cache=False)(scalar)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise EngineUnsupported(
            f"saturation {name!r}: numba cannot compile its scalar form ({first})"
        ) from None
    _COMPILED[key] = (scalar, fn)
    return fn


#: The type of ``mj_step(const mjModel*, mjData*)`` as the kernel calls it: the two
#: pointers as integers (the same registers in the C ABI of every 64-bit platform numba runs
#: on), so that the kernel takes ``model._address`` / ``data._address`` as they are.
_MJ_SIG = types.void(types.intp, types.intp)


class _CFunction(WrapperAddressProtocol):
    """A C function at a run-time address as a numba first-class function of ``_MJ_SIG``.

    numba reads the address when it unboxes the argument, at each call of the kernel, so
    no address of this process is compiled into the kernel or its disk cache.
    """

    def __init__(self, address: int) -> None:
        self._address = int(address)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return _MJ_SIG


def _mj_nop(m, d):  # the kernel's mjstep when the plant is not MuJoCo (never called)
    pass


@lru_cache(maxsize=1)
def no_mujoco_step() -> Any:
    """A no-op of ``_MJ_SIG`` (a cfunc, cached on disk): needs no mujoco."""
    return cfunc(_MJ_SIG, cache=True)(_mj_nop)


@lru_cache(maxsize=1)
def mujoco_step() -> _CFunction:
    """MuJoCo's C ``mj_step`` as a first-class function of ``_MJ_SIG`` (imports mujoco)."""
    from scararepro.core.mujoco_plant import c_function_address

    return _CFunction(c_function_address("mj_step"))


@dataclass(frozen=True)
class Variants:
    """The registry entries one config selects, as :func:`check_supported` resolved them."""

    sat: satmod.Saturation
    adapt_sat: satmod.Saturation
    controller: ctl.ControllerKind
    robust: ctl.RobustLaw
    law_form: ctl.Choice
    loop: ctl.Choice

    @property
    def observer_code(self) -> int:
        code = self.controller.engine_code
        assert code is not None  # check_supported refuses None
        return code

    @property
    def robust_code(self) -> int:
        code = self.robust.engine_code
        assert code is not None
        return code


def _model_types(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic model classes inside a field annotation (unions, Annotated, Optional)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _model_types(a)]


@lru_cache(maxsize=4)
def _unknown_paths(known: frozenset[str]) -> tuple[tuple[str, ...], ...]:
    """Leaf key paths of the schema that ``known`` does not cover (computed once)."""
    out: list[tuple[str, ...]] = []

    def walk(model: type[BaseModel], path: tuple[str, ...]) -> None:
        for name, f in model.model_fields.items():
            p = (*path, name)
            key = ".".join(p)
            if any(key == k or key.startswith(k + ".") for k in known):
                continue
            subs = _model_types(f.annotation)
            if subs:
                for m in subs:
                    walk(m, p)
            elif p not in out:
                out.append(p)

    walk(TrialConfig, ())
    return tuple(out)


def _off_default(cfg: TrialConfig, path: tuple[str, ...]) -> tuple[bool, Any]:
    """``(True, value)`` if the key at ``path`` is present and differs from its default."""
    obj: Any = cfg
    for k in path[:-1]:
        obj = getattr(obj, k, None)
        if not isinstance(obj, BaseModel):
            return False, None
    field = type(obj).model_fields.get(path[-1])
    if field is None:
        return False, None
    value = getattr(obj, path[-1])
    return value != field.get_default(call_default_factory=True), value


def check_supported(cfg: TrialConfig) -> Variants:
    """Raise :class:`EngineUnsupported` (one line) if the kernel does not implement ``cfg``;
    else return the registry entries it selects.

    The one test of what the compiled engine runs, used by :func:`available`,
    :func:`prepare` and so :func:`run`. It compiles the saturations (once per process).
    """
    if cfg.plant.engine == "mujoco":
        from scararepro.core.mujoco_plant import missing

        why = missing()
        if why:
            raise EngineUnsupported(why)
    c = cfg.controller
    sat = satmod.SATURATIONS.get(cfg.saturation.kind)
    asat_name = cfg.saturation.kind if c.adaptation_signal == "saturation" else c.adaptation_signal
    asat = satmod.adaptation_saturation(cfg.saturation.kind, c.adaptation_signal)
    if not isinstance(sat, satmod.Saturation) or not isinstance(asat, satmod.Saturation):
        name = asat_name if isinstance(sat, satmod.Saturation) else cfg.saturation.kind
        raise EngineUnsupported(f"saturation {name!r} is not a registered Saturation entry")
    compiled_saturation(sat)
    compiled_saturation(asat)
    kind = ctl.CONTROLLERS.get(c.kind)
    if not isinstance(kind, ctl.ControllerKind) or kind.engine_code is None:
        raise EngineUnsupported(f"controller kind {c.kind!r} has no compiled observer")
    robust = ctl.ROBUST_LAWS.get(c.robust.kind)
    if robust is None or robust.engine_code is None:
        raise EngineUnsupported(f"robust kind {c.robust.kind!r} is not compiled")
    law, loop = ctl.LAW_FORMS.get(c.law_form), ctl.LOOPS.get(c.loop)
    if law is None or loop is None:
        raise EngineUnsupported(f"law_form {c.law_form!r} / loop {c.loop!r} is not compiled")
    for path, values in KNOWN_CHOICES.items():
        obj: Any = cfg
        for k in path:
            obj = getattr(obj, k)
        if obj not in values:
            raise EngineUnsupported(f"config key {'.'.join(path)} = {obj!r} is not implemented")
    if cfg.plant.effects:  # the added effects of plugins (hardware.EFFECTS) are Python code
        kinds = ", ".join(repr(e.kind) for e in cfg.plant.effects)
        raise EngineUnsupported(f"hardware effect {kinds} (plant.effects) is not compiled")
    for path in _unknown_paths(known_keys()):
        off, value = _off_default(cfg, path)
        if off:
            raise EngineUnsupported(f"config key {'.'.join(path)} = {value!r} is not implemented")
    return Variants(sat, asat, kind, robust, law, loop)


@dataclass
class _Prepared:
    fp: np.ndarray
    ip: np.ndarray
    arm: np.ndarray
    t: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    ddq_ref: np.ndarray
    noise: np.ndarray
    fault: np.ndarray
    cen: np.ndarray
    chi_cen: np.ndarray
    w1: np.ndarray
    c: np.ndarray
    sat: Any
    asat: Any
    mj: _MujocoPlant

    def args(self, ser: np.ndarray) -> tuple:
        """The kernel's arguments, writing the series into ``ser``.

        With the MuJoCo plant the kernel steps ``self.mj``'s data in place: call it once
        per :func:`prepare`.
        """
        mj = self.mj
        return (
            self.fp, self.ip, self.arm, self.t, self.q_ref, self.dq_ref, self.ddq_ref,
            self.noise, self.fault, self.cen, self.chi_cen, self.w1, self.c, self.sat,
            self.asat, mj.step, mj.addr, mj.qpos, mj.qvel, mj.ctrl, mj.bad, ser,
        )  # fmt: skip


@dataclass
class _MujocoPlant:
    """The kernel's MuJoCo arguments; ``keep`` holds the objects the addresses point into."""

    step: Any
    addr: np.ndarray  # int64 (model before, model after the payload change, data)
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    bad: np.ndarray  # MujocoArm.bad_values (int32)
    keep: tuple = ()


def _no_mujoco() -> _MujocoPlant:
    return _MujocoPlant(
        no_mujoco_step(), np.zeros(3, dtype=np.int64), _EMPTY1, _EMPTY1, _EMPTY1, _NO_BAD
    )


def _mujoco_plant(cfg: TrialConfig, q0: np.ndarray, dq0: np.ndarray) -> _MujocoPlant:
    """The MuJoCo arm of ``cfg`` (:func:`scenario.mujoco_arm`, as ``sim._TruePlant``), at
    ``(q0, dq0)``, and the model after the payload change (:meth:`MujocoArm.model_for`)."""
    from scararepro.core.scenario import mujoco_arm, mujoco_params

    pay = cfg.plant.payload
    mj = mujoco_arm(cfg, plant_params(cfg, pay.mass))
    mj.reset(q0, dq0)
    after = mj.model
    if pay.change is not None:
        after = mj.model_for(mujoco_params(plant_params(cfg, pay.change.mass)))
    d = mj.data
    addr = np.array([mj.model._address, after._address, d._address], dtype=np.int64)
    return _MujocoPlant(mujoco_step(), addr, d.qpos, d.qvel, d.ctrl, mj.bad_values, (mj, after))


def _arm_row(p) -> list[float]:
    return [float(getattr(p, f)) for f in ARM_FIELDS]


_EMPTY2 = np.zeros((0, 2))
#: ``mjbad`` when the plant is not MuJoCo: strided like MujocoArm.bad_values (a field of
#: MuJoCo's warning structs), so that the kernel keeps one compiled signature.
_NO_BAD = np.zeros(4, dtype=np.int32)[::2]
_EMPTY4 = np.zeros((0, 4))
_EMPTY1 = np.zeros(0)
_NO_FAULT = np.zeros(0, dtype=np.int8)


def _pack_observer(code: int, obs, fp: np.ndarray, ip: np.ndarray) -> tuple[np.ndarray, ...]:
    """Observer structure into ``fp``/``ip``; returns ``(cen, chi_cen, w1, c)``."""
    if code == OBS_NONE:
        return _EMPTY4, _EMPTY2, _EMPTY4, _EMPTY1
    if code == OBS_GRNN:
        ip[I_DIAG] = int(obs.cfg.input_coupling == "diagonal")
        fp[F_SPREAD] = obs.cfg.spread
        fp[F_INOFF : F_INOFF + 4] = obs.origin
        fp[F_INSCALE : F_INSCALE + 4] = obs.scale
        fp[F_CHIOFF : F_CHIOFF + 2] = obs.chi_origin
        fp[F_CHISCALE : F_CHISCALE + 2] = obs.chi_scale
        cen = np.ascontiguousarray(obs.centres, dtype=np.float64)
        chi_cen = np.ascontiguousarray(obs.chi_centres, dtype=np.float64)
        return cen, chi_cen, _EMPTY4, _EMPTY1
    if code == OBS_MLP:
        fp[F_HGAIN] = obs.cfg.hidden_gain
        fp[F_FSCALE] = obs.feature_scale
        fp[F_INOFF : F_INOFF + 4] = obs.mid
        fp[F_INSCALE : F_INSCALE + 4] = obs.half
        w1 = np.ascontiguousarray(obs.w1, dtype=np.float64)
        cb = np.ascontiguousarray(obs.c, dtype=np.float64)
        return _EMPTY4, _EMPTY2, w1, cb
    raise EngineUnsupported(f"observer engine code {code} is not a branch of the kernel")


def prepare(cfg: TrialConfig) -> _Prepared:
    """Everything the kernel needs for ``cfg``, built with the reference's own code.

    Raises :class:`EngineUnsupported` via :func:`check_supported`.
    """
    v = check_supported(cfg)
    why = plant_problem(cfg)
    if why:  # as the reference loop
        raise ValueError(why)
    c, tm, pc = cfg.controller, cfg.timing, cfg.plant
    t, q_ref, dq_ref, ddq_ref, lo, hi = reference_arrays(cfg)
    k_total = len(t) - 1
    smc = ctl.SMC(c, cfg.saturation.kind, lo, hi, reference=np.hstack([q_ref, dq_ref]))
    fp = np.zeros(NF)
    ip = np.zeros(NI, dtype=np.int64)
    fp[F_TS] = tm.Ts
    fp[F_H] = tm.Ts / tm.substeps
    fp[F_ALPHA : F_ALPHA + 2] = smc.alpha
    fp[F_XI : F_XI + 2] = smc.xi
    g = c.gains
    fp[F_B1], fp[F_B2], fp[F_B3], fp[F_B4] = g.b1, g.b2, g.b3, g.b4
    pay = pc.payload
    fp[F_TCHANGE] = pay.change.time if pay.change is not None else np.inf
    fp[F_UMAX] = pc.u_max if pc.u_max is not None else np.inf
    fp[F_DQMAX] = pc.dq_max
    fp[F_EMAX] = pc.e_max
    fp[F_WMAX] = pc.w_max
    fp[F_QSTD], fp[F_DQSTD] = pc.noise.q_std, pc.noise.dq_std
    fp[F_QSTEP], fp[F_DQSTEP] = pc.quantisation.q_step, pc.quantisation.dq_step
    fp[F_Q0 : F_Q0 + 2] = q_ref[0] + np.asarray(cfg.trajectory.initial_error)
    fp[F_DQ0 : F_DQ0 + 2] = dq_ref[0] + np.asarray(cfg.trajectory.initial_velocity_error)
    fp[F_DETMIN] = ctl.LOOP_DET_MIN
    ip[I_K] = k_total
    ip[I_SUB] = tm.substeps
    ip[I_SAT] = v.sat.code
    ip[I_ASAT] = v.adapt_sat.code
    ip[I_LAW] = v.law_form.engine_code
    ip[I_LOOP] = v.loop.engine_code
    ip[I_UMAX] = int(pc.u_max is not None)
    noisy = pc.noise.q_std > 0.0 or pc.noise.dq_std > 0.0
    ip[I_NOISE] = int(noisy)
    noise = np.random.default_rng(tm.seed).standard_normal((k_total + 1, 4)) if noisy else _EMPTY4
    fault = _NO_FAULT
    if cfg.faults.rate > 0.0:
        faulty = fault_mask(cfg, k_total + 1)
        fault = faulty.astype(np.int8) if faulty.any() else _NO_FAULT
    ip[I_STALE] = int(cfg.faults.target == "measurement")
    ip[I_DCMD], ip[I_DMEAS] = pc.delay.command, pc.delay.measurement
    ip[I_VDIFF] = int(pc.velocity.estimate == "difference")
    fp[F_VBETA] = hw.lowpass_gain(pc.velocity.cutoff, tm.Ts)
    on_mujoco = pc.engine == "mujoco"
    # on MuJoCo the drive's lag is its filter actuator and the drive itself ideal (as sim)
    drv = hw.make_drive(type(pc.actuator)() if on_mujoco else pc.actuator)
    ip[I_DRIVE] = int(not drv.ideal)
    ip[I_MUJOCO] = int(on_mujoco)
    el = pc.elasticity
    if not el.is_off():
        ip[I_ELASTIC] = 2 if el.measure == "motor" else 1
        fp[F_EK : F_EK + 2] = el.stiffness
        fp[F_ED : F_ED + 2] = el.damping
        fp[F_EJM : F_EJM + 2] = el.motor_inertia
    stick = pc.friction.stick
    if (
        stick is not None and not on_mujoco
    ):  # hardware.stick_params: f_c from the true plant's row of arm
        ip[I_STICK] = 1
        fp[F_SSCALE] = stick.static_scale
        fp[F_SVS] = stick.stribeck_velocity
    fp[F_WC : F_WC + 2] = drv.wc
    fp[F_RATE : F_RATE + 2] = drv.rate
    rb = c.robust
    ip[I_ROBUST] = v.robust_code
    fp[F_RSIGMA], fp[F_RNU], fp[F_RD0] = rb.sigma, rb.nu, rb.d0
    fp[F_RBOUND] = rb.bound if rb.bound is not None else np.inf
    ip[I_OBS] = v.observer_code
    cen, chi_cen, w1, cb = _pack_observer(ip[I_OBS], smc.observer, fp, ip)
    arm = _arm_matrix(cfg)
    mj = _mujoco_plant(cfg, fp[F_Q0 : F_Q0 + 2], fp[F_DQ0 : F_DQ0 + 2]) if on_mujoco else None
    return _Prepared(
        fp, ip, arm, t, q_ref, dq_ref, ddq_ref, noise, fault, cen, chi_cen, w1, cb,
        compiled_saturation(v.sat), compiled_saturation(v.adapt_sat),
        mj if mj is not None else _no_mujoco(),
    )  # fmt: skip


def _arm_matrix(cfg: TrialConfig) -> np.ndarray:
    """Rows: the controller's nominal model, the true plant before and after the change."""
    pay = cfg.plant.payload
    p_before = plant_params(cfg, pay.mass)
    p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    model = ctl.nominal_model(cfg.controller)
    return np.array([_arm_row(model), _arm_row(p_before), _arm_row(p_after)])


def _status(cfg: TrialConfig, t: np.ndarray, code: int, last: int, value: float):
    """``(status, diverged_at, reason)`` with the reference's strings."""
    if code == OK:
        return "ok", None, None
    when = float(t[last - 1]) if code in sc.AT_SAMPLE else float(t[last])
    return "diverged", when, sc.divergence_reason(code, value, cfg)


def _result(cfg, pr: _Prepared, ser, code, last, fb, dqv) -> SimResult:
    status, when, reason = _status(cfg, pr.t, code, last, dqv)
    s = ser[:last]
    return SimResult(
        t=pr.t[:last], q=s[:, 0:2], dq=s[:, 2:4], q_ref=pr.q_ref[:last],
        dq_ref=pr.dq_ref[:last], e=s[:, 4:6], r=s[:, 6:8], u=s[:, 8:10],
        delta_hat=s[:, 10:12], w_norms=s[:, 12:14], links=cfg.plant.link_lengths,
        status=status, diverged_at=when, reason=reason, loop_fallbacks=int(fb),
        extra={"engine": "numba"},
    )  # fmt: skip


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Compiled equivalent of :func:`scararepro.core.sim.simulate` (same result, ~100x faster).

    Raises :class:`EngineUnsupported` for options the kernel does not implement.
    ``progress``, if given, is called once as ``progress(K, K)`` at the end.
    """
    pr = prepare(cfg)
    ser = np.empty((len(pr.t), NCOL))
    code, last, fb, dqv = _run(*pr.args(ser))
    if progress is not None:
        progress(len(pr.t) - 1, len(pr.t) - 1)
    return _result(cfg, pr, ser, code, last, fb, dqv)


_WARM: dict[str, float] = {}


def warmup() -> float:
    """Compile (or load from numba's on-disk cache) the kernel; seconds it took.

    The first call in a fresh checkout compiles (~5-10 s); later processes load the cache
    in well under a second. Calls after the first in a process return 0.
    """
    if "single" in _WARM:
        return 0.0
    t0 = time.perf_counter()
    simulate(TrialConfig(name="warmup", timing={"T": 0.002, "Ts": 0.001}))
    _WARM["single"] = time.perf_counter() - t0
    return _WARM["single"]


def available(cfg: TrialConfig) -> bool:
    """Whether the compiled engine can run ``cfg`` (:func:`check_supported` passes)."""
    return unsupported_reason(cfg) is None


def unsupported_reason(cfg: TrialConfig) -> str | None:
    """Why the compiled engine cannot run ``cfg`` (one line), or None if it can."""
    try:
        check_supported(cfg)
    except EngineUnsupported as exc:
        return str(exc)
    return None
