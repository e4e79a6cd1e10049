"""Reference trajectories: analytic derivatives vs finite differences, IK, smooth start."""

from __future__ import annotations

import numpy as np
import pytest

from scararepro.config import CartesianLissajous, JointLissajous
from scararepro.core.model import forward_kinematics
from scararepro.core.trajectories import (
    inverse_kinematics,
    reference,
    reference_range,
    unreachable,
)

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


# --------------------------------------------------------------------------- issue 13
LINKS = (0.5, 0.25)  # reach 0.25 m <= |p| <= 0.75 m, both exact in binary


def _cart(centre, amplitude, phase=(0.0, 0.0), omega=(1.0, 1.0)):
    return CartesianLissajous(
        space="cartesian",
        centre=centre,
        amplitude=amplitude,
        omega=omega,
        phase=phase,
        link_lengths=LINKS,
    )


def test_unreachable_names_the_first_sample_out_of_reach():
    """x = 0.6 + 0.2 sin t leaves |p| <= 0.75 when sin t > 0.75, i.e. after
    asin(0.75) = 0.848 s: at Ts = 0.01 the first sample out is t = 0.85 s."""
    assert np.sin(0.84) < 0.75 < np.sin(0.85)  # (the premise, by numpy)
    trj = _cart((0.6, 0.0), (0.2, 0.0))
    assert unreachable(trj, 0.84, 0.01) is None  # the last sample in reach is the last one
    r = 0.6 + 0.2 * np.sin(0.85)
    assert unreachable(trj, 0.85, 0.01) == (
        f"the tip leaves the arm's reach 0.25 m <= |p| <= 0.75 m (|p| = {r:.3g} m at t = 0.85 s)"
    )
    # inside the inner radius: x = 0.3 - 0.2 sin t < 0.25 after asin(0.25) = 0.2527 s
    inner = unreachable(_cart((0.3, 0.0), (0.2, 0.0), phase=(np.pi, 0.0)), 1.0, 0.01)
    assert inner is not None and inner.endswith(
        f"(|p| = {0.3 - 0.2 * np.sin(0.26):.3g} m at t = 0.26 s)"
    )


def test_a_joint_or_default_cartesian_reference_is_reachable():
    assert unreachable(JointLissajous(), 5.0, 0.01) is None
    assert unreachable(CartesianLissajous(space="cartesian"), 10.0, 0.01) is None


@pytest.mark.parametrize(("centre", "phase"), [(0.625, np.pi / 2), (0.375, -np.pi / 2)])
def test_the_reach_boundary_itself_is_a_singularity_not_out_of_reach(centre, phase):
    """At |p| = l1 + l2 (stretched) or |l1 - l2| (folded) the arm still reaches the point,
    with sin(q2) = 0: the singularity message, not the reach one (t = 0: x = 0.75 or 0.25
    exactly, cos(q2) = +-1 exactly)."""
    trj = _cart((centre, 0.0), (0.125, 0.0), phase=(phase, 0.0))
    assert unreachable(trj, 0.1, 0.01) == (
        "Cartesian reference passes through a kinematic singularity"
    )


def test_ik_refuses_a_point_just_outside_and_defaults_to_elbow_up():
    with pytest.raises(ValueError, match="^Cartesian reference leaves the reachable workspace$"):
        inverse_kinematics(np.array([[0.76, 0.0]]), LINKS)  # cos(q2) = 1.06
    q = inverse_kinematics(np.array([[0.5, 0.2]]), LINKS)
    assert q[0, 1] > 0  # elbow up
    # by hand, law of cosines: cos(q2) = (0.29 - 0.3125) / 0.25 = -0.09
    assert q[0, 1] == pytest.approx(np.arccos(-0.09), rel=1e-14)


def test_before_a_smooth_start_the_reference_rests_at_the_centre():
    trj = CASES["joint-smooth"]
    q, dq, ddq = reference(trj, np.array([-0.5, -0.01]))
    np.testing.assert_array_equal(q, [trj.centre, trj.centre])
    assert not dq.any() and not ddq.any()


def _range_by_hand(c, a, w, ph, span, n=2001):
    t = np.linspace(0.0, span, n)[:, None]
    c, a, w, ph = (np.asarray(v) for v in (c, a, w, ph))
    x = np.hstack([c + a * np.sin(w * t + ph), a * w * np.cos(w * t + ph)])
    return x.min(axis=0), x.max(axis=0)


@pytest.mark.parametrize(
    ("omega", "T", "span"),
    [
        ((0.5, -2.0), 1.0, 4 * np.pi),  # the slowest |w| sets the window: 2 pi / 0.5
        ((0.0, 2.0), 1.0, np.pi),  # a zero frequency is left out
        ((0.0, 0.0), 3.0, 3.0),  # no frequency: the trial's length
        ((3.0, 4.0), 10.0, 10.0),  # a long trial keeps its own length
    ],
)
def test_reference_range_samples_the_window_by_hand(omega, T, span):
    c, a, ph = (0.1, -0.2), (0.3, 0.2), (0.4, 1.0)
    trj = JointLissajous(centre=c, amplitude=a, omega=omega, phase=ph)
    lo, hi = reference_range(trj, T)
    want_lo, want_hi = _range_by_hand(c, a, omega, ph, span)
    np.testing.assert_allclose(lo, want_lo, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hi, want_hi, rtol=1e-12, atol=1e-15)
