"""Reference trajectories: analytic derivatives vs finite differences, IK, smooth start."""

from __future__ import annotations

import numpy as np
import pytest

from scararepro.config import CartesianLissajous, JointLissajous
from scararepro.core.model import forward_kinematics
from scararepro.core.trajectories import inverse_kinematics, reference, reference_range

SMOOTH = {"smooth_start": {"duration": 1.5}}
CASES = {
    "joint": JointLissajous(),
    "joint-smooth": JointLissajous.model_validate(SMOOTH),
    "joint-phase": JointLissajous(phase=(0.3, -1.1), amplitude=(0.7, 0.2)),
    "cart-up": CartesianLissajous(space="cartesian"),
    "cart-down": CartesianLissajous(space="cartesian", elbow="down"),
    "cart-up-smooth": CartesianLissajous.model_validate({"space": "cartesian", **SMOOTH}),
    "cart-down-smooth": CartesianLissajous.model_validate(
        {"space": "cartesian", "elbow": "down", **SMOOTH}
    ),
}
T_GRID = np.linspace(0.0, 6.0, 241)  # spans the ramp's end (1.5 s) and both periods' halves


def _grid(trj):
    """T_GRID, without the ramp's ends for a smooth start: the quintic is C2, so the third
    derivative jumps at t = 0 and t = duration and a central difference of ddq is only
    O(h) within h of them."""
    if trj.smooth_start is None:
        return T_GRID
    d = trj.smooth_start.duration
    return T_GRID[(np.abs(T_GRID) > 0.02) & (np.abs(T_GRID - d) > 0.02)]


def _fd_errors(trj, h):
    t = _grid(trj)
    q_p, dq_p, _ = reference(trj, t + h)
    q_m, dq_m, _ = reference(trj, t - h)
    _, dq, ddq = reference(trj, t)
    return (
        np.abs((q_p - q_m) / (2 * h) - dq).max(),
        np.abs((dq_p - dq_m) / (2 * h) - ddq).max(),
    )


@pytest.mark.parametrize("name", sorted(CASES))
def test_derivatives_match_central_differences(name):
    trj = CASES[name]
    h = 1e-3
    # Central difference error is (h^2/6) max|f'''| (+ roundoff eps |f| / h, ~1e-13 here).
    # Scale of f''' from a coarse difference of the analytic ddq (and of its own FD for
    # dddq): a generous factor 2 covers the coarse estimate.
    t = _grid(trj)
    _, _, ddq = reference(trj, t)
    _, _, ddq_p = reference(trj, t + 1e-2)
    _, _, ddq_m = reference(trj, t - 1e-2)
    jerk = np.abs((ddq_p - ddq_m) / 2e-2).max()
    snap = np.abs((ddq_p - 2 * ddq + ddq_m) / 1e-4).max()
    err_dq, err_ddq = _fd_errors(trj, h)
    assert err_dq <= 2 * h * h / 6 * jerk + 1e-10, f"{name}: dq_ref vs FD of q_ref: {err_dq:.3g}"
    assert err_ddq <= 2 * h * h / 6 * snap + 1e-10, f"{name}: ddq_ref vs FD: {err_ddq:.3g}"
    # and the error is truly second order (ratio 4 for h -> h/2), not a coincidence of size
    e2 = _fd_errors(trj, h / 2)
    for k, label in enumerate(("dq", "ddq")):
        ratio = (err_dq, err_ddq)[k] / e2[k]
        assert 3.0 < ratio < 5.0, f"{name}: {label} FD error ratio {ratio:.2f}, expected 4"


@pytest.mark.parametrize("name", ["cart-up", "cart-down", "cart-up-smooth", "cart-down-smooth"])
def test_cartesian_ik_round_trips_through_forward_kinematics(name):
    trj = CASES[name]
    q, _, _ = reference(trj, T_GRID)
    s = np.ones_like(T_GRID)
    if trj.smooth_start is not None:
        tau = np.clip(T_GRID / trj.smooth_start.duration, 0, 1)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    c, a, w, ph = (np.asarray(v) for v in (trj.centre, trj.amplitude, trj.omega, trj.phase))
    p = c + s[:, None] * a * np.sin(w * T_GRID[:, None] + ph)
    np.testing.assert_allclose(forward_kinematics(q, trj.link_lengths), p, atol=1e-12)
    assert np.all(q[:, 1] > 0) if trj.elbow == "up" else np.all(q[:, 1] < 0)
    np.testing.assert_allclose(inverse_kinematics(p, trj.link_lengths, trj.elbow), q, atol=1e-12)


def test_ik_refuses_unreachable_points():
    with pytest.raises(ValueError, match="workspace"):
        inverse_kinematics(np.array([[2.0, 0.0]]), (0.445, 0.355))


@pytest.mark.parametrize("name", ["joint-smooth", "cart-up-smooth", "cart-down-smooth"])
def test_smooth_start_begins_at_rest_at_the_centre(name):
    trj = CASES[name]
    q, dq, ddq = reference(trj, np.array([0.0]))
    if isinstance(trj, CartesianLissajous):
        np.testing.assert_allclose(
            forward_kinematics(q[0], trj.link_lengths), trj.centre, atol=1e-15
        )
    else:
        np.testing.assert_allclose(q[0], trj.centre, atol=0)
    np.testing.assert_allclose(dq[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(ddq[0], 0.0, atol=1e-15)  # quintic ramp is C2 at 0
    # after the ramp it is the plain Lissajous
    plain = trj.model_copy(update={"smooth_start": None})
    t_after = np.linspace(1.5, 4.0, 11)
    for a, b in zip(reference(trj, t_after), reference(plain, t_after), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_reference_range_brackets_the_reference():
    trj = CASES["joint"]
    lo, hi = reference_range(trj, 10.0)
    np.testing.assert_allclose(lo[:2], np.asarray(trj.centre) - trj.amplitude, atol=1e-5)
    np.testing.assert_allclose(hi[:2], np.asarray(trj.centre) + trj.amplitude, atol=1e-5)
    aw = np.asarray(trj.amplitude) * trj.omega
    np.testing.assert_allclose(hi[2:], aw, rtol=1e-5)
