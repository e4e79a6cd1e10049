"""Reference trajectories ``q_ref(t), dq_ref(t), ddq_ref(t)``, all analytic.

Two Lissajous "8" forms:

* joint space: ``q_i = c_i + s(t) A_i sin(w_i t + phi_i)``;
* Cartesian: the tip follows ``p = c + s(t) A sin(w t + phi)`` and the joints come from
  closed-form inverse kinematics (elbow ``up``: ``q2 > 0``), with ``dq = J^{-1} dp`` and
  ``ddq = J^{-1} (ddp - dJ dq)``.

``s(t)`` is an optional quintic smooth start, ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` with
``tau = t / duration`` (C2 at both ends), and 1 without one.

Examples
--------
>>> import numpy as np
>>> from scararepro.config import JointLissajous
>>> q, dq, ddq = reference(JointLissajous(), np.array([0.0]))
>>> q.shape, dq.shape
((1, 2), (1, 2))
"""

from __future__ import annotations

import numpy as np

from scararepro.config import CartesianLissajous, JointLissajous, PluginTrajectory
from scararepro.core.trajectory_registry import TRAJECTORIES


def _ramp(t: np.ndarray, trj: JointLissajous | CartesianLissajous) -> tuple[np.ndarray, ...]:
    if trj.smooth_start is None:
        one = np.ones_like(t)
        return one, np.zeros_like(t), np.zeros_like(t)
    dur = trj.smooth_start.duration
    tau = np.clip(t / dur, 0.0, 1.0)
    inside = (t < dur).astype(float)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = inside * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / dur
    dds = inside * (60 * tau - 180 * tau**2 + 120 * tau**3) / dur**2
    return s, ds, dds


def _lissajous(
    t: np.ndarray, trj: JointLissajous | CartesianLissajous
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre + ramped sinusoid and its first two derivatives, each shape (N, 2)."""
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    c = np.asarray(trj.centre)
    a = np.asarray(trj.amplitude)
    w = np.asarray(trj.omega)
    ph = np.asarray(trj.phase)
    g = a * np.sin(w * t + ph)
    dg = a * w * np.cos(w * t + ph)
    ddg = -a * w * w * np.sin(w * t + ph)
    s, ds, dds = _ramp(t, trj)
    return c + s * g, ds * g + s * dg, dds * g + 2 * ds * dg + s * ddg


def inverse_kinematics(p: np.ndarray, links: tuple[float, float], elbow: str = "up") -> np.ndarray:
    """Joint angles for tip positions ``p`` (shape (N, 2)) [m] -> (N, 2) [rad].

    Raises ValueError when a point lies outside the annulus the arm can reach.
    """
    l1, l2 = links
    x, y = p[:, 0], p[:, 1]
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if np.any(np.abs(c2) > 1.0):
        raise ValueError("Cartesian reference leaves the reachable workspace")
    sign = 1.0 if elbow == "up" else -1.0
    q2 = sign * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=1)


def _cartesian(trj: CartesianLissajous, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p, dp, ddp = _lissajous(t, trj)
    l1, l2 = trj.link_lengths
    q = inverse_kinematics(p, trj.link_lengths, trj.elbow)
    q1, q2 = q[:, 0], q[:, 1]
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
    j21, j22 = l1 * c1 + l2 * c12, l2 * c12
    det = j11 * j22 - j12 * j21  # = l1 l2 sin(q2)
    if np.any(np.abs(det) < 1e-9):
        raise ValueError("Cartesian reference passes through a kinematic singularity")

    def solve(v: np.ndarray) -> np.ndarray:
        return np.stack(
            [(j22 * v[:, 0] - j12 * v[:, 1]) / det, (-j21 * v[:, 0] + j11 * v[:, 1]) / det], 1
        )

    dq = solve(dp)
    w1, w12 = dq[:, 0], dq[:, 0] + dq[:, 1]
    jd11 = -l1 * c1 * w1 - l2 * c12 * w12
    jd12 = -l2 * c12 * w12
    jd21 = -l1 * s1 * w1 - l2 * s12 * w12
    jd22 = -l2 * s12 * w12
    jdq = np.stack([jd11 * dq[:, 0] + jd12 * dq[:, 1], jd21 * dq[:, 0] + jd22 * dq[:, 1]], 1)
    ddq = solve(ddp - jdq)
    return q, dq, ddq


def unreachable(
    trj: JointLissajous | CartesianLissajous | PluginTrajectory, T: float, Ts: float
) -> str | None:
    """Why a Cartesian reference cannot be tracked over ``[0, T]`` sampled at ``Ts``, or None.

    The tip must stay in the annulus ``|l1 - l2| <= |p| <= l1 + l2`` [m] and off the
    singularity ``sin(q2) = 0``; a joint reference is always None.

    >>> from scararepro.config import CartesianLissajous
    >>> unreachable(CartesianLissajous(space="cartesian"), 1.0, 0.001) is None
    True
    >>> unreachable(CartesianLissajous(space="cartesian", centre=(2.0, 0.0)), 1.0, 0.001)
    "the tip leaves the arm's reach 0.09 m <= |p| <= 0.8 m (|p| = 2 m at t = 0 s)"
    """
    if not isinstance(trj, CartesianLissajous):
        return None
    t = np.arange(int(round(T / Ts)) + 1) * Ts
    p = _lissajous(t, trj)[0]
    r = np.hypot(p[:, 0], p[:, 1])
    l1, l2 = trj.link_lengths
    lo, hi = abs(l1 - l2), l1 + l2
    out = (r > hi) | (r < lo)
    if out.any():
        i = int(np.argmax(out))
        return (
            f"the tip leaves the arm's reach {lo:.3g} m <= |p| <= {hi:.3g} m "
            f"(|p| = {r[i]:.3g} m at t = {t[i]:.6g} s)"
        )
    try:
        _cartesian(trj, t)
    except ValueError as exc:
        return str(exc)
    return None


def reference(
    trj: JointLissajous | CartesianLissajous | PluginTrajectory, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q_ref, dq_ref, ddq_ref)`` at times ``t`` [s], each shape (len(t), 2).

    A plugin's reference (``trajectory.space`` registered in
    :data:`~scararepro.core.trajectory_registry.TRAJECTORIES`) is its function's arrays."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if isinstance(trj, PluginTrajectory):
        q, dq, ddq = TRAJECTORIES[trj.space].fn(t, trj.options)
        return (np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                np.asarray(ddq, dtype=float))  # fmt: skip
    if isinstance(trj, CartesianLissajous):
        return _cartesian(trj, t)
    return _lissajous(t, trj)


def reference_range(
    trj: JointLissajous | CartesianLissajous | PluginTrajectory, T: float, n: int = 2001
) -> tuple[np.ndarray, np.ndarray]:
    """Per-coordinate ``(lo, hi)`` of ``[q1, q2, dq1, dq2]`` over the reference.

    The window is ``[0, max(T, 2 pi / w_min)]`` (``w_min`` the slowest nonzero frequency), so
    a trial shorter than one period gets the same observer scaling as a long one; a
    plugin's reference, which has no frequency, over ``[0, T]``.
    """
    if isinstance(trj, PluginTrajectory):
        q, dq, _ = reference(trj, np.linspace(0.0, T, n))
        x = np.hstack([q, dq])
        return x.min(axis=0), x.max(axis=0)
    w = np.abs(np.asarray(trj.omega, dtype=float))
    w = w[w > 0]
    span = max(T, float(2.0 * np.pi / w.min())) if w.size else T
    t = np.linspace(0.0, span, n)
    q, dq, _ = reference(trj, t)
    x = np.hstack([q, dq])
    return x.min(axis=0), x.max(axis=0)
