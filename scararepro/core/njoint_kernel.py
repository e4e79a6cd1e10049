"""The compiled closed loop of a described arm (``robot:``): n joints, MuJoCo plant.

The same sample loop as the reference :func:`scararepro.core.sim.simulate` on a described
arm, compiled with numba as one call per trial, in named stages called in the reference
loop's order (``sense_stage``, ``measure_stage``, ``nominal_stage``, ``law_stage``, the
observer's terms, ``close_loop``, its update, ``command_stage``, ``sample_check``,
``plant_stage``), the trial's numbers in argument groups (nominal model, plant, reference,
controller, observers, hardware):

* the true plant is the same :class:`scararepro.core.robot.RobotPlant` (its MuJoCo models
  and data), stepped by MuJoCo's C ``mj_step`` called from the kernel;
* the controller's nominal model ``M^(q)``, ``N^(q, dq)`` is the same cleaned description
  on a second, unperturbed MuJoCo model (no payload, no scaling, Pinocchio's armature),
  evaluated by MuJoCo's C ``mj_kinematics``, ``mj_comPos``, ``mj_crb`` (``M`` by
  ``mj_mulM`` columns) and ``mj_comVel``, ``mj_rne`` (Coriolis, centrifugal, gravity), plus
  the description's ``D dq + f sign(dq)``: the reference loop's
  :class:`~scararepro.core.robot.PinocchioNominal`, which it matches to 1e-12
  (tests/test_robot_kernel.py), without a Python-level call per sample;
* the observers (none, GRNN with its centres from the reference's own
  :class:`~scararepro.core.controllers.GRNNObserver`, MLP from
  :class:`~scararepro.core.controllers.MLPObserver`'s initial weights), the registered
  saturations (their scalar forms), the robust laws, the loop solve (an LU with partial
  pivoting) or the previous sample's ``u``;
* the hardware effects of the n-joint path: measurement noise (the reference's own draws,
  generated beforehand), quantisation, measurement and command delays, the velocity
  estimate, communication faults, ``u_max``, the actuator lag (MuJoCo's filter actuators),
  the payload change (a second model), and the divergence tests (docs/model.md 2.6).

:func:`unsupported_reason` says why a config cannot run here (then ``--engine auto`` runs
the reference loop). Equivalence with the reference loop: tests/test_robot_kernel.py
(1e-9 on Panda and UR5 trials). docs/model.md 2.10 has the design and the bench figures.
"""

from __future__ import annotations

import math
import time
import warnings
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.experimental.function_type import WrapperAddressProtocol

from scararepro.config import TrialConfig
from scararepro.core import controllers as ctl
from scararepro.core import hardware as hw
from scararepro.core import saturation as satmod
from scararepro.core import scenario as sc

#: Observer codes of the kernel (``controllers.CONTROLLERS[kind].engine_code``).
OBS_NONE, OBS_GRNN, OBS_MLP = 0, 1, 2
#: The built-in kinds the kernel implements (a plugin's kind runs on the reference loop).
KINDS = {"smc": OBS_NONE, "grnn": OBS_GRNN, "mlp": OBS_MLP}


# ----------------------------------------------------------------------------- C calls
_SIG_MD = types.void(types.intp, types.intp)  # f(const mjModel*, mjData*)
_SIG_MULM = types.void(types.intp, types.intp, types.uintp, types.uintp)  # mj_mulM
_SIG_RNE = types.void(types.intp, types.intp, types.int32, types.uintp)  # mj_rne


class CFunction(WrapperAddressProtocol):
    """A C function at a run-time address as a numba first-class function of ``sig``:
    numba reads the address when it unboxes the argument, so none is compiled into the
    kernel or its disk cache."""

    def __init__(self, address: int, sig: Any) -> None:
        self._address = int(address)
        self._sig = sig

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return self._sig


@lru_cache(maxsize=1)
def mujoco_functions() -> tuple[CFunction, ...]:
    """``mj_step, mj_kinematics, mj_comPos, mj_crb, mj_comVel, mj_mulM, mj_rne``."""
    from scararepro.core.mujoco_plant import c_function_address

    md = ("mj_step", "mj_kinematics", "mj_comPos", "mj_crb", "mj_comVel")
    out = [CFunction(c_function_address(name), _SIG_MD) for name in md]
    out.append(CFunction(c_function_address("mj_mulM"), _SIG_MULM))
    out.append(CFunction(c_function_address("mj_rne"), _SIG_RNE))
    return tuple(out)


def compiled_scalar(entry: satmod.Saturation) -> Any:
    """``entry.scalar`` as a ``float64(float64)`` cfunc: the SR-800 engine's
    :func:`scararepro.core.engine.compiled_saturation` (one compiled form per saturation)."""
    from scararepro.core.engine import compiled_saturation

    return compiled_saturation(entry)


# ----------------------------------------------------------------------------- stages
@njit(cache=True)
def nominal_stage(fk, fcom, fcrb, fvel, fmul, frne, mad, dad, nqpos, nqvel, nbias, damping,
                  friction, q, dq, m, nb, unit, col):  # fmt: skip
    """``M^(q)`` into ``m`` (n, n) and ``N^(q, dq)`` into ``nb`` (n,): MuJoCo's CRB and RNE
    on the nominal model (``mad``, ``dad``: its mjModel, mjData), plus ``D dq + f sign(dq)``
    (:meth:`PinocchioNominal.bias`)."""
    n = len(q)
    for i in range(n):
        nqpos[i] = q[i]
        nqvel[i] = dq[i]
    fk(mad, dad)
    fcom(mad, dad)
    fcrb(mad, dad)
    for j in range(n):  # column j of M: mj_mulM(e_j)
        unit[j] = 1.0
        fmul(mad, dad, col.ctypes.data, unit.ctypes.data)
        unit[j] = 0.0
        for i in range(n):
            m[i, j] = col[i]
    fvel(mad, dad)
    frne(mad, dad, np.int32(0), nbias.ctypes.data)
    for i in range(n):
        nb[i] = nbias[i] + damping[i] * dq[i] + friction[i] * np.sign(dq[i])


@njit(cache=True)
def lu_solve(k, rhs, out, lu, perm):
    """``out`` with ``k out = rhs`` by LU with partial pivoting; returns ``det(k)``
    (0 when exactly singular, ``out`` then untouched)."""
    n = len(rhs)
    for i in range(n):
        perm[i] = i
        for j in range(n):
            lu[i, j] = k[i, j]
    det = 1.0
    for c in range(n):
        p, best = c, abs(lu[c, c])
        for i in range(c + 1, n):
            if abs(lu[i, c]) > best:
                p, best = i, abs(lu[i, c])
        if best == 0.0:
            return 0.0
        if p != c:
            det = -det
            for j in range(n):
                lu[c, j], lu[p, j] = lu[p, j], lu[c, j]
            perm[c], perm[p] = perm[p], perm[c]
        det *= lu[c, c]
        for i in range(c + 1, n):
            f = lu[i, c] / lu[c, c]
            lu[i, c] = f
            for j in range(c + 1, n):
                lu[i, j] -= f * lu[c, j]
    for i in range(n):  # forward: L y = P rhs
        s = rhs[perm[i]]
        for j in range(i):
            s -= lu[i, j] * out[j]
        out[i] = s
    for i in range(n - 1, -1, -1):  # back: U x = y
        s = out[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * out[j]
        out[i] = s / lu[i, i]
    return det


@njit(cache=True)
def gaussians(x, centres, spread, out):
    """:func:`scararepro.core.controllers.normalised_gaussians` of scaled ``x`` into ``out``."""
    kc, dim = centres.shape
    zmax = -np.inf
    for c in range(kc):
        d2 = 0.0
        for i in range(dim):
            t = centres[c, i] - x[i]
            d2 += t * t
        z = -d2 / (2.0 * spread * spread)
        out[c] = z
        if z > zmax:
            zmax = z
    tot = 0.0
    for c in range(kc):
        out[c] = math.exp(out[c] - zmax)
        tot += out[c]
    for c in range(kc):
        out[c] /= tot


@njit(cache=True)
def leak(code, gain, dt, rpar, snorm):
    """The leakage factor ``c`` of ``w += step - c w`` (:data:`ROBUST_LAWS` ``sigma``:
    ``dt gain sigma``; ``emod``: ``dt gain nu ||s||``), 0 for the others."""
    if code == 1:
        return dt * gain * rpar
    if code == 2:
        return dt * gain * rpar * snorm
    return 0.0


@njit(cache=True)
def project(w, code, rpar, sq):
    """``projection`` (code 4): ``w`` scaled back onto ``||w||_F <= rpar``, ``sq`` its
    squared norm after the step. Returns the norm ``w`` ends with."""
    nrm = math.sqrt(sq)
    if code == 4 and nrm > rpar:
        f = rpar / nrm
        sq = 0.0
        for i in range(len(w)):
            w[i] *= f
            sq += w[i] * w[i]
        return math.sqrt(sq)
    return nrm


@njit(cache=True)
def norm2(x):
    s = 0.0
    for i in range(len(x)):
        s += x[i] * x[i]
    return math.sqrt(s)


@njit(cache=True)
def grnn_terms(qbar, g_origin, g_scale, g_centres, c_origin, c_scale, c_centres, spread,
               diagonal, w_mn, w_m, xs, xc, psi, chi, a, b):  # fmt: skip
    """``a = W_MN^T Psi(qbar)``, ``B = sum_k chi_k W_M[k]`` (eq. 19); ``psi``, ``chi`` kept
    for the update."""
    n = len(a)
    for i in range(2 * n):
        xs[i] = (qbar[i] - g_origin[i]) / g_scale[i]
    for i in range(n):
        xc[i] = (qbar[i] - c_origin[i]) / c_scale[i]
    gaussians(xs, g_centres, spread, psi)
    gaussians(xc, c_centres, spread, chi)
    a[:] = 0.0
    b[:] = 0.0
    for k in range(len(psi)):
        for i in range(n):
            a[i] += w_mn[k, i] * psi[k]
    for k in range(len(chi)):
        for i in range(n):
            for j in range(n):
                b[i, j] += chi[k] * w_m[k, i, j]
    if diagonal:
        for i in range(n):
            for j in range(n):
                if i != j:
                    b[i, j] = 0.0


@njit(cache=True)
def grnn_update(s, u, dt, b3, b4, diagonal, code, rpar, psi, chi, w_mn, w_m, norms):
    """Eqs. (29)-(30) with the robust law (:func:`scararepro.core.controllers.adapt`):
    ``W_MN += dt b3 Psi s^T``, ``W_M[k, i, j] += dt b4 chi_k s_i u_j`` (off-diagonal
    steps 0 under ``diagonal``); the weights' Frobenius norms into ``norms``."""
    n = len(s)
    snorm = norm2(s)
    c3, c4 = leak(code, b3, dt, rpar, snorm), leak(code, b4, dt, rpar, snorm)
    g3, g4 = dt * b3, dt * b4
    sq = 0.0
    for k in range(len(psi)):
        for i in range(n):
            w = w_mn[k, i]
            w_mn[k, i] = w + (g3 * (psi[k] * s[i]) - c3 * w)
            sq += w_mn[k, i] * w_mn[k, i]
    norms[0] = project(w_mn.ravel(), code, rpar, sq)
    sq = 0.0
    for k in range(len(chi)):
        for i in range(n):
            for j in range(n):
                st = 0.0 if (diagonal and i != j) else g4 * (chi[k] * s[i] * u[j])
                w = w_m[k, i, j]
                w_m[k, i, j] = w + (st - c4 * w)
                sq += w_m[k, i, j] * w_m[k, i, j]
    norms[1] = project(w_m.ravel(), code, rpar, sq)


@njit(cache=True)
def mlp_hidden(qbar, mid, half, w1, c, fs, x, h):
    """``x`` scaled to [-1, 1], ``h = tanh(W1 x + c) fs``."""
    for i in range(len(x)):
        x[i] = (qbar[i] - mid[i]) / half[i]
    for k in range(len(h)):
        s = 0.0
        for i in range(len(x)):
            s += w1[k, i] * x[i]
        h[k] = math.tanh(s + c[k]) * fs


@njit(cache=True)
def mlp_terms(h, wa, wb, a, b):
    """``a = Wa^T h``, ``B_ij = WB[:, i, j] . h``."""
    n = len(a)
    a[:] = 0.0
    b[:] = 0.0
    for k in range(len(h)):
        for i in range(n):
            a[i] += wa[k, i] * h[k]
            for j in range(n):
                b[i, j] += h[k] * wb[k, i, j]


@njit(cache=True)
def mlp_update(s, u, dt, b3, b4, hg, fs, code, rpar, x, h, w1, c, wa, wb, dh, norms):
    """:meth:`MLPObserver.update`: the output weights by eqs. (29)-(30) with ``h`` as
    regressor, the hidden layer by backpropagation of ``s^T delta^``."""
    n = len(s)
    snorm = norm2(s)
    c3, c4 = leak(code, b3, dt, rpar, snorm), leak(code, b4, dt, rpar, snorm)
    g3, g4 = dt * b3, dt * b4
    for k in range(len(h)):  # the sensitivity, before the output weights move
        t = 0.0
        for i in range(n):
            t += wa[k, i] * s[i]
        t2 = 0.0
        for i in range(n):
            for j in range(n):
                t2 += wb[k, i, j] * s[i] * u[j]
        dh[k] = t + t2
    sa, sb = 0.0, 0.0
    for k in range(len(h)):
        for i in range(n):
            w = wa[k, i]
            wa[k, i] = w + (g3 * (h[k] * s[i]) - c3 * w)
            sa += wa[k, i] * wa[k, i]
            for j in range(n):
                w = wb[k, i, j]
                wb[k, i, j] = w + (g4 * (h[k] * s[i] * u[j]) - c4 * w)
                sb += wb[k, i, j] * wb[k, i, j]
    norms[0] = project(wa.ravel(), code, rpar, sa)
    norms[1] = project(wb.ravel(), code, rpar, sb)
    if hg > 0.0:
        for k in range(len(h)):
            th = h[k] / fs
            g = dt * hg * dh[k] * fs * (1.0 - th * th)
            for i in range(len(x)):
                w1[k, i] += g * x[i]
            c[k] += g


@njit(cache=True)
def law_stage(sat, e, de, ddq_ref, alpha, b1, b2, xi, textbook, m, nb, acc, v):
    """Eq. (13)'s bracket and ``v = N^ + M^ acc``; returns nothing, fills ``acc``, ``v``."""
    n = len(e)
    for i in range(n):
        r = de[i] + alpha[i] * e[i]
        acc[i] = ddq_ref[i] - b1[i] * sat(b2[i] * r) - xi[i] * np.sign(r)
        if textbook:
            acc[i] = acc[i] - alpha[i] * de[i]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += m[i, j] * acc[j]
        v[i] = nb[i] + s


@njit(cache=True)
def close_loop(m, a, b, v, u_prev, solve, det_min, u, dhat, kk, rhs, lu, perm):
    """``u`` from ``(I + M^ B) u = v - M^ a`` (``solve``), or with ``delta^`` from the
    previous sample's ``u``; ``dhat = a + B u``. Returns True on a loop fallback."""
    n = len(v)
    fallback = False
    if solve:
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += m[i, j] * a[j]
            rhs[i] = v[i] - s
            for j in range(n):
                s = 1.0 if i == j else 0.0
                for k in range(n):
                    s += m[i, k] * b[k, j]
                kk[i, j] = s
        det = lu_solve(kk, rhs, u, lu, perm)
        if abs(det) >= det_min:
            for i in range(n):
                s = a[i]
                for j in range(n):
                    s += b[i, j] * u[j]
                dhat[i] = s
            return False
        fallback = True
    for i in range(n):
        s = a[i]
        for j in range(n):
            s += b[i, j] * u_prev[j]
        dhat[i] = s
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += m[i, j] * dhat[j]
        u[i] = v[i] - s
    return fallback


@njit(cache=True)
def outside_all(x, bound):
    """:func:`scararepro.core.sim._outside`: -1 if every ``|x_i| <= bound``, NaN if one is
    NaN, else the largest ``|x_i|``."""
    inside = True
    big = 0.0
    for i in range(len(x)):
        if x[i] != x[i]:
            return x[i]
        if abs(x[i]) > bound:
            inside = False
        big = max(big, abs(x[i]))
    return -1.0 if inside else big


#: Slots of the kernel's integer state ``st``: the delay lines' positions, the noise draws
#: taken, the samples since the velocity estimate's last received angle.
S_SENS, S_CMD, S_DRAW, S_GAP = 0, 1, 2, 3


@njit(cache=True)
def sense_stage(q, dq, sens, d_meas, st, seen):
    """What reaches the controller at this sample: the state pushed ``d_meas`` samples ago
    (:class:`scararepro.core.hardware.DelayLine`), into ``seen = [q, dq]``."""
    n = len(q)
    if d_meas == 0:
        seen[:n] = q
        seen[n:] = dq
        return
    i = st[S_SENS]
    seen[:] = sens[i]
    sens[i, :n] = q
    sens[i, n:] = dq
    st[S_SENS] = (i + 1) % d_meas


@njit(cache=True)
def measure_stage(seen, stale, hwf, vel_on, noise, st, v_prev, v_y, qm, dqm):
    """``qm, dqm`` from ``seen`` (``sim._measure``: noise, quantisation; then the velocity
    estimate), or kept as they are on a stale sample (a fault on the measurement)."""
    n = len(qm)
    q_std, dq_std, q_step, dq_step, beta, ts = hwf[0], hwf[1], hwf[2], hwf[3], hwf[5], hwf[10]
    if stale:
        if vel_on:
            st[S_GAP] += 1
        return
    for i in range(n):
        qm[i], dqm[i] = seen[i], seen[n + i]
    if q_std > 0.0 or dq_std > 0.0:
        k = st[S_DRAW]
        for i in range(n):
            qm[i] = qm[i] + q_std * noise[k, i]
            dqm[i] = dqm[i] + dq_std * noise[k, n + i]
        st[S_DRAW] = k + 1
    if q_step > 0.0:
        for i in range(n):
            qm[i] = np.round(qm[i] / q_step) * q_step
    if dq_step > 0.0:
        for i in range(n):
            dqm[i] = np.round(dqm[i] / dq_step) * dq_step
    if vel_on:
        for i in range(n):
            x = (qm[i] - v_prev[i]) / (st[S_GAP] * ts)
            v_y[i] = v_y[i] + beta * (x - v_y[i])
            v_prev[i] = qm[i]
            dqm[i] = v_y[i]
        st[S_GAP] = 1


@njit(cache=True)
def command_stage(u, u_max, lost, u_sent):
    """The command the drive receives: ``u`` clipped to ``u_max`` (inf: none), or the last
    one sent when this sample's is lost (a fault on the command)."""
    for i in range(len(u)):
        if u[i] > u_max:
            u[i] = u_max
        elif u[i] < -u_max:
            u[i] = -u_max
        if lost:
            u[i] = u_sent[i]
        u_sent[i] = u[i]


@njit(cache=True)
def sample_check(u, e, w0, w1, e_max, w_max, vel_on, v_y, v_prev):
    """The divergence test at a sample (``sim._at_sample``): ``(code, value)``, 0 if all pass."""
    for i in range(len(u)):
        if not math.isfinite(u[i]):
            return sc_NONFINITE_U, math.nan
    val = outside_all(e, e_max)
    if val != -1.0:
        return sc_E_RANGE, val
    val = _outside2(w0, w1, w_max)
    if val != -1.0:
        return sc_W_RANGE, val
    if vel_on:
        for i in range(len(v_y)):
            if not (math.isfinite(v_y[i]) and math.isfinite(v_prev[i])):
                return sc_NONFINITE_VEL, math.nan
    return 0, 0.0


@njit(cache=True)
def plant_stage(fstep, model, dad, sub, u, cmd, d_cmd, st, ctrl, qpos, qvel, warn, q, dq,
                dq_max):  # fmt: skip
    """The command delay line, then ``sub`` ``mj_step`` with ``ctrl`` held; the new state
    into ``q, dq`` and the runaway test after the sample (``sim._TruePlant.runaway``)."""
    n = len(u)
    if d_cmd == 0:
        for i in range(n):
            ctrl[i] = u[i]
    else:
        i0 = st[S_CMD]
        for i in range(n):
            ctrl[i] = cmd[i0, i]
            cmd[i0, i] = u[i]
        st[S_CMD] = (i0 + 1) % d_cmd
    for _ in range(sub):
        fstep(model, dad)
    for i in range(n):
        q[i], dq[i] = qpos[i], qvel[i]
    for i in range(len(warn)):
        if warn[i] > 0:
            return sc_MUJOCO_RESET, math.nan
    for i in range(n):
        if not (math.isfinite(q[i]) and math.isfinite(dq[i])):
            return sc_NONFINITE_STATE, math.nan
    val = outside_all(dq, dq_max)
    if val != -1.0:
        return sc_DQ_MAX, val
    return 0, 0.0


@njit(cache=True)
def run_kernel(mj, nom, plant, ref, ctrl_f, ctrl_i, grnn, mlp, hwf, hwi, noise, faulty, out):
    """The sample loop (see :func:`scararepro.core.sim.simulate`), its stages in the
    reference loop's order. Returns ``(code, last, value, fallbacks)``: the divergence code
    (0: ran to the end), the number of samples stored, the offending value and the loop
    fallbacks."""
    fstep, fk, fcom, fcrb, fvel, fmul, frne, sat, asat = mj
    (mad, dad, nqpos, nqvel, nbias, damping, friction) = nom
    (p_before, p_after, pdad, qpos, qvel, ctrl, warn) = plant
    (t, q_ref, dq_ref, ddq_ref) = ref
    (alpha, b1, b2, xi, b3, b4, det_min) = ctrl_f
    (kind, textbook, solve, rcode) = ctrl_i
    (g_origin, g_scale, g_centres, c_origin, c_scale, c_centres, w_mn, w_m, gpar) = grnn
    (mid, half, w1, cb, wa, wb, mpar) = mlp
    u_max, t_change, e_max, w_max, dq_max, ts = hwf[4], hwf[6], hwf[7], hwf[8], hwf[9], hwf[10]
    (sub, d_meas, d_cmd, stale_meas, vel_on) = hwi
    (o_q, o_dq, o_e, o_r, o_u, o_dh, o_w) = out
    nsam, n = q_ref.shape
    spread, diagonal, rpar = gpar[0], gpar[1] != 0.0, gpar[2]
    hg, fs = mpar[0], mpar[1]
    # the trial's state and work arrays (allocated once)
    q, dq = qpos.copy(), qvel.copy()
    qm, dqm = q.copy(), dq.copy()
    e, de, r, s = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    m, nb, unit, col = np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n)
    acc, v, a, b = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n))
    u, u_prev, u_sent, dhat = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    kk, rhs, lu, perm = np.zeros((n, n)), np.zeros(n), np.zeros((n, n)), np.zeros(n, np.int64)
    qbar, xs, xc = np.zeros(2 * n), np.zeros(2 * n), np.zeros(n)
    psi, chi = np.zeros(g_centres.shape[0]), np.zeros(c_centres.shape[0])
    xm, hm, dhm = np.zeros(2 * n), np.zeros(w1.shape[0]), np.zeros(w1.shape[0])
    norms, seen = np.zeros(2), np.zeros(2 * n)
    sens = np.zeros((max(d_meas, 1), 2 * n))  # the lines start full: q(0), dq(0) / 0
    for i in range(d_meas):
        sens[i, :n] = q
        sens[i, n:] = dq
    cmd = np.zeros((max(d_cmd, 1), n))
    v_prev, v_y = q - ts * dq, dq.copy()
    st = np.zeros(4, np.int64)
    st[S_GAP] = 1
    fallbacks = 0
    for k in range(nsam):
        sense_stage(q, dq, sens, d_meas, st, seen)
        stale = faulty[k] and stale_meas
        measure_stage(seen, stale, hwf, vel_on, noise, st, v_prev, v_y, qm, dqm)
        for i in range(n):
            e[i] = qm[i] - q_ref[k, i]
            de[i] = dqm[i] - dq_ref[k, i]
            r[i] = de[i] + alpha[i] * e[i]
            qbar[i], qbar[n + i] = qm[i], dqm[i]
        # control: nominal model, law, observer terms, the algebraic loop
        nominal_stage(fk, fcom, fcrb, fvel, fmul, frne, mad, dad, nqpos, nqvel, nbias,
                      damping, friction, qm, dqm, m, nb, unit, col)  # fmt: skip
        law_stage(sat, e, de, ddq_ref[k], alpha, b1, b2, xi, textbook, m, nb, acc, v)
        if kind == OBS_GRNN:
            grnn_terms(qbar, g_origin, g_scale, g_centres, c_origin, c_scale, c_centres,
                       spread, diagonal, w_mn, w_m, xs, xc, psi, chi, a, b)  # fmt: skip
        elif kind == OBS_MLP:
            mlp_hidden(qbar, mid, half, w1, cb, fs, xm, hm)
            mlp_terms(hm, wa, wb, a, b)
        fallbacks += close_loop(m, a, b, v, u_prev, solve, det_min, u, dhat, kk, rhs, lu, perm)
        # adapt (no update inside a dead zone)
        hold = rcode == 3 and np.max(np.abs(r)) < rpar
        if kind != OBS_NONE and not hold:
            for i in range(n):
                s[i] = asat(b2[i] * r[i])
            if kind == OBS_GRNN:
                grnn_update(s, u, ts, b3, b4, diagonal, rcode, rpar, psi, chi, w_mn, w_m, norms)
            else:
                mlp_update(s, u, ts, b3, b4, hg, fs, rcode, rpar, xm, hm, w1, cb, wa, wb, dhm,
                           norms)  # fmt: skip
        u_prev[:] = u  # the unclipped command: the loop's delta^ of the next sample
        command_stage(u, u_max, faulty[k] and not stale_meas, u_sent)
        for i in range(n):  # record, then test the sample
            o_q[k, i], o_dq[k, i], o_e[k, i] = q[i], dq[i], e[i]
            o_r[k, i], o_u[k, i], o_dh[k, i] = r[i], u[i], dhat[i]
        o_w[k, 0], o_w[k, 1] = norms[0], norms[1]  # after the update (0: no observer)
        code, val = sample_check(u, e, norms[0], norms[1], e_max, w_max, vel_on, v_y, v_prev)
        if code != 0:
            return code, k + 1, val, fallbacks
        if k == nsam - 1:
            break
        model = p_before if t[k] < t_change else p_after
        code, val = plant_stage(fstep, model, pdad, sub, u, cmd, d_cmd, st, ctrl, qpos, qvel,
                                warn, q, dq, dq_max)  # fmt: skip
        if code != 0:
            return code, k + 1, val, fallbacks
    return 0, nsam, 0.0, fallbacks


@njit(cache=True)
def tip_stage(fk, mad, dad, qpos, xpos, xmat, body, off, q, out):
    """The tip point ``xpos + xmat off`` of ``body`` at each row of ``q`` into ``out``
    (:meth:`scararepro.core.robot.RobotPlant.tip`, by ``mj_kinematics`` on scratch data)."""
    for k in range(q.shape[0]):
        for i in range(q.shape[1]):
            qpos[i] = q[k, i]
        fk(mad, dad)
        for a in range(3):
            s = xpos[body, a]
            for b in range(3):
                s += xmat[body, 3 * a + b] * off[b]
            out[k, a] = s


def tips(plant: Any, q: np.ndarray) -> np.ndarray:
    """:func:`tip_stage` of ``plant`` (a :class:`RobotPlant`) at the rows of ``q``."""
    import mujoco

    m = plant.before
    s = mujoco.MjData(m)
    out = np.zeros((len(q), 3))
    q = np.ascontiguousarray(q, dtype=float)
    tip_stage(mujoco_functions()[1], m._address, s._address, s.qpos, s.xpos, s.xmat,
              plant.before.body(plant.desc.tip).id, np.asarray(plant.desc.tip_offset, float),
              q, out)  # fmt: skip
    return out


_outside2 = njit(cache=True)(sc.outside)
sc_NONFINITE_U, sc_E_RANGE, sc_W_RANGE = sc.NONFINITE_U, sc.E_RANGE, sc.W_RANGE
sc_NONFINITE_VEL, sc_NONFINITE_STATE = sc.NONFINITE_VEL, sc.NONFINITE_STATE
sc_DQ_MAX, sc_MUJOCO_RESET = sc.DQ_MAX, sc.MUJOCO_RESET


# ----------------------------------------------------------------------------- Python side
def unsupported_reason(cfg: TrialConfig) -> str | None:
    """Why the compiled n-joint loop cannot run ``cfg`` (one line), or None."""
    if cfg.robot == "sr800":
        return "the compiled n-joint loop runs described arms (robot:) only"
    from scararepro.core.robot import missing

    why = missing()
    if why:
        return why
    if cfg.plant.effects:  # the added effects of plugins (hardware.EFFECTS) are Python code
        kinds = ", ".join(repr(e.kind) for e in cfg.plant.effects)
        return f"hardware effect {kinds} (plant.effects) is not compiled"
    c = cfg.controller
    entry = ctl.CONTROLLERS.get(c.kind)
    if c.kind not in KINDS or entry is None or entry.engine_code != KINDS[c.kind]:
        return f"controller.kind {c.kind!r} is not compiled for n joints"
    if ctl.ROBUST_LAWS[c.robust.kind].engine_code not in (0, 1, 2, 3, 4):
        return f"controller.robust.kind {c.robust.kind!r} is not compiled"
    sat = satmod.SATURATIONS[cfg.saturation.kind]
    asat = satmod.adaptation_saturation(cfg.saturation.kind, c.adaptation_signal)
    for what, e in (("saturation.kind", sat), ("controller.adaptation_signal", asat)):
        if e is None or e.scalar is None:
            return f"{what}: {getattr(e, 'name', '?')!r} has no scalar form to compile"
    return None


def _vec(x, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()


def _own(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Writable C-contiguous float copies: numba compiles a kernel per array type, and a
    read-only array (the cached reference, an observer's origin) is another type."""
    return tuple(np.array(a, dtype=float, order="C") for a in arrays)


def nominal_mujoco(setup: Any, h: float) -> Any:
    """The nominal model as a MuJoCo model: the cleaned description unperturbed (no
    payload, masses as given, Pinocchio's armature), gravity as the description's."""
    from scararepro.core import robot as rb

    arm = tuple(float(x) for x in np.asarray(setup.nominal.model.armature))
    return rb.mujoco_model(setup.desc, h, rb.PlantFields(armature=arm))


class NominalStage:
    """:func:`nominal_stage` callable from Python (the tests' cross-check with Pinocchio)."""

    def __init__(self, setup: Any, h: float) -> None:
        import mujoco

        self.model = nominal_mujoco(setup, h)
        self.data = mujoco.MjData(self.model)
        self.damping = np.asarray(setup.nominal.damping, dtype=float)
        self.friction = np.asarray(setup.nominal.friction, dtype=float)
        self.n = setup.desc.n

    def args(self) -> tuple:
        d = self.data
        return (self.model._address, d._address, d.qpos, d.qvel, d.qfrc_bias, self.damping,
                self.friction)  # fmt: skip

    def __call__(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        f = mujoco_functions()
        n = self.n
        m, nb = np.zeros((n, n)), np.zeros(n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
            args = (*f[1:], *self.args(), np.asarray(q, float), np.asarray(dq, float), m, nb)
            nominal_stage(*args, np.zeros(n), np.zeros(n))  # type: ignore[call-arg]
        return m, nb


def warmup(cfg: TrialConfig) -> float:
    """Compile (or load from numba's cache) the kernel for ``cfg``'s types by a two-sample
    trial; returns the seconds it took (a process's one-off cost, 0.1 s afterwards)."""
    t0 = time.perf_counter()
    short = cfg.model_copy(
        update={"timing": cfg.timing.model_copy(update={"T": 2.0 * cfg.timing.Ts})}
    )
    try:
        simulate(short)
    except ValueError:  # the full trial reports its own problem
        pass
    return time.perf_counter() - t0


def simulate(cfg: TrialConfig, progress=None) -> sc.SimResult:
    """Run one trial of a described arm on the compiled loop; the reference's
    :class:`SimResult`. Raises ``ValueError`` if :func:`unsupported_reason` or the plant
    refuses it."""
    why = sc.plant_problem(cfg)
    if why:
        raise ValueError(why)
    why = unsupported_reason(cfg)
    if why:
        raise ValueError(why)
    from scararepro.core.robot import RobotPlant

    ts, sub = cfg.timing.Ts, cfg.timing.substeps
    k_total = sc.n_samples(cfg)
    t, q_ref, dq_ref, ddq_ref, lo, hi = sc.reference_arrays(cfg)
    setup = sc.robot_setup(cfg)
    assert setup is not None
    n = q_ref.shape[1]
    nsam = k_total + 1
    trj = setup.trajectory
    c = cfg.controller
    # the observer's initial state, built as the reference loop builds it
    ref = np.hstack([q_ref, dq_ref])
    smc = ctl.SMC(c, cfg.saturation.kind, lo, hi, nominal=setup.nominal, reference=ref)
    obs = smc.observer
    kind = KINDS[c.kind]
    e0, e00, e000 = np.zeros((1, 1)), np.zeros((1, 1, 1)), np.zeros(1)
    if kind == OBS_GRNN:
        assert isinstance(obs, ctl.GRNNObserver)
        diag = float(c.grnn.input_coupling == "diagonal")
        grnn = (*_own(obs.origin, obs.scale, obs.centres, obs.chi_origin, obs.chi_scale,
                      obs.chi_centres, obs.w_mn, obs.w_m),
                np.array([c.grnn.spread, diag, 0.0]))  # fmt: skip
    else:
        grnn = (np.ones(2 * n), np.ones(2 * n), np.zeros((1, 2 * n)), np.ones(n), np.ones(n),
                np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n, n)), np.zeros(3))  # fmt: skip
    if kind == OBS_MLP:
        assert isinstance(obs, ctl.MLPObserver)
        mlp = (*_own(obs.mid, obs.half, obs.w1, obs.c, obs.wa, obs.wb),
               np.array([c.mlp.hidden_gain, obs.feature_scale]))  # fmt: skip
    else:
        mlp = (e000, e000, e0, e000, e0, e00, np.array([0.0, 1.0]))
    rb = c.robust
    rcode = int(ctl.ROBUST_LAWS[rb.kind].engine_code or 0)
    rpar = {1: rb.sigma, 2: rb.nu, 3: rb.d0, 4: rb.bound or math.inf}.get(rcode, 0.0)
    grnn[8][2] = rpar
    gv = c.gains
    ctrl_f = (_vec(smc.alpha, n), _vec(smc.b1, n), _vec(smc.b2, n), _vec(smc.xi, n),
              float(gv.b3), float(gv.b4), ctl.LOOP_DET_MIN)  # fmt: skip
    ctrl_i = (kind, c.law_form == "textbook", c.loop == "solve", rcode)
    # the plant: the reference's RobotPlant, reset to the initial state
    h = ts / sub
    plant = RobotPlant(setup.desc, h, setup.before, setup.after)
    q0 = q_ref[0] + np.asarray(trj.initial_error)
    dq0 = dq_ref[0] + np.asarray(trj.initial_velocity_error)
    plant.reset(q0, dq0)
    d = plant.data
    plant_t = (plant.before._address, plant.after._address, d._address, d.qpos, d.qvel,
               d.ctrl, plant.bad_values)  # fmt: skip
    nom = NominalStage(setup, h)
    pc = cfg.plant
    nz, qz = pc.noise, pc.quantisation
    rng = np.random.default_rng(cfg.timing.seed)
    noise = np.zeros((1, 2 * n))
    if nz.q_std > 0.0 or nz.dq_std > 0.0:  # the reference's draws, one row per measurement
        noise = rng.standard_normal((nsam, 2 * n))
    vel_on = pc.velocity.estimate == "difference"
    beta = hw.lowpass_gain(pc.velocity.cutoff, ts) if vel_on else 1.0
    pay = pc.payload
    t_change = pay.change.time if pay.change is not None else math.inf
    u_max = math.inf if pc.u_max is None else float(pc.u_max)
    hwf = (float(nz.q_std), float(nz.dq_std), float(qz.q_step), float(qz.dq_step), u_max,
           beta, float(t_change), float(pc.e_max), float(pc.w_max), float(pc.dq_max),
           ts)  # fmt: skip
    hwi = (int(sub), int(pc.delay.measurement), int(pc.delay.command),
           cfg.faults.target == "measurement", vel_on)  # fmt: skip
    faulty = np.asarray(sc.fault_mask(cfg, nsam), dtype=np.bool_)
    out = tuple(np.zeros((nsam, n)) for _ in range(6)) + (np.zeros((nsam, 2)),)
    f = mujoco_functions()
    sat = compiled_scalar(satmod.SATURATIONS[cfg.saturation.kind])
    asat_entry = satmod.adaptation_saturation(cfg.saturation.kind, c.adaptation_signal)
    assert asat_entry is not None
    mj = (*f, sat, compiled_scalar(asat_entry))
    with warnings.catch_warnings():  # numba's note that first-class functions are new
        warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
        code, last, val, fallbacks = run_kernel(
            mj, nom.args(), plant_t, _own(t, q_ref, dq_ref, ddq_ref), ctrl_f, ctrl_i, grnn, mlp,
            hwf, hwi, noise, faulty, out,
        )  # fmt: skip
        tip, tip_ref = tips(plant, out[0][:last]), tips(plant, q_ref[:last])
    status, when, reason = "ok", None, None
    if code != 0:
        status = "diverged"
        at = last - 1 if code in sc.AT_SAMPLE else last
        when = float(t[at])
        reason = sc.divergence_reason(int(code), float(val), cfg)
    sl = slice(0, last)
    o_q, o_dq, o_e, o_r, o_u, o_dh, o_w = out
    if progress is not None:
        progress(k_total, k_total)
    return sc.SimResult(
        t=t[sl], q=o_q[sl], dq=o_dq[sl], q_ref=q_ref[sl], dq_ref=dq_ref[sl], e=o_e[sl],
        r=o_r[sl], u=o_u[sl], delta_hat=o_dh[sl], w_norms=o_w[sl], links=pc.link_lengths,
        status=status, diverged_at=when, reason=reason, loop_fallbacks=int(fallbacks),
        tip=tip, tip_ref=tip_ref,
    )  # fmt: skip
