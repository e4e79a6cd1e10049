"""The compiled reference loop in named stages: one ``@njit`` function per stage of
:func:`scararepro.core.sim.simulate`, and :func:`run_trial`, the sample loop that calls
them in the reference loop's order.

A trial comes in as the named groups of :mod:`scararepro.core.kernel_groups` (a
:class:`~scararepro.core.kernel_groups.Trial`, built by
:func:`scararepro.core.engine.prepare`); its state is a
:class:`~scararepro.core.kernel_groups.State`: three numpy records with named fields (the
plant's, the sensor's, the controller's scalars) and the work arrays, updated in place. The
stages, in the order of a sample ``k``:

=====================================  ====================================  =======================
stage                                  what it does                          reference
=====================================  ====================================  =======================
:func:`sense`                          the state the encoder reads, delayed  ``_TruePlant.sensed``,
                                                                             ``hardware.DelayLine``
:func:`measure`                        noise, quantisation, velocity         ``sim._measure``
                                       estimate; a stale-measurement fault
:func:`law_command`                    errors (eqs. 5-6), law (eq. 13)       ``SMC.step``
:func:`features`, :func:`terms`        the observer's delta^ = a + B u       ``*Observer.terms``
:func:`close_loop`                     the algebraic loop u <-> delta^       ``SMC.step``
:func:`adapt`                          weight laws (eqs. 29-30), robust      ``controllers.adapt``
                                       terms, the MLP's hidden layer
:func:`command`, :func:`delay_command` u_max, a lost command; the delay      ``sim.simulate``
:func:`record`, :func:`sample_check`   one row of the series; the            ``sim._at_sample``
                                       divergence test at t_k
:func:`advance_smooth`,                the true plant over one sample:       ``_TruePlant.advance``
:func:`advance_stick`,                 rigid or elastic, stick-slip,
:func:`advance_mujoco`,                MuJoCo; the drive
:func:`end_sample`
:func:`plant_check`                    divergence test at t_{k+1}            ``_TruePlant.runaway``
=====================================  ====================================  =======================

Everything compiled is in this one file on purpose: numba's disk cache (``cache=True``)
revalidates a function against its own source file only, so a stage in another module
could change without :func:`run_trial`'s cached machine code noticing (the functions
compiled from :mod:`~scararepro.core.hardware` and :mod:`~scararepro.core.scenario`,
``_lag_torque``, ``_stribeck``, ``_outside``, are the exception: clear ``__pycache__``
after editing one of those). A stage takes the arrays it uses, hoisted once in
:func:`run_trial`, never a group of arrays: numba reference-counts each array taken out of
a tuple at every call (a ``Trial`` passed to each stage ran at 3x the C loop; ``make
bench``). A new stage or hardware effect goes here (a function, called from
:func:`run_trial`) with its numbers in a group of :mod:`~scararepro.core.kernel_groups`
(docs/extending.md).

The arithmetic is the reference's, operation by operation and in the same order, as scalar
code (the two differ only in the summation order inside numpy's matmul / einsum, and in
LAPACK's FMA: see :mod:`scararepro.core.engine`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from scararepro.core import hardware as hw
from scararepro.core import scenario as sc
from scararepro.core.kernel_groups import ArmRow

#: The kernel's observer branches; ``ControllerKind.engine_code`` names one of them.
OBS_NONE, OBS_GRNN, OBS_MLP = 0, 1, 2
#: The kernel's robust-adaptation branches; ``RobustLaw.engine_code`` names one of them.
R_NONE, R_SIGMA, R_EMOD, R_DEADZONE, R_PROJECTION = 0, 1, 2, 3, 4
#: The kernel's law forms and loop closures; ``LAW_FORMS[...]`` / ``LOOPS[...].engine_code``.
LAW_PAPER, LAW_TEXTBOOK = 0, 1
LOOP_SOLVE, LOOP_PREVIOUS = 0, 1
#: The true plants of :func:`advance` (``Plant.kind``), as ``sim._TruePlant.kind``.
PLANT_RIGID, PLANT_ELASTIC, PLANT_STICK, PLANT_MUJOCO = 0, 1, 2, 3

#: The fields of an arm parameter row (kernel_groups.ArmRow: ``Law.model``, ``Plant.rows``).
ARM_FIELDS = ArmRow._fields

#: Series columns written by :func:`record`, in order.
KERNEL_COLUMNS = (
    "q1", "q2", "dq1", "dq2", "e1", "e2", "r1", "r2", "u1", "u2",
    "delta_hat1", "delta_hat2", "w_norm_a", "w_norm_b",
)  # fmt: skip
NCOL = len(KERNEL_COLUMNS)

#: Status codes: :mod:`scararepro.core.scenario`'s, shared with the reference.
OK, NONFINITE_U, NONFINITE_STATE, DQ_MAX = sc.OK, sc.NONFINITE_U, sc.NONFINITE_STATE, sc.DQ_MAX
E_RANGE, W_RANGE, NONFINITE_VEL = sc.E_RANGE, sc.W_RANGE, sc.NONFINITE_VEL
NONFINITE_MOTOR, NONFINITE_DRIVE = sc.NONFINITE_MOTOR, sc.NONFINITE_DRIVE
MOTOR_DQ_MAX, TWIST, MUJOCO_RESET = sc.MOTOR_DQ_MAX, sc.TWIST, sc.MUJOCO_RESET


# ----------------------------------------------------------------------------- numerics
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


# ----------------------------------------------------------------------------- state
@njit(cache=True)
def initial_state(tr, st):
    """The state at k = 0, in place: the plant at the reference's start (springs relaxed,
    drive torque zero, stick state as hardware.initial_stick_state), the delay lines full
    of the initial state / of zeros, the velocity estimator as if it had been running, the
    weights zero (the MLP's hidden layer at its initial values)."""
    q0, q1 = tr.ref.q0
    dq0, dq1 = tr.ref.dq0
    ts = tr.timing.ts
    a = st.arm[0]
    a.q0, a.q1, a.dq0, a.dq1 = q0, q1, dq0, dq1
    a.th0, a.th1, a.dth0, a.dth1 = q0, q1, dq0, dq1
    a.tau0, a.tau1 = 0.0, 0.0
    s = st.sense[0]
    s.qm0, s.qm1, s.dqm0, s.dqm1 = q0, q1, dq0, dq1
    s.vq0, s.vq1, s.vy0, s.vy1 = q0 - ts * dq0, q1 - ts * dq1, dq0, dq1
    s.gap, s.at, s.taken = 1, 0, 0
    c = st.control[0]
    c.up0, c.up1, c.uh0, c.uh1 = 0.0, 0.0, 0.0, 0.0
    c.at, c.fallbacks = 0, 0
    for j in range(st.sline.shape[0]):
        st.sline[j, 0], st.sline[j, 1], st.sline[j, 2], st.sline[j, 3] = q0, q1, dq0, dq1
    st.cline[:] = 0.0
    st.wa[:] = 0.0
    st.wb[:] = 0.0
    st.w1[:] = tr.net.w1
    st.cb[:] = tr.net.c
    st.stuck[0], st.stuck[1] = dq0 == 0.0, dq1 == 0.0
    st.sdir[0], st.sdir[1] = _sign(dq0), _sign(dq1)
    st.sp[4] = tr.stick.stribeck_velocity
    st.dv[4], st.dv[5] = tr.drive.wc
    st.dv[6], st.dv[7] = tr.drive.rate


# ----------------------------------------------------------------------------- 0-1 sense
@njit(cache=True)
def sense(arm, at_motor, delay, line, ss):
    """The state that reaches the controller at this sample: the link (or an elastic
    joint's motor) as sensed ``Sensing.delay`` samples ago (hardware.DelayLine)."""
    if at_motor:  # the encoder reads the motor
        s0, s1, s2, s3 = arm.th0, arm.th1, arm.dth0, arm.dth1
    else:
        s0, s1, s2, s3 = arm.q0, arm.q1, arm.dq0, arm.dq1
    if delay > 0:
        i = ss.at
        o0, o1, o2, o3 = line[i, 0], line[i, 1], line[i, 2], line[i, 3]
        line[i, 0], line[i, 1], line[i, 2], line[i, 3] = s0, s1, s2, s3
        ss.at = (i + 1) % delay
        s0, s1, s2, s3 = o0, o1, o2, o3
    return s0, s1, s2, s3


@njit(cache=True)
def _quantise(x, step):
    return np.rint(x / step) * step if step > 0.0 else x


@njit(cache=True)
def measure(s0, s1, s2, s3, sg, ss, stale, ts):
    """The measurement the controller holds (``qm``, ``dqm`` of ``ss``): the sensed state
    with noise and quantisation, the velocity from the received angles if so configured;
    a stale-measurement fault keeps the last one received."""
    if not stale:
        _take(s0, s1, s2, s3, sg, ss, ts)
    elif sg.difference:  # no angle received at this sample
        ss.gap += 1


@njit(cache=True)
def _take(s0, s1, s2, s3, sg, ss, ts):
    """A measurement taken: noise, quantisation, the velocity estimate (into ``ss``)."""
    qm0, qm1, dqm0, dqm1 = s0, s1, s2, s3
    if sg.noisy:
        n = ss.taken
        qm0 = qm0 + sg.q_std * sg.noise[n, 0]
        qm1 = qm1 + sg.q_std * sg.noise[n, 1]
        dqm0 = dqm0 + sg.dq_std * sg.noise[n, 2]
        dqm1 = dqm1 + sg.dq_std * sg.noise[n, 3]
    ss.taken += 1
    qm0, qm1 = _quantise(qm0, sg.q_step), _quantise(qm1, sg.q_step)
    dqm0, dqm1 = _quantise(dqm0, sg.dq_step), _quantise(dqm1, sg.dq_step)
    if sg.difference:  # the filtered backward difference over the gap since the last angle
        x0 = (qm0 - ss.vq0) / (ss.gap * ts)
        x1 = (qm1 - ss.vq1) / (ss.gap * ts)
        ss.vy0 = ss.vy0 + sg.beta * (x0 - ss.vy0)
        ss.vy1 = ss.vy1 + sg.beta * (x1 - ss.vy1)
        ss.vq0, ss.vq1 = qm0, qm1
        ss.gap = 1
        dqm0, dqm1 = ss.vy0, ss.vy1
    ss.qm0, ss.qm1, ss.dqm0, ss.dqm1 = qm0, qm1, dqm0, dqm1


# ----------------------------------------------------------------------------- 2-3 control
@njit(cache=True)
def law_command(qr0, qr1, dqr0, dqr1, ddqr0, ddqr1, law, ss, sat):
    """Errors (eqs. 5-6) and the law (eq. 13) on the nominal model, before the observer:
    ``(e0, e1, r0, r1, v0, v1, m00, m01, m11)``, ``u = v - M delta^``."""
    e0 = ss.qm0 - qr0
    e1 = ss.qm1 - qr1
    de0 = ss.dqm0 - dqr0
    de1 = ss.dqm1 - dqr1
    (al0, al1), (xi0, xi1), b1, b2 = law.alpha, law.xi, law.b1, law.b2
    r0 = de0 + al0 * e0
    r1 = de1 + al1 * e1
    acc0 = ddqr0 - b1 * sat(b2 * r0) - xi0 * _sign(r0)
    acc1 = ddqr1 - b1 * sat(b2 * r1) - xi1 * _sign(r1)
    if law.textbook:
        acc0 = acc0 - al0 * de0
        acc1 = acc1 - al1 * de1
    m00, m01, m11 = _mass(ss.qm1, law.model)
    n0, n1 = _bias(ss.qm1, ss.dqm0, ss.dqm1, law.model)
    v0 = n0 + (m00 * acc0 + m01 * acc1)
    v1 = n1 + (m01 * acc0 + m11 * acc1)
    return e0, e1, r0, r1, v0, v1, m00, m01, m11


@njit(cache=True)
def _tanh_layer(x, w1, cb, fs, psi, chi):
    """The MLP's features: the scaled tanh of its hidden layer (one per row of ``w1``)."""
    for j in range(w1.shape[0]):
        pre = w1[j, 0] * x[0] + w1[j, 1] * x[1] + w1[j, 2] * x[2] + w1[j, 3] * x[3]
        psi[j] = math.tanh(pre + cb[j]) * fs
        chi[j] = psi[j]


@njit(cache=True, inline="always")
def features(obs, ss, cen, chi_cen, x, xc, psi, chi, w1, cb):
    """The observer's features of the measured state into ``psi``, ``chi``: eq. (19) for the
    GRNN, the scaled tanh layer for the MLP; ``x`` keeps the scaled input.

    Without branches: an observer's arrays are empty when it is not the one configured (no
    GRNN centres for the MLP, no hidden layer for the GRNN), so the other's steps do nothing,
    and numba's reference-count pruning can drop the arrays' incref / decref pairs (a branch
    per kind here cost ~8 atomic pairs per sample)."""
    off, sc_ = obs.in_off, obs.in_scale
    x[0] = (ss.qm0 - off[0]) / sc_[0]
    x[1] = (ss.qm1 - off[1]) / sc_[1]
    x[2] = (ss.dqm0 - off[2]) / sc_[2]
    x[3] = (ss.dqm1 - off[3]) / sc_[3]
    xc[0] = (ss.qm0 - obs.chi_off[0]) / obs.chi_scale[0]
    xc[1] = (ss.qm1 - obs.chi_off[1]) / obs.chi_scale[1]
    _norm_gauss(x, cen, obs.spread, psi)
    _norm_gauss(xc, chi_cen, obs.spread, chi)
    _tanh_layer(x, w1, cb, obs.feature_scale, psi, chi)


@njit(cache=True)
def terms(diagonal, wa, wb, psi, chi):
    """The observer's ``delta^ = a + B u``: ``(a0, a1, b00, b01, b10, b11)``; B diagonal
    for the GRNN's diagonal input coupling."""
    a0 = a1 = b00 = b01 = b10 = b11 = 0.0
    for j in range(wa.shape[0]):
        a0 += wa[j, 0] * psi[j]
        a1 += wa[j, 1] * psi[j]
    for j in range(wb.shape[0]):
        c = chi[j]
        b00 += c * wb[j, 0, 0]
        b01 += c * wb[j, 0, 1]
        b10 += c * wb[j, 1, 0]
        b11 += c * wb[j, 1, 1]
    if diagonal:
        b01 = 0.0
        b10 = 0.0
    return a0, a1, b00, b01, b10, b11


@njit(cache=True)
def close_loop(law, m00, m01, m11, v0, v1, a0, a1, b00, b01, b10, b11, cs):
    """The algebraic loop ``u = v - M delta^(u)``: solved for ``u`` (loop solve, unless
    ill-conditioned), else ``delta^`` with the previous ``u``. Returns ``(u0, u1, dh0, dh1)``."""
    if law.solve:
        k00 = 1.0 + (m00 * b00 + m01 * b10)
        k01 = 0.0 + (m00 * b01 + m01 * b11)
        k10 = 0.0 + (m01 * b00 + m11 * b10)
        k11 = 1.0 + (m01 * b01 + m11 * b11)
        det = k00 * k11 - k01 * k10
        if abs(det) >= law.det_min:
            rh0 = v0 - (m00 * a0 + m01 * a1)
            rh1 = v1 - (m01 * a0 + m11 * a1)
            u0 = (k11 * rh0 - k01 * rh1) / det
            u1 = (-k10 * rh0 + k00 * rh1) / det
            return u0, u1, a0 + (b00 * u0 + b01 * u1), a1 + (b10 * u0 + b11 * u1)
        cs.fallbacks += 1
    up0, up1 = cs.up0, cs.up1
    dh0 = a0 + (b00 * up0 + b01 * up1)
    dh1 = a1 + (b10 * up0 + b11 * up1)
    return v0 - (m00 * dh0 + m01 * dh1), v1 - (m01 * dh0 + m11 * dh1), dh0, dh1


# ----------------------------------------------------------------------------- 3 adapt
@njit(cache=True)
def _mlp_error(n, wa, wb, dh, s0, s1, u0, u1):
    """The MLP's output error backpropagated to its ``n`` hidden units, into ``dh`` (with
    the weights before this sample's update)."""
    for j in range(n):
        dh[j] = (wa[j, 0] * s0 + wa[j, 1] * s1) + (
            wb[j, 0, 0] * s0 * u0
            + wb[j, 0, 1] * s0 * u1
            + wb[j, 1, 0] * s1 * u0
            + wb[j, 1, 1] * s1 * u1
        )


@njit(cache=True)
def _leak(ad, s0, s1):
    """The robust leakage of W_MN and W_M at this sample: ``(leak_a, leak_b)``."""
    if ad.robust == R_SIGMA:
        return ad.g3 * ad.sigma, ad.g4 * ad.sigma
    if ad.robust == R_EMOD:
        ns = math.sqrt(s0 * s0 + s1 * s1)
        return ad.g3 * ad.nu * ns, ad.g4 * ad.nu * ns
    return 0.0, 0.0


@njit(cache=True)
def _step_weights(on, ad, offdiag, s0, s1, u0, u1, wa, wb, psi, chi):
    """W_MN += g3 psi s^T, W_M += g4 chi s u^T (eqs. 29-30), with the robust leakage; no
    step unless ``on``."""
    g3, g4 = ad.g3, ad.g4
    leak_a, leak_b = _leak(ad, s0, s1)
    leaky = ad.robust == R_SIGMA or ad.robust == R_EMOD
    for j in range(wa.shape[0] if on else 0):
        st0 = g3 * (psi[j] * s0)
        st1 = g3 * (psi[j] * s1)
        if leaky:
            wa[j, 0] += st0 - leak_a * wa[j, 0]
            wa[j, 1] += st1 - leak_a * wa[j, 1]
        else:
            wa[j, 0] += st0
            wa[j, 1] += st1
    for j in range(wb.shape[0] if on else 0):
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


@njit(cache=True)
def _step_hidden(n, gh, fs, psi, dh, x, w1, cb):
    """The MLP's hidden layer (its first ``n`` units): plain backpropagation of ``dh``
    through the tanh."""
    for j in range(n):
        th = psi[j] / fs  # the unscaled tanh, as the reference recovers it
        g = gh * dh[j] * fs * (1.0 - th * th)
        for i in range(4):
            w1[j, i] += g * x[i]
        cb[j] += g


@njit(cache=True)
def _project2(w, bound, on):
    """``_project`` of a (N, 2) array in its flat order, if ``on``."""
    n2 = 0.0
    for j in range(w.shape[0] if on else 0):
        n2 += w[j, 0] * w[j, 0]
        n2 += w[j, 1] * w[j, 1]
    n = math.sqrt(n2)
    if on and n > bound:
        f = bound / n
        for j in range(w.shape[0]):
            w[j, 0] *= f
            w[j, 1] *= f


@njit(cache=True)
def _project3(w, bound, on):
    """``_project`` of a (M, 2, 2) array in its flat order, if ``on``."""
    n2 = 0.0
    for j in range(w.shape[0] if on else 0):
        for i in range(2):
            n2 += w[j, i, 0] * w[j, i, 0]
            n2 += w[j, i, 1] * w[j, i, 1]
    n = math.sqrt(n2)
    if on and n > bound:
        f = bound / n
        for j in range(w.shape[0]):
            for i in range(2):
                w[j, i, 0] *= f
                w[j, i, 1] *= f


@njit(cache=True, inline="always")
def adapt(r0, r1, u0, u1, b2, ad, obs, net, asat):
    """The weight laws (eqs. 29-30, forward Euler) with the unclipped ``u`` and the robust
    modification of config.RobustAdaptation (controllers.adapt); ``net`` the weights and
    features ``(wa, wb, psi, chi, dh, x, w1, cb)``. Each step runs over a count that is 0
    where it does not apply (no branch on the arrays: see :func:`features`)."""
    wa, wb, psi, chi, dh, x, w1, cb = net
    s0 = asat(b2 * r0)
    s1 = asat(b2 * r1)
    on = not (ad.robust == R_DEADZONE and abs(r0) < ad.d0 and abs(r1) < ad.d0)
    mlp = obs.kind == OBS_MLP
    _mlp_error(dh.shape[0] if on and mlp else 0, wa, wb, dh, s0, s1, u0, u1)
    offdiag = not (obs.diagonal and obs.kind == OBS_GRNN)
    _step_weights(on, ad, offdiag, s0, s1, u0, u1, wa, wb, psi, chi)
    project = on and ad.robust == R_PROJECTION
    _project2(wa, ad.bound, project)
    _project3(wb, ad.bound, project)
    nh = w1.shape[0] if on and mlp and obs.hidden_gain > 0.0 else 0
    _step_hidden(nh, ad.gh, obs.feature_scale, psi, dh, x, w1, cb)


# ----------------------------------------------------------------------------- command, record
@njit(cache=True)
def _clip(u, u_max):
    if u > u_max:
        return u_max
    if u < -u_max:
        return -u_max
    return u


@njit(cache=True)
def command(u0, u1, cmd, lost, cs):
    """The command sent at this sample: ``u_max`` applied, a lost command replaced by the
    last one sent (the drive keeps it). Remembers the unclipped ``u`` for the loop."""
    cs.up0, cs.up1 = u0, u1
    if cmd.clip:
        u0, u1 = _clip(u0, cmd.u_max), _clip(u1, cmd.u_max)
    if lost:
        u0, u1 = cs.uh0, cs.uh1
    cs.uh0, cs.uh1 = u0, u1
    return u0, u1


@njit(cache=True)
def delay_command(u0, u1, delay, line, cs):
    """The command that reaches the drive: the one sent ``Command.delay`` samples ago."""
    if delay == 0:
        return u0, u1
    i = cs.at
    a0, a1 = line[i, 0], line[i, 1]
    line[i, 0], line[i, 1] = u0, u1
    cs.at = (i + 1) % delay
    return a0, a1


@njit(cache=True)
def record(ser, k, arm, e0, e1, r0, r1, u0, u1, dh0, dh1, wa, wb):
    """Row ``k`` of the series (:data:`KERNEL_COLUMNS`): the true state, errors, command,
    estimate and the two weight norms."""
    na2 = 0.0
    for j in range(wa.shape[0]):
        na2 += wa[j, 0] * wa[j, 0] + wa[j, 1] * wa[j, 1]
    nb2 = 0.0
    for j in range(wb.shape[0]):
        for i in range(2):
            nb2 += wb[j, i, 0] * wb[j, i, 0] + wb[j, i, 1] * wb[j, i, 1]
    ser[k, 0], ser[k, 1], ser[k, 2], ser[k, 3] = arm.q0, arm.q1, arm.dq0, arm.dq1
    ser[k, 4], ser[k, 5], ser[k, 6], ser[k, 7] = e0, e1, r0, r1
    ser[k, 8], ser[k, 9], ser[k, 10], ser[k, 11] = u0, u1, dh0, dh1
    ser[k, 12] = math.sqrt(na2)
    ser[k, 13] = math.sqrt(nb2)


@njit(cache=True)
def _finite(a, b):
    return math.isfinite(a) and math.isfinite(b)


@njit(cache=True)
def sample_check(ser, k, lim, difference, ss):
    """The divergence test at t_k (sim._at_sample) on row ``k``: ``(code, value)``, OK if
    all pass."""
    if not _finite(ser[k, 8], ser[k, 9]):
        return NONFINITE_U, 0.0
    v = _outside(ser[k, 4], ser[k, 5], lim.e_max)
    if v != -1.0:
        return E_RANGE, v
    v = _outside(ser[k, 12], ser[k, 13], lim.w_max)
    if v != -1.0:
        return W_RANGE, v
    if difference and not (_finite(ss.vy0, ss.vy1) and _finite(ss.vq0, ss.vq1)):
        return NONFINITE_VEL, v
    return OK, v


# ----------------------------------------------------------------------------- 5 plant
@njit(cache=True)
def _drive_torques(tau0, tau1, u0, u1, s0, h, drv):
    """The drive's torque at a step's start, middle and end (sim.rk4_drive): six values."""
    hq = 0.5 * h
    (wc0, wc1), (rt0, rt1) = drv.wc, drv.rate
    ta0 = _lag_torque(tau0, u0, s0, wc0, rt0)
    ta1 = _lag_torque(tau1, u1, s0, wc1, rt1)
    tb0 = _lag_torque(tau0, u0, s0 + hq, wc0, rt0)
    tb1 = _lag_torque(tau1, u1, s0 + hq, wc1, rt1)
    tc0 = _lag_torque(tau0, u0, s0 + h, wc0, rt0)
    tc1 = _lag_torque(tau1, u1, s0 + h, wc1, rt1)
    return ta0, ta1, tb0, tb1, tc0, tc1


@njit(cache=True)
def _rk4_elastic(arm, ta0, ta1, tb0, tb1, tc0, tc1, p, el, h):
    """One RK4 step of the two-mass arm in place (hardware.rk4_elastic, the 8 states in
    the same order)."""
    hq = 0.5 * h
    h6 = h / 6.0
    q0, q1, dq0, dq1 = arm.q0, arm.q1, arm.dq0, arm.dq1
    th0, th1, dth0, dth1 = arm.th0, arm.th1, arm.dth0, arm.dth1
    ek, ed, jm = el.k, el.d, el.jm
    a10, a11, b10, b11 = _erhs(q0, q1, dq0, dq1, th0, th1, dth0, dth1, ta0, ta1, p, ek, ed, jm)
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
    arm.q0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0)
    arm.q1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1)
    arm.dq0 = dq0 + h6 * (((a10 + 2.0 * a20) + 2.0 * a30) + a40)
    arm.dq1 = dq1 + h6 * (((a11 + 2.0 * a21) + 2.0 * a31) + a41)
    arm.th0 = th0 + h6 * (((dth0 + 2.0 * k2t0) + 2.0 * k3t0) + k4t0)
    arm.th1 = th1 + h6 * (((dth1 + 2.0 * k2t1) + 2.0 * k3t1) + k4t1)
    arm.dth0 = dth0 + h6 * (((b10 + 2.0 * b20) + 2.0 * b30) + b40)
    arm.dth1 = dth1 + h6 * (((b11 + 2.0 * b21) + 2.0 * b31) + b41)


@njit(cache=True)
def advance_smooth(u0, u1, p, tm, drv, el, elastic, arm):
    """Rigid or elastic joints over one sample: ``Timing.sub`` RK4 steps, the torque the
    drive's at each stage's time (sim.rk4_drive / hardware.rk4_elastic)."""
    h = tm.h
    ta0, ta1, tb0, tb1, tc0, tc1 = u0, u1, u0, u1, u0, u1  # torque at s0, s0 + h/2, s0 + h
    for i in range(tm.sub):
        if drv.on:
            ta0, ta1, tb0, tb1, tc0, tc1 = _drive_torques(arm.tau0, arm.tau1, u0, u1, i * h, h, drv)
        if elastic:
            _rk4_elastic(arm, ta0, ta1, tb0, tb1, tc0, tc1, p, el, h)
            continue
        arm.q0, arm.q1, arm.dq0, arm.dq1 = _rk4_rigid(
            arm.q0, arm.q1, arm.dq0, arm.dq1, ta0, ta1, tb0, tb1, tc0, tc1, p, h
        )


@njit(cache=True)
def advance_stick(u0, u1, p, smooth, tm, stk, drive, arm, stuck, sdir, sp, dv):
    """Stick-slip joints over one sample (sim._TruePlant.advance, kind "stick"): the
    friction levels of the current plant row (hardware.stick_params), then the substeps."""
    sp[0], sp[1] = p[8], p[9]
    sp[2], sp[3] = p[8] * stk.static_scale, p[9] * stk.static_scale
    dv[0], dv[1], dv[2], dv[3] = arm.tau0, arm.tau1, u0, u1
    h = tm.h
    q0, q1, dq0, dq1 = arm.q0, arm.q1, arm.dq0, arm.dq1
    for i in range(tm.sub):
        q0, q1, dq0, dq1 = _stick_substep(
            q0, q1, dq0, dq1, i * h, h, smooth, sp, stuck, sdir, dv, drive
        )
    arm.q0, arm.q1, arm.dq0, arm.dq1 = q0, q1, dq0, dq1


@njit(cache=True)
def advance_mujoco(u0, u1, row, sub, mj, arm, mjstep):
    """MuJoCo's ``mj_step`` ``sub`` times on the model of plant row ``row`` (the one with
    MujocoArm.set_params applied), as MujocoArm.step(u, sub)."""
    mj.ctrl[0] = u0
    mj.ctrl[1] = u1
    maddr = mj.addr[row]
    for _ in range(sub):
        mjstep(maddr, mj.addr[2])
    arm.q0, arm.q1 = mj.qpos[0], mj.qpos[1]
    arm.dq0, arm.dq1 = mj.qvel[0], mj.qvel[1]


@njit(cache=True)
def end_sample(u0, u1, ts, drv, arm):
    """The drive's torque at the end of the sample (Drive.end_sample)."""
    if drv.on:
        arm.tau0 = _lag_torque(arm.tau0, u0, ts, drv.wc[0], drv.rate[0])
        arm.tau1 = _lag_torque(arm.tau1, u1, ts, drv.wc[1], drv.rate[1])


@njit(cache=True)
def plant_check(kind, drive, lim, bad, arm):
    """The divergence test at t_{k+1} (sim._TruePlant.runaway): every state of the plant.
    ``(code, value)``, OK if all pass."""
    if kind == PLANT_MUJOCO:
        for i in range(bad.shape[0]):
            if bad[i] > 0:
                return MUJOCO_RESET, -1.0
    if not (_finite(arm.q0, arm.q1) and _finite(arm.dq0, arm.dq1)):
        return NONFINITE_STATE, -1.0
    elastic = kind == PLANT_ELASTIC
    if elastic and not (_finite(arm.th0, arm.th1) and _finite(arm.dth0, arm.dth1)):
        return NONFINITE_MOTOR, -1.0
    if drive and not _finite(arm.tau0, arm.tau1):
        return NONFINITE_DRIVE, -1.0
    v = _outside(arm.dq0, arm.dq1, lim.dq_max)
    if v != -1.0:
        return DQ_MAX, v
    if elastic:
        v = _outside(arm.dth0, arm.dth1, lim.dq_max)
        if v != -1.0:
            return MOTOR_DQ_MAX, v
        v = _outside(arm.th0 - arm.q0, arm.th1 - arm.q1, lim.e_max)
        if v != -1.0:
            return TWIST, v
    return OK, v


# ----------------------------------------------------------------------------- the loop
@njit(cache=True)
def run_trial(tr, st, sat, asat, mjstep, ser):
    """One trial (a :class:`~scararepro.core.kernel_groups.Trial`, its state ``st``, a
    :class:`~scararepro.core.kernel_groups.State`): the stages of sim.simulate in its
    order, one row of ``ser`` (:data:`KERNEL_COLUMNS`) per sample.

    ``sat`` and ``asat`` are the saturations of the law and of the adaptation signal,
    compiled first-class functions ``float64(float64)`` (engine.compiled_saturation);
    ``mjstep`` is MuJoCo's C ``mj_step`` as a first-class function ``void(intp, intp)``
    (engine.mujoco_step), or a no-op never called when the plant is not MuJoCo.

    Returns ``(code, last, fallbacks, value)``: ``last`` samples were recorded; ``code``
    is a :mod:`~scararepro.core.scenario` status code and ``value`` the offending value.
    """
    initial_state(tr, st)
    arm, ss, cs = st.arm[0], st.sense[0], st.control[0]
    tm, ref, law, obs, ad, sg, cmd = tr.timing, tr.ref, tr.law, tr.obs, tr.adapt, tr.sense, tr.cmd
    pl, drv, el, stk, lim, mj = tr.plant, tr.drive, tr.elastic, tr.stick, tr.limits, tr.mujoco
    # every array the loop uses, taken out of its group once (docs/extending.md)
    t, rq, rdq, rddq, mask, stale = ref.t, ref.q, ref.dq, ref.ddq, tr.faults.mask, tr.faults.stale
    wa, wb, psi, chi, x, xc, w1, cb = st.wa, st.wb, st.psi, st.chi, st.x, st.xc, st.w1, st.cb
    sline, cline, bad, cen, chi_cen = st.sline, st.cline, mj.bad, tr.net.cen, tr.net.chi_cen
    stuck, sdir, sp, dv = st.stuck, st.sdir, st.sp, st.dv
    net = (wa, wb, psi, chi, st.dh, x, w1, cb)
    diagonal = obs.diagonal and obs.kind == OBS_GRNN
    kk, code, last, value = tm.k, OK, tm.k + 1, 0.0
    for k in range(kk + 1):
        faulty = mask.shape[0] > 0 and mask[k] != 0
        s0, s1, s2, s3 = sense(arm, sg.at_motor, sg.delay, sline, ss)
        measure(s0, s1, s2, s3, sg, ss, faulty and stale, tm.ts)
        e0, e1, r0, r1, v0, v1, m00, m01, m11 = law_command(
            rq[k, 0], rq[k, 1], rdq[k, 0], rdq[k, 1], rddq[k, 0], rddq[k, 1], law, ss, sat
        )
        features(obs, ss, cen, chi_cen, x, xc, psi, chi, w1, cb)
        a0, a1, b00, b01, b10, b11 = terms(diagonal, wa, wb, psi, chi)
        u0, u1, dh0, dh1 = close_loop(law, m00, m01, m11, v0, v1, a0, a1, b00, b01, b10, b11, cs)
        adapt(r0, r1, u0, u1, law.b2, ad, obs, net, asat)
        u0, u1 = command(u0, u1, cmd, faulty and not stale, cs)
        record(ser, k, arm, e0, e1, r0, r1, u0, u1, dh0, dh1, wa, wb)
        code, value = sample_check(ser, k, lim, sg.difference, ss)
        if code != OK or k == kk:
            last = k + 1
            break
        # 5. the true plant over one sample, u held (sim._TruePlant.advance)
        u0, u1 = delay_command(u0, u1, cmd.delay, cline, cs)
        row = 0 if t[k] < pl.t_change else 1  # the payload change
        if pl.kind == PLANT_MUJOCO:
            advance_mujoco(u0, u1, row, tm.sub, mj, arm, mjstep)
        elif pl.kind == PLANT_STICK:
            p, smooth = pl.rows[row], stk.smooth[row]
            advance_stick(u0, u1, p, smooth, tm, stk, drv.on, arm, stuck, sdir, sp, dv)
        else:
            advance_smooth(u0, u1, pl.rows[row], tm, drv, el, pl.kind == PLANT_ELASTIC, arm)
        end_sample(u0, u1, tm.ts, drv, arm)
        code, value = plant_check(pl.kind, drv.on, lim, bad, arm)
        if code != OK:
            last = k + 1
            break
    return code, last, cs.fallbacks, value
