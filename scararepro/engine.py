"""Fast closed loop: the equations of :func:`scararepro.sim.simulate`, compiled with numba.

This module is a second implementation of the reference loop (``sim.simulate`` with
``controllers.SMC`` and its ``NoObserver`` / ``GRNNObserver`` / ``MLPObserver``), written
as scalar code in one ``@njit(cache=True)`` kernel, :func:`_run`. Everything that is not
the per-sample recursion is done in Python with the reference's own code and passed in
as arrays:

* the reference trajectory (``trajectories.reference``) on the sample grid;
* the observer's structure (GRNN centres, origins, scales; MLP initial weights and
  feature scale) read from an ``SMC`` built exactly as the reference builds it;
* the measurement noise, drawn with ``numpy.random.default_rng(seed)`` as a
  ``(K + 1, 4)`` array: the reference draws one ``standard_normal(4)`` per measurement
  taken, the same stream; the kernel consumes one row per measurement taken;
* the communication-fault mask, ``sim.fault_mask``.

The contract is ``tests/test_engine.py``: IAE equal to the reference's to 1e-12 relative
and series to 1e-10 absolute, for every controller x saturation x law form x loop mode
and every option. The two implementations differ only in the summation order inside
numpy's matmul / einsum / BLAS (the kernel uses plain loops), a few ulp per sample.

Options the kernel does not implement (a user-registered saturation, an observer class
other than the three, a config key added to the schema after this module and set away
from its default) raise :class:`EngineUnsupported`; :func:`run` with ``engine="auto"``
then falls back to the reference.

:func:`simulate_batch` runs many trials in a ``prange`` loop (numba ``parallel=True``,
all cores) and computes their metrics in the same compiled loop (:func:`_metrics`, equal
to ``metrics.compute`` to 1e-12; checked once per process, else ``metrics.compute`` is
used).

Cost. Compilation is cached on disk (``__pycache__``): the first use in a checkout
compiles the single-trial kernel in ~5-8 s and the batch kernel in ~10-15 s more; later
processes load both in ~0.5 s (plus ~0.5 s to import numba). Warm, one sample of the
paper's GRNN-SMC (45 neurons) takes ~1 us, like the same loop in C at ``gcc -O2``.

Memory: a single trial holds its series, ``(K + 1) x 14`` float64 plus the reference
``(K + 1) x 7``: a 50 s trial at 1 kHz is 50 001 x 21 x 8 B = 8.4 MB (the returned
:class:`~scararepro.sim.SimResult` arrays are 7.6 MB). :func:`simulate_batch` states its
bound in its docstring.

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
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from scararepro import controllers as ctl
from scararepro import metrics as metrics_mod
from scararepro import saturation as satmod
from scararepro import sim
from scararepro.config import TrialConfig
from scararepro.sim import SimResult, n_samples, plant_params
from scararepro.trajectories import reference, reference_range

ENGINES = ("auto", "reference", "numba")


class EngineUnsupported(Exception):
    """The compiled engine cannot run this config; ``str()`` says which option."""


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
NF = 41

# Integer parameters (array ``ip``).
I_K = 0  # K = round(T / Ts)
I_SUB = 1  # RK4 substeps per sample
I_OBS = 2  # 0 none, 1 GRNN, 2 MLP
I_SAT = 3  # saturation of the law: 0 sat, 1 tanh, 2 sin_atan
I_ASAT = 4  # saturation of the adaptation signal (same codes)
I_LAW = 5  # 0 paper, 1 textbook
I_LOOP = 6  # 0 solve, 1 previous
I_DIAG = 7  # GRNN input_coupling diagonal
I_NOISE = 8  # noise enabled (the noise array has K + 1 rows)
I_UMAX = 9  # u_max enabled
I_STALE = 10  # faults hold the measurement (1) or the command (0)
I_ROBUST = 11  # robust adaptation kind (R_* codes)
NI = 12

#: Codes of config.RobustAdaptation.kind.
R_NONE, R_SIGMA, R_EMOD, R_DEADZONE, R_PROJECTION = 0, 1, 2, 3, 4
_ROBUST_CODES = {"none": 0, "sigma": 1, "emod": 2, "deadzone": 3, "projection": 4}

# Rows of the parameter matrix ``arm`` (3 x 11): controller model, plant before, after.
ARM_FIELDS = ("a", "b", "d", "c11", "c12", "c21", "v1", "v2", "fc1", "fc2", "coulomb_width")

#: Series columns written by the kernel, in order.
KERNEL_COLUMNS = (
    "q1", "q2", "dq1", "dq2", "e1", "e2", "r1", "r2", "u1", "u2",
    "delta_hat1", "delta_hat2", "w_norm_a", "w_norm_b",
)  # fmt: skip
NCOL = len(KERNEL_COLUMNS)

#: Status codes of the kernel.
OK, NONFINITE_U, NONFINITE_STATE, DQ_MAX = 0, 1, 2, 3

_SAT_CODES = {"sat": 0, "tanh": 1, "sin_atan": 2}
_SAT_FUNCS = {"sat": satmod.sat, "tanh": np.tanh, "sin_atan": satmod.sin_atan}

#: Config keys whose effect the kernel implements (a key path, or a subtree's root).
#: A key added to the schema later runs here only while it has its default value.
KNOWN_KEYS = frozenset(
    {
        "name", "notes", "source", "metrics.chatter_window", "metrics.units",
        "controller.adaptation_signal", "controller.gains.alpha", "controller.gains.b1",
        "controller.gains.b2", "controller.gains.b3", "controller.gains.b4",
        "controller.gains.xi", "controller.grnn.chi_points", "controller.grnn.input_coupling",
        "controller.grnn.margin", "controller.grnn.points", "controller.grnn.spread",
        "controller.kind", "controller.law_form", "controller.loop", "controller.mlp.hidden",
        "controller.mlp.hidden_gain", "controller.mlp.init_scale", "controller.mlp.seed",
        "controller.mlp.feature_scaling", "metrics.chatter_skip",
        "controller.model_coriolis", "plant.coriolis", "plant.dq_max",
        "plant.friction.coulomb_scale", "plant.friction.coulomb_width",
        "plant.friction.viscous_scale", "plant.inertia_scale", "plant.link_lengths",
        "plant.noise.dq_std", "plant.noise.q_std", "plant.payload.change",
        "plant.payload.mass", "plant.quantisation.dq_step", "plant.quantisation.q_step",
        "plant.u_max", "saturation.kind", "timing.T", "timing.Ts", "timing.seed",
        "timing.substeps", "trajectory.amplitude", "trajectory.centre", "trajectory.elbow",
        "trajectory.initial_error", "trajectory.initial_velocity_error",
        "trajectory.link_lengths", "trajectory.omega", "trajectory.phase",
        "trajectory.smooth_start", "trajectory.space", "faults.rate", "faults.hold_samples",
        "faults.target", "faults.seed", "controller.robust",
    }
)  # fmt: skip


# ----------------------------------------------------------------------------- kernel
@njit(cache=True)
def _sat(code, x):
    """Saturation by code: 0 ``clip(x, -1, 1)``, 1 ``tanh``, 2 ``x / hypot(1, x)``."""
    if code == 0:
        if x > 1.0:
            return 1.0
        if x < -1.0:
            return -1.0
        return x
    if code == 1:
        return math.tanh(x)
    if math.isinf(x):
        return 1.0 if x > 0.0 else -1.0
    return x / math.hypot(1.0, x)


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
def _run(fp, ip, arm, t, qr, dqr, ddqr, noise, fault, cen, chi_cen, w1_0, c_0, ser, dec, eu):
    """One trial. Writes series rows ``k % dec == 0`` into ``ser`` (if ``dec > 0``) and
    ``(e1, e2, u1, u2)`` of every sample into ``eu`` (if it has rows).

    ``noise`` has a row per measurement taken (the reference draws only then); ``fault``
    is ``sim.fault_mask`` as int8, or empty when faults are off.

    Returns ``(code, last, fallbacks, dq_abs_max)``: ``last`` samples were recorded.
    """
    kk = ip[I_K]
    sub = ip[I_SUB]
    kind = ip[I_OBS]
    satc = ip[I_SAT]
    asatc = ip[I_ASAT]
    textbook = ip[I_LAW] == 1
    solve = ip[I_LOOP] == 0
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
    q_std, dq_std = fp[F_QSTD], fp[F_DQSTD]
    q_step, dq_step = fp[F_QSTEP], fp[F_DQSTEP]
    spread = fp[F_SPREAD]
    hgain = fp[F_HGAIN]
    detmin = fp[F_DETMIN]
    fscale = fp[F_FSCALE]
    rkind = ip[I_ROBUST]
    rsigma, rnu, rd0, rbound = fp[F_RSIGMA], fp[F_RNU], fp[F_RD0], fp[F_RBOUND]
    model = arm[0]
    if kind == 1:
        na = cen.shape[0]
        nb = chi_cen.shape[0]
    elif kind == 2:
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
    write_eu = eu.shape[0] > 0
    faults = fault.shape[0] > 0
    stale_meas = ip[I_STALE] == 1
    n_meas = 0
    qm0, qm1, dqm0, dqm1 = q0, q1, dq0, dq1
    us0 = 0.0
    us1 = 0.0
    for k in range(kk + 1):
        faulty = faults and fault[k] != 0
        # 1. measurement (a stale-measurement fault keeps the last one received)
        if not (faulty and stale_meas):
            qm0, qm1, dqm0, dqm1 = q0, q1, dq0, dq1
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
        # 2. errors (eqs. 5-6)
        e0 = qm0 - qr[k, 0]
        e1 = qm1 - qr[k, 1]
        de0 = dqm0 - dqr[k, 0]
        de1 = dqm1 - dqr[k, 1]
        r0 = de0 + al0 * e0
        r1 = de1 + al1 * e1
        # 3. control law (eq. 13)
        acc0 = ddqr[k, 0] - b1 * _sat(satc, b2 * r0) - xi0 * _sign(r0)
        acc1 = ddqr[k, 1] - b1 * _sat(satc, b2 * r1) - xi1 * _sign(r1)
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
        if kind == 1:
            x[0] = (qm0 - fp[F_INOFF]) / fp[F_INSCALE]
            x[1] = (qm1 - fp[F_INOFF + 1]) / fp[F_INSCALE + 1]
            x[2] = (dqm0 - fp[F_INOFF + 2]) / fp[F_INSCALE + 2]
            x[3] = (dqm1 - fp[F_INOFF + 3]) / fp[F_INSCALE + 3]
            xc[0] = (qm0 - fp[F_CHIOFF]) / fp[F_CHISCALE]
            xc[1] = (qm1 - fp[F_CHIOFF + 1]) / fp[F_CHISCALE + 1]
            _norm_gauss(x, cen, spread, psi)
            _norm_gauss(xc, chi_cen, spread, chi)
        elif kind == 2:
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
        if diag and kind == 1:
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
        s0 = _sat(asatc, b2 * r0)
        s1 = _sat(asatc, b2 * r1)
        if not (rkind == R_DEADZONE and abs(r0) < rd0 and abs(r1) < rd0):
            if kind == 2:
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
            offdiag = not (diag and kind == 1)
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
            if kind == 2 and hgain > 0.0:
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
        if dec > 0 and k % dec == 0:
            row = k // dec
            na2 = 0.0
            for j in range(na):
                na2 += wa[j, 0] * wa[j, 0] + wa[j, 1] * wa[j, 1]
            nb2 = 0.0
            for j in range(nb):
                for i in range(2):
                    nb2 += wb[j, i, 0] * wb[j, i, 0] + wb[j, i, 1] * wb[j, i, 1]
            ser[row, 0] = q0
            ser[row, 1] = q1
            ser[row, 2] = dq0
            ser[row, 3] = dq1
            ser[row, 4] = e0
            ser[row, 5] = e1
            ser[row, 6] = r0
            ser[row, 7] = r1
            ser[row, 8] = u0
            ser[row, 9] = u1
            ser[row, 10] = dh0
            ser[row, 11] = dh1
            ser[row, 12] = math.sqrt(na2)
            ser[row, 13] = math.sqrt(nb2)
        if write_eu:
            eu[k, 0] = e0
            eu[k, 1] = e1
            eu[k, 2] = u0
            eu[k, 3] = u1
        if not (math.isfinite(u0) and math.isfinite(u1)):
            code = NONFINITE_U
            last = k + 1
            break
        if k == kk:
            break
        # 5. plant over one sample, zero-order hold, fixed-step RK4
        p = arm[1] if t[k] < t_change else arm[2]
        for _ in range(sub):
            k1v0, k1v1 = _fdyn(q0, q1, dq0, dq1, u0, u1, p)
            k2q0 = dq0 + hq * k1v0
            k2q1 = dq1 + hq * k1v1
            k2v0, k2v1 = _fdyn(q0 + hq * dq0, q1 + hq * dq1, k2q0, k2q1, u0, u1, p)
            k3q0 = dq0 + hq * k2v0
            k3q1 = dq1 + hq * k2v1
            k3v0, k3v1 = _fdyn(q0 + hq * k2q0, q1 + hq * k2q1, k3q0, k3q1, u0, u1, p)
            k4q0 = dq0 + h * k3v0
            k4q1 = dq1 + h * k3v1
            k4v0, k4v1 = _fdyn(q0 + h * k3q0, q1 + h * k3q1, k4q0, k4q1, u0, u1, p)
            nq0 = q0 + h6 * (((dq0 + 2.0 * k2q0) + 2.0 * k3q0) + k4q0)
            nq1 = q1 + h6 * (((dq1 + 2.0 * k2q1) + 2.0 * k3q1) + k4q1)
            dq0 = dq0 + h6 * (((k1v0 + 2.0 * k2v0) + 2.0 * k3v0) + k4v0)
            dq1 = dq1 + h6 * (((k1v1 + 2.0 * k2v1) + 2.0 * k3v1) + k4v1)
            q0 = nq0
            q1 = nq1
        if not (
            math.isfinite(q0) and math.isfinite(q1) and math.isfinite(dq0) and math.isfinite(dq1)
        ):
            code = NONFINITE_STATE
            last = k + 1
            break
        dqv = max(abs(dq0), abs(dq1))
        if dqv > dq_max:
            code = DQ_MAX
            last = k + 1
            break
    return code, last, fallbacks, dqv


#: Keys of the compiled metrics, in the order of :func:`_metrics`'s output row.
METRIC_KEYS = (
    "IAE", "ITAE", "duration", "e_norm_max", "e_norm_mean", "u_sq_integral", "ITAE_over_IAE",
    "IAE_1", "rms_e1", "max_abs_e1", "u1_max_abs", "tv_u1_per_s", "chatter_pct_u1",
    "IAE_2", "rms_e2", "max_abs_e2", "u2_max_abs", "tv_u2_per_s", "chatter_pct_u2",
)  # fmt: skip


@njit(cache=True)
def _trapz(y, t, n, buf):
    """``np.trapezoid(y[:n], t[:n])`` in numpy's order (terms, then pairwise sum)."""
    if n <= 1:
        return 0.0
    for k in range(n - 1):
        buf[k] = (t[k + 1] - t[k]) * (y[k + 1] + y[k]) / 2.0
    return _pairwise_sum(buf, 0, n - 1)


@njit(cache=True)
def _amax(y, lo, n):
    """``y[lo:n].max()``, nan if any element is nan (as numpy)."""
    m = y[lo]
    for k in range(lo, n):
        v = y[k]
        if v != v:
            return v
        if v > m:
            m = v
    return m


@njit(cache=True)
def _select(a, k):
    """Rearrange ``a`` (no nans) so that ``a[k]`` is its k-th smallest value, every
    element before it ``<=`` and every one after it ``>=`` (quickselect, in place)."""
    lo = 0
    hi = a.shape[0] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        # median of three as pivot
        if a[mid] < a[lo]:
            a[mid], a[lo] = a[lo], a[mid]
        if a[hi] < a[lo]:
            a[hi], a[lo] = a[lo], a[hi]
        if a[hi] < a[mid]:
            a[hi], a[mid] = a[mid], a[hi]
        pivot = a[mid]
        i = lo
        j = hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return a[k]


@njit(cache=True)
def _p99(y):
    """``np.percentile(y, 99.0)`` (method "linear", numpy's lerp), nan if y has a nan.

    Reorders ``y``.
    """
    n = y.shape[0]
    for k in range(n):
        if y[k] != y[k]:
            return y[k]
    vi = (n - 1) * (99.0 / 100.0)
    prev = int(math.floor(vi))
    if vi >= n - 1:
        return _amax(y, 0, n)
    lo = _select(y, prev)
    hi = y[prev + 1]  # the next order statistic: the smallest value after the prev-th
    for k in range(prev + 1, n):
        if y[k] < hi:
            hi = y[k]
    gamma = vi - prev
    diff = hi - lo
    if gamma >= 0.5:
        return hi - diff * (1 - gamma)
    return lo + diff * gamma


@njit(cache=True)
def _median_diff(t, n):
    """``np.median(np.diff(t[:n]))`` (nan-free input)."""
    m = n - 1
    d = np.empty(m)
    for k in range(m):
        d[k] = t[k + 1] - t[k]
    if m % 2 == 1:
        return _select(d, m // 2)
    hi = _select(d, m // 2)
    lo = d[0]
    for k in range(m // 2):  # the largest value before the (m/2)-th
        if d[k] > lo:
            lo = d[k]
    return (lo + hi) / 2.0


@njit(cache=True)
def _metrics(t, eu, n, scale, chatter_window, chatter_skip, out):
    """:func:`scararepro.metrics.compute` of ``t[:n]``, ``e = eu[:n, :2]``, ``u = eu[:n, 2:]``
    into ``out`` (order :data:`METRIC_KEYS`), with numpy's summation order throughout."""
    buf = np.empty(max(n - 1, 1))
    e = np.empty((2, n))
    u = np.empty((2, n))
    y = np.empty(n)
    w = np.empty(n)
    for k in range(n):
        e[0, k] = eu[k, 0] * scale
        e[1, k] = eu[k, 1] * scale
        u[0, k] = eu[k, 2]
        u[1, k] = eu[k, 3]
    dur = t[n - 1] - t[0] if n > 1 else 0.0
    for k in range(n):
        y[k] = abs(e[0, k]) + abs(e[1, k])
    out[0] = _trapz(y, t, n, buf)
    for k in range(n):
        w[k] = t[k] * y[k]
    out[1] = _trapz(w, t, n, buf)
    out[2] = dur
    for k in range(n):
        w[k] = math.sqrt(e[0, k] * e[0, k] + e[1, k] * e[1, k])
    out[3] = _amax(w, 0, n)
    out[4] = _trapz(w, t, n, buf) / dur if dur > 0 else w[0]
    for k in range(n):
        w[k] = u[0, k] * u[0, k] + u[1, k] * u[1, k]
    out[5] = _trapz(w, t, n, buf)
    out[6] = out[1] / out[0] if out[0] > 0 else np.nan
    dt = _median_diff(t, n) if n > 1 else 1.0
    win = max(1, int(np.rint(chatter_window / dt)))
    k0 = 0
    while k0 < n and not (t[k0] >= t[0] + chatter_skip):
        k0 += 1
    if k0 == n:
        k0 = 0
    c = np.empty(n + 1)
    hf = np.empty(n - k0)
    for j in range(2):
        o = 7 + 6 * j
        for k in range(n):
            y[k] = abs(e[j, k])
        out[o] = _trapz(y, t, n, buf)
        out[o + 2] = _amax(y, 0, n)
        for k in range(n):
            w[k] = e[j, k] * e[j, k]
        out[o + 1] = math.sqrt(_trapz(w, t, n, buf) / dur) if dur > 0 else 0.0
        for k in range(n):
            w[k] = abs(u[j, k])
        umax = _amax(w, 0, n)
        out[o + 3] = umax
        if dur > 0:
            for k in range(n - 1):
                buf[k] = abs(u[j, k + 1] - u[j, k])
            out[o + 4] = _pairwise_sum(buf, 0, n - 1) / dur
        else:
            out[o + 4] = 0.0
        # chattering: 100 P99(|u - movavg(u)|) / max|u| over t >= t0 + chatter_skip
        if win <= 1:
            for k in range(k0, n):
                hf[k - k0] = abs(u[j, k] - u[j, k])
        else:
            c[0] = 0.0
            for k in range(n):
                c[k + 1] = c[k] + u[j, k]
            hw = win // 2
            for k in range(k0, n):
                half = min(min(hw, k), n - 1 - k)
                lo = k - half
                hi = k + half + 1
                hf[k - k0] = abs(u[j, k] - (c[hi] - c[lo]) / (hi - lo))
        amp = _p99(hf)
        out[o + 5] = 100.0 * amp / umax if umax != 0.0 else 0.0


@njit(cache=True, parallel=True)
def _run_batch(
    fp, ip, arm, ref_id, ref_off, t_all, qr_all, dqr_all, ddqr_all, noise_off, noise_all,
    fault_off, fault_all, cen_off, cen_all, chi_off, chi_all, mlp_off, w1_all, c_all,
    eu_off, eu_all, ser_off, ser_all, dec, status, dqv, mpar, mout,
):  # fmt: skip
    """Trials ``0 .. B-1`` in parallel; each reads its slices of the packed inputs.

    The full-resolution ``e, u`` of a trial live in a buffer allocated per iteration
    (one per thread at a time). With ``mout`` of shape (B, len(METRIC_KEYS)), the
    metrics of each trial are computed from it (``mpar[i]`` = units scale, chatter window
    [s], chatter skip [s]); with ``eu_all`` non-empty, it is copied there instead.
    """
    for i in prange(fp.shape[0]):
        r = ref_id[i]
        lo, hi = ref_off[r], ref_off[r + 1]
        eu = np.empty((hi - lo, 4))
        code, last, fb, v = _run(
            fp[i], ip[i], arm[i], t_all[lo:hi], qr_all[lo:hi], dqr_all[lo:hi],
            ddqr_all[lo:hi], noise_all[noise_off[i]:noise_off[i + 1]],
            fault_all[fault_off[i]:fault_off[i + 1]],
            cen_all[cen_off[i]:cen_off[i + 1]], chi_all[chi_off[i]:chi_off[i + 1]],
            w1_all[mlp_off[i]:mlp_off[i + 1]], c_all[mlp_off[i]:mlp_off[i + 1]],
            ser_all[ser_off[i]:ser_off[i + 1]], dec, eu,
        )  # fmt: skip
        status[i, 0] = code
        status[i, 1] = last
        status[i, 2] = fb
        dqv[i] = v
        if mout.shape[0] > 0:
            _metrics(t_all[lo:hi], eu, last, mpar[i, 0], mpar[i, 1], mpar[i, 2], mout[i])
        if eu_all.shape[0] > 0:
            eu_all[eu_off[i] : eu_off[i] + last] = eu[:last]


# ----------------------------------------------------------------------------- Python side
def check_supported(cfg: TrialConfig) -> None:
    """Raise :class:`EngineUnsupported` if the kernel does not implement ``cfg``."""
    sat = cfg.saturation.kind
    if sat not in _SAT_CODES or satmod.SATURATIONS.get(sat) is not _SAT_FUNCS[sat]:
        raise EngineUnsupported(f"saturation {sat!r} is not one of the compiled {list(_SAT_CODES)}")
    c = cfg.controller
    choices = {
        "controller.law_form": (c.law_form, ("paper", "textbook")),
        "controller.loop": (c.loop, ("solve", "previous")),
        "controller.adaptation_signal": (c.adaptation_signal, ("saturation", "sin_atan")),
        "controller.grnn.input_coupling": (c.grnn.input_coupling, ("full", "diagonal")),
        "controller.robust.kind": (c.robust.kind, tuple(_ROBUST_CODES)),
        "faults.target": (cfg.faults.target, ("measurement", "command")),
    }
    for key, (value, known) in choices.items():
        if value not in known:
            raise EngineUnsupported(f"config key {key} = {value!r} is not implemented")
    default = TrialConfig(name=cfg.name).model_dump(mode="json")

    def walk(d: dict, dflt: object, path: tuple[str, ...]) -> None:
        for k, v in d.items():
            p = (*path, k)
            key = ".".join(p)
            if key in KNOWN_KEYS:
                continue
            sub = dflt.get(k) if isinstance(dflt, dict) else None
            if isinstance(v, dict):
                walk(v, sub, p)
            elif v != sub:
                raise EngineUnsupported(f"config key {key} = {v!r} is not implemented")

    walk(cfg.model_dump(mode="json"), default, ())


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


def _arm_row(p) -> list[float]:
    return [float(getattr(p, f)) for f in ARM_FIELDS]


def _reference_arrays(cfg: TrialConfig) -> tuple[np.ndarray, ...]:
    k_total = n_samples(cfg)
    t = np.arange(k_total + 1) * cfg.timing.Ts
    q_ref, dq_ref, ddq_ref = reference(cfg.trajectory, t)
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (t, q_ref, dq_ref, ddq_ref))


def prepare(cfg: TrialConfig, refs: tuple[np.ndarray, ...] | None = None) -> _Prepared:
    """Everything the kernel needs for ``cfg``, built with the reference's own code."""
    check_supported(cfg)
    c, tm, pc = cfg.controller, cfg.timing, cfg.plant
    t, q_ref, dq_ref, ddq_ref = refs if refs is not None else _reference_arrays(cfg)
    k_total = len(t) - 1
    lo, hi = reference_range(cfg.trajectory, tm.T)
    smc = ctl.SMC(c, cfg.saturation.kind, lo, hi)
    obs = smc.observer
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
    fp[F_QSTD], fp[F_DQSTD] = pc.noise.q_std, pc.noise.dq_std
    fp[F_QSTEP], fp[F_DQSTEP] = pc.quantisation.q_step, pc.quantisation.dq_step
    fp[F_Q0 : F_Q0 + 2] = q_ref[0] + np.asarray(cfg.trajectory.initial_error)
    fp[F_DQ0 : F_DQ0 + 2] = dq_ref[0] + np.asarray(cfg.trajectory.initial_velocity_error)
    fp[F_DETMIN] = ctl.LOOP_DET_MIN
    ip[I_K] = k_total
    ip[I_SUB] = tm.substeps
    ip[I_SAT] = _SAT_CODES[cfg.saturation.kind]
    asat = cfg.saturation.kind if c.adaptation_signal == "saturation" else "sin_atan"
    if smc.adapt_sat is not _SAT_FUNCS[asat]:
        raise EngineUnsupported("adaptation saturation does not match the compiled ones")
    ip[I_ASAT] = _SAT_CODES[asat]
    ip[I_LAW] = {"paper": 0, "textbook": 1}[c.law_form]
    ip[I_LOOP] = {"solve": 0, "previous": 1}[c.loop]
    ip[I_UMAX] = int(pc.u_max is not None)
    noisy = pc.noise.q_std > 0.0 or pc.noise.dq_std > 0.0
    ip[I_NOISE] = int(noisy)
    noise = (
        np.random.default_rng(tm.seed).standard_normal((k_total + 1, 4))
        if noisy
        else np.zeros((0, 4))
    )
    faulty = sim.fault_mask(cfg, k_total + 1)
    fault = faulty.astype(np.int8) if faulty.any() else np.zeros(0, dtype=np.int8)
    ip[I_STALE] = int(cfg.faults.target == "measurement")
    rb = c.robust
    ip[I_ROBUST] = _ROBUST_CODES[rb.kind]
    fp[F_RSIGMA], fp[F_RNU], fp[F_RD0] = rb.sigma, rb.nu, rb.d0
    fp[F_RBOUND] = rb.bound if rb.bound is not None else np.inf
    cen = np.zeros((0, 4))
    chi_cen = np.zeros((0, 2))
    w1 = np.zeros((0, 4))
    cb = np.zeros(0)
    if type(obs) is ctl.NoObserver:
        ip[I_OBS] = 0
    elif type(obs) is ctl.GRNNObserver:
        ip[I_OBS] = 1
        ip[I_DIAG] = int(obs.cfg.input_coupling == "diagonal")
        fp[F_SPREAD] = obs.cfg.spread
        fp[F_INOFF : F_INOFF + 4] = obs.origin
        fp[F_INSCALE : F_INSCALE + 4] = obs.scale
        fp[F_CHIOFF : F_CHIOFF + 2] = obs.chi_origin
        fp[F_CHISCALE : F_CHISCALE + 2] = obs.chi_scale
        cen = np.ascontiguousarray(obs.centres, dtype=np.float64)
        chi_cen = np.ascontiguousarray(obs.chi_centres, dtype=np.float64)
    elif type(obs) is ctl.MLPObserver:
        ip[I_OBS] = 2
        fp[F_HGAIN] = obs.cfg.hidden_gain
        fp[F_FSCALE] = obs.feature_scale
        fp[F_INOFF : F_INOFF + 4] = obs.mid
        fp[F_INSCALE : F_INSCALE + 4] = obs.half
        w1 = np.ascontiguousarray(obs.w1, dtype=np.float64)
        cb = np.ascontiguousarray(obs.c, dtype=np.float64)
    else:
        raise EngineUnsupported(f"observer {type(obs).__name__} is not compiled")
    p_before = plant_params(cfg, pay.mass)
    p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    arm = np.array([_arm_row(smc.model), _arm_row(p_before), _arm_row(p_after)])
    return _Prepared(fp, ip, arm, t, q_ref, dq_ref, ddq_ref, noise, fault, cen, chi_cen, w1, cb)


def _status(cfg: TrialConfig, t: np.ndarray, code: int, last: int, dqv: float):
    """``(status, diverged_at, reason)`` with the reference's strings."""
    if code == OK:
        return "ok", None, None
    if code == NONFINITE_U:
        return "diverged", float(t[last - 1]), "non-finite control u"
    if code == NONFINITE_STATE:
        return "diverged", float(t[last]), "non-finite state"
    dq_max = cfg.plant.dq_max
    return "diverged", float(t[last]), f"|dq| = {dqv:.3g} rad/s > dq_max = {dq_max:g}"


def _result(cfg, pr: _Prepared, ser, code, last, fb, dqv, dec: int = 1) -> SimResult:
    status, when, reason = _status(cfg, pr.t, code, last, dqv)
    idx = slice(0, last, dec)
    rows = len(range(0, last, dec))
    s = ser[:rows]
    return SimResult(
        t=pr.t[idx], q=s[:, 0:2], dq=s[:, 2:4], q_ref=pr.q_ref[idx], dq_ref=pr.dq_ref[idx],
        e=s[:, 4:6], r=s[:, 6:8], u=s[:, 8:10], delta_hat=s[:, 10:12], w_norms=s[:, 12:14],
        links=cfg.plant.link_lengths, status=status, diverged_at=when, reason=reason,
        loop_fallbacks=int(fb), extra={"engine": "numba"} if dec == 1 else
        {"engine": "numba", "decimate": dec},
    )  # fmt: skip


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Compiled equivalent of :func:`scararepro.sim.simulate` (same result, ~100x faster).

    Raises :class:`EngineUnsupported` for options the kernel does not implement.
    ``progress``, if given, is called once as ``progress(K, K)`` at the end.
    """
    pr = prepare(cfg)
    ser = np.empty((len(pr.t), NCOL))
    code, last, fb, dqv = _run(
        pr.fp, pr.ip, pr.arm, pr.t, pr.q_ref, pr.dq_ref, pr.ddq_ref, pr.noise, pr.fault, pr.cen,
        pr.chi_cen, pr.w1, pr.c, ser, 1, np.zeros((0, 4)),
    )  # fmt: skip
    if progress is not None:
        progress(len(pr.t) - 1, len(pr.t) - 1)
    return _result(cfg, pr, ser, code, last, fb, dqv)


_WARM: dict[str, float] = {}


def warmup() -> float:
    """Compile (or load from numba's on-disk cache) the kernels; seconds it took.

    The first call in a fresh checkout compiles (tens of seconds); later processes load
    the cache in well under a second. Calls after the first in a process return 0.
    """
    if "single" in _WARM:
        return 0.0
    t0 = time.perf_counter()
    simulate(TrialConfig(name="warmup", timing={"T": 0.002, "Ts": 0.001}))
    _WARM["single"] = time.perf_counter() - t0
    return _WARM["single"]


def available(cfg: TrialConfig) -> bool:
    """Whether the compiled engine can run ``cfg``."""
    try:
        check_supported(cfg)
    except EngineUnsupported:
        return False
    return True


def run(cfg: TrialConfig, engine: str = "auto", progress=None) -> tuple[SimResult, str]:
    """Simulate ``cfg`` with ``engine`` (``auto``, ``reference`` or ``numba``).

    ``auto`` uses the compiled engine when :func:`available`, otherwise the reference.
    Returns the result and the name of the engine used.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: expected one of {ENGINES}")
    if engine == "numba" or (engine == "auto" and available(cfg)):
        return simulate(cfg, progress=progress), "numba"
    from scararepro.sim import simulate as ref_simulate

    return ref_simulate(cfg, progress=progress), "reference"


# ----------------------------------------------------------------------------- batch
@dataclass
class BatchResult:
    """Output of :func:`simulate_batch`, one entry per input config, in input order.

    ``metrics[i]`` has ``status``, ``diverged_at``, ``reason``, ``loop_fallbacks`` and every
    key of :func:`scararepro.metrics.compute` (computed on the full-resolution ``e``, ``u``).
    ``series[i]`` is a :class:`~scararepro.sim.SimResult` holding every ``decimate``-th
    sample (``store="decimated"``), else ``series`` is None.
    """

    metrics: list[dict]
    series: list[SimResult] | None


def simulate_batch(
    cfgs: Sequence[TrialConfig],
    store: str = "metrics",
    decimate: int = 10,
    chunk_bytes: int = 256 * 2**20,
) -> BatchResult:
    """Run many trials with the compiled loop, in parallel over trials (numba ``prange``).

    Parameters
    ----------
    cfgs : trial configs; every one must be supported (else :class:`EngineUnsupported`).
    store : ``"metrics"`` (scalars only) or ``"decimated"`` (also series, every
        ``decimate``-th sample, starting at t = 0).
    decimate : decimation factor of the stored series (>= 1).
    chunk_bytes : bound on the inputs held for one chunk of trials [bytes]: ``7 x 8 B``
        per sample of each distinct reference trajectory (2.8 MB for 50 s at 1 kHz), plus
        ``(K + 1) x 4 x 8 B`` of pre-drawn noise per trial with noise on (1.6 MB).
        Trials run in chunks that fit, of equal size, at least one trial each. Besides,
        each thread holds one trial's full-resolution ``e, u``, ``(K + 1) x 4 x 8 B``,
        from which the metrics are computed. The returned decimated series take
        ``(K / decimate + 1) x 14 x 8 B`` per trial (1.1 MB for 50 s, ``decimate=10``).
        So 10 000 trials of 50 s with ``store="metrics"`` need about 60 MB in all.

    Returns
    -------
    BatchResult
        Metrics identical to ``metrics.compute`` on the reference's series (to the
        engine's equivalence tolerance), plus decimated series if asked for.

    Examples
    --------
    >>> from scararepro.config import TrialConfig
    >>> cfgs = [TrialConfig(name=f"b{b1}", controller={"gains": {"b1": b1}},
    ...                     timing={"T": 0.1}) for b1 in (10.0, 20.0)]
    >>> out = simulate_batch(cfgs)
    >>> [m["status"] for m in out.metrics]
    ['ok', 'ok']
    """
    if store not in ("metrics", "decimated"):
        raise ValueError(f"store {store!r}: expected 'metrics' or 'decimated'")
    if int(decimate) < 1:
        raise ValueError(f"decimate {decimate!r}: expected an integer >= 1")
    dec = int(decimate) if store == "decimated" else 0
    cfgs = list(cfgs)
    for c in cfgs:
        check_supported(c)
    metrics_out: list[dict | None] = [None] * len(cfgs)
    series_out: list[SimResult | None] | None = [None] * len(cfgs) if dec else None
    # chunks of equal size whose inputs fit in chunk_bytes (a reference counted per trial
    # as an upper bound, since trials that share one hold it once)
    fallback = not _compiled_metrics_match()  # then the full e, u are kept for metrics.compute
    need = []
    for c in cfgs:
        n = n_samples(c) + 1
        noisy = c.plant.noise.q_std > 0 or c.plant.noise.dq_std > 0
        need.append(n * 8 * (7 + 4 * noisy + 4 * fallback))
    n_chunks = max(1, -(-sum(need) // max(int(chunk_bytes), 1)))
    size = min(len(cfgs), -(-len(cfgs) // n_chunks)) if cfgs else 1
    for i in range(0, len(cfgs), size):
        _batch_chunk(cfgs, range(i, min(i + size, len(cfgs))), dec, metrics_out, series_out)
    return BatchResult(
        metrics=[m for m in metrics_out if m is not None],
        series=[s for s in series_out if s is not None] if series_out is not None else None,
    )


def _python_metrics(c: TrialConfig, t: np.ndarray, eu: np.ndarray) -> dict:
    return metrics_mod.compute(
        t, eu[:, 0:2], eu[:, 2:4],
        units=c.metrics.units, chatter_window=c.metrics.chatter_window,
        chatter_skip=c.metrics.chatter_skip,
    )  # fmt: skip


_METRICS_MATCH: dict[str, bool] = {}


def _compiled_metrics_match() -> bool:
    """Whether :func:`_metrics` still computes what ``metrics.compute`` does.

    Checked once per process on a small random trial against ``metrics.compute``: the
    same keys and values to 1e-12 relative. If ``metrics.py`` has changed (a new key, a
    new formula), the batch computes its metrics with ``metrics.compute`` instead.
    """
    if "ok" not in _METRICS_MATCH:
        rng = np.random.default_rng(0)
        t = np.arange(3001) * 1e-3
        eu = np.cumsum(rng.standard_normal((3001, 4)), axis=0) * 1e-3
        cfg = TrialConfig(name="metrics-check")
        want = _python_metrics(cfg, t, eu)
        got = np.zeros(len(METRIC_KEYS))
        scale = 180.0 / np.pi if cfg.metrics.units == "deg" else 1.0
        m = cfg.metrics
        _metrics(t, eu, len(t), scale, m.chatter_window, m.chatter_skip, got)
        _METRICS_MATCH["ok"] = set(want) == set(METRIC_KEYS) and all(
            np.isclose(got[i], want[k], rtol=1e-12, atol=0.0) for i, k in enumerate(METRIC_KEYS)
        )
    return _METRICS_MATCH["ok"]


def _offsets(sizes: list[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


def _batch_chunk(cfgs, idx: range, dec: int, metrics_out: list, series_out) -> None:
    refs: dict[tuple, int] = {}
    ref_arrays: list[tuple[np.ndarray, ...]] = []
    preps: list[_Prepared] = []
    ref_id = np.zeros(len(idx), dtype=np.int64)
    for n, i in enumerate(idx):
        c = cfgs[i]
        key = (c.trajectory, c.timing.T, c.timing.Ts)
        if key not in refs:
            refs[key] = len(ref_arrays)
            ref_arrays.append(_reference_arrays(c))
        ref_id[n] = refs[key]
        preps.append(prepare(c, ref_arrays[refs[key]]))
    lens = [len(p.t) for p in preps]
    rows = [len(range(0, m, dec)) if dec else 0 for m in lens]
    ref_off = _offsets([len(r[0]) for r in ref_arrays])
    cat = np.concatenate
    t_all = cat([r[0] for r in ref_arrays])
    qr_all, dqr_all, ddqr_all = (cat([r[k] for r in ref_arrays]) for k in (1, 2, 3))
    compiled = _compiled_metrics_match()
    eu_off = _offsets(lens)
    eu_all = np.empty((0 if compiled else int(eu_off[-1]), 4))
    ser_off = _offsets(rows)
    ser_all = np.empty((int(ser_off[-1]), NCOL))
    status = np.zeros((len(idx), 3), dtype=np.int64)
    dqv = np.zeros(len(idx))
    mout = np.zeros((len(idx) if compiled else 0, len(METRIC_KEYS)))
    mpar = np.array(
        [
            [
                180.0 / np.pi if cfgs[i].metrics.units == "deg" else 1.0,
                cfgs[i].metrics.chatter_window,
                cfgs[i].metrics.chatter_skip,
            ]
            for i in idx
        ]
    )
    with numba.parallel_chunksize(1):  # trials to threads one at a time: lengths may differ
        _run_batch(
            np.stack([p.fp for p in preps]), np.stack([p.ip for p in preps]),
            np.stack([p.arm for p in preps]), ref_id, ref_off, t_all, qr_all, dqr_all, ddqr_all,
            _offsets([len(p.noise) for p in preps]), cat([p.noise for p in preps]),
            _offsets([len(p.fault) for p in preps]), cat([p.fault for p in preps]),
            _offsets([len(p.cen) for p in preps]), cat([p.cen for p in preps]),
            _offsets([len(p.chi_cen) for p in preps]), cat([p.chi_cen for p in preps]),
            _offsets([len(p.w1) for p in preps]), cat([p.w1 for p in preps]),
            cat([p.c for p in preps]), eu_off, eu_all, ser_off, ser_all, dec,
            status, dqv, mpar, mout,
        )  # fmt: skip
    for n, i in enumerate(idx):
        c, pr = cfgs[i], preps[n]
        code, last, fb = (int(v) for v in status[n])
        st, when, reason = _status(c, pr.t, code, last, float(dqv[n]))
        if compiled:
            m = {k: float(v) for k, v in zip(METRIC_KEYS, mout[n], strict=True)}
        else:
            m = _python_metrics(c, pr.t[:last], eu_all[eu_off[n] : eu_off[n] + last])
        metrics_out[i] = {
            "trial": c.name, "status": st, "diverged_at": when, "reason": reason,
            "loop_fallbacks": fb, **m,
        }  # fmt: skip
        if series_out is not None:
            ser = ser_all[ser_off[n] : ser_off[n + 1]].copy()
            series_out[i] = _result(c, pr, ser, code, last, fb, float(dqv[n]), dec)
