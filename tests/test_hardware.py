"""Oracles for the hardware effects of the true plant (issue 14; docs/model.md 2.3a-2.3e).

Each is checked against something the code under test does not compute itself: a closed
form, scipy's ODE solver or filter, an energy balance, or a replay of the recorded
command through the plain RK4 plant.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.signal import lfilter

from scararepro.config import TrialConfig, load_experiment
from scararepro.core import hardware as hw
from scararepro.core.model import frictionless, mass_matrix, nominal_params
from scararepro.core.scenario import plant_params, plant_problem
from scararepro.core.sim import rk4_step, simulate

PAPER = Path(__file__).resolve().parents[1] / "scararepro" / "data" / "configs" / "paper"


def _paper(*sets: str) -> TrialConfig:
    return load_experiment(PAPER / "exp2-saturations.yaml", ["timing.T=1", *sets]).trials[0]


# ----------------------------------------------------------------------------- the drive
def test_lag_step_response_is_the_closed_form():
    wc = 2 * math.pi * 20.0
    for s in (0.0, 1e-4, 1e-3, 0.01, 0.05):
        assert hw.lag_torque(0.0, 1.0, s, wc, math.inf) == pytest.approx(
            1.0 - math.exp(-wc * s), abs=1e-15
        )


def test_pure_rate_limit_ramps_then_holds():
    assert hw.lag_torque(0.0, 1.0, 0.25e-3, math.inf, 1000.0) == pytest.approx(0.25)
    assert hw.lag_torque(0.0, 1.0, 2e-3, math.inf, 1000.0) == 1.0
    assert hw.lag_torque(0.3, -1.0, 1e-3, math.inf, 1000.0) == pytest.approx(-0.7)
    assert hw.lag_torque(0.3, -1.0, 1e-3, math.inf, math.inf) == -1.0


@settings(max_examples=40, deadline=None)
@given(
    tau0=st.floats(-5, 5),
    u=st.floats(-5, 5),
    f=st.floats(1.0, 300.0),
    rate=st.floats(10.0, 5000.0),
    s=st.one_of(st.just(0.0), st.floats(1e-6, 0.02)),
)
def test_lag_with_rate_limit_solves_its_ode(tau0, u, f, rate, s):
    """Against scipy's adaptive integration of tau' = clip(wc (u - tau), -R, R)."""
    wc = 2 * math.pi * f
    if s == 0.0:
        assert hw.lag_torque(tau0, u, s, wc, rate) == pytest.approx(tau0, abs=1e-14)
        return
    sol = solve_ivp(
        lambda _t, y: [min(max(wc * (u - y[0]), -rate), rate)],
        (0.0, s),
        [tau0],
        rtol=1e-11,
        atol=1e-12,
        max_step=s / 50,
    )
    assert hw.lag_torque(tau0, u, s, wc, rate) == pytest.approx(sol.y[0, -1], abs=1e-7)


def test_drive_shapes_the_torque_the_plant_receives():
    """A closed loop with a lag: the stored command replayed through the closed-form lag
    and a plain RK4 plant (evaluated at the stage times) gives the stored states."""
    cfg = _paper("plant.actuator.bandwidth=[15, 40]", "plant.friction.coulomb_scale=0")
    res = simulate(cfg)
    p = plant_params(cfg, cfg.plant.payload.mass)
    ts, wc = cfg.timing.Ts, (2 * math.pi * 15, 2 * math.pi * 40)
    q, dq, tau0 = res.q[0].copy(), res.dq[0].copy(), np.zeros(2)
    from scararepro.core.model import forward_dynamics

    for k in range(len(res.t) - 1):
        u = res.u[k]

        def tq(s, tau0=tau0, u=u):
            return np.array([hw.lag_torque(tau0[i], u[i], s, wc[i], math.inf) for i in (0, 1)])

        a, m, b = tq(0.0), tq(ts / 2), tq(ts)
        k1v = forward_dynamics(q, dq, a, p)
        k2q = dq + ts / 2 * k1v
        k2v = forward_dynamics(q + ts / 2 * dq, k2q, m, p)
        k3q = dq + ts / 2 * k2v
        k3v = forward_dynamics(q + ts / 2 * k2q, k3q, m, p)
        k4q = dq + ts * k3v
        k4v = forward_dynamics(q + ts * k3q, k4q, b, p)
        q = q + ts / 6 * (dq + 2 * k2q + 2 * k3q + k4q)
        dq = dq + ts / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        tau0 = b
        np.testing.assert_allclose(q, res.q[k + 1], rtol=0, atol=1e-12)


def test_a_fast_drive_tends_to_the_ideal_plant():
    """First order in the lag's time constant: ten times the bandwidth, about a tenth of
    the gap to the ideal plant (each at the RK4 step its bandwidth needs)."""
    gaps = []
    for f in (20.0, 200.0, 2000.0):
        sub = math.ceil(2 * math.pi * f * 1e-3 / 2)
        ideal = simulate(_paper("timing.T=0.5", f"timing.substeps={sub}"))
        r = simulate(
            _paper("timing.T=0.5", f"timing.substeps={sub}", f"plant.actuator.bandwidth={f}")
        )
        gaps.append(np.max(np.abs(r.q - ideal.q)))
    assert 7 < gaps[0] / gaps[1] < 13 and 7 < gaps[1] / gaps[2] < 13, gaps


def test_a_lag_faster_than_the_rk4_step_is_refused():
    """RK4 would turn it into a spurious lag of ~h/6 whatever the bandwidth."""
    why = plant_problem(_paper("plant.actuator.bandwidth=1000"))
    assert why and "timing.substeps to at least 4" in why
    assert plant_problem(_paper("plant.actuator.bandwidth=1000", "timing.substeps=4")) is None


# ----------------------------------------------------------------------------- delays
def test_delay_line_returns_what_was_pushed_n_pushes_ago():
    line = hw.DelayLine(3, -1)
    assert [line.push(i) for i in range(7)] == [-1, -1, -1, 0, 1, 2, 3]
    assert [hw.DelayLine(0, None).push(i) for i in range(3)] == [0, 1, 2]


@pytest.mark.parametrize("d", [1, 3])
def test_command_delay_shifts_the_applied_command_by_exactly_d_samples(d):
    """Replaying the recorded command d samples late through the plain RK4 plant (zeros
    first) reproduces the recorded trajectory bit for bit."""
    cfg = _paper(f"plant.delay.command={d}")
    res = simulate(cfg)
    p = plant_params(cfg, cfg.plant.payload.mass)
    q, dq = res.q[0].copy(), res.dq[0].copy()
    for k in range(len(res.t) - 1):
        u = res.u[k - d] if k >= d else np.zeros(2)
        q, dq = rk4_step(q, dq, u, p, cfg.timing.Ts)
        assert np.array_equal(q, res.q[k + 1]) and np.array_equal(dq, res.dq[k + 1])


def test_measurement_delay_shows_the_controller_the_state_of_m_samples_ago():
    m = 4
    res = simulate(_paper(f"plant.delay.measurement={m}"))
    assert np.array_equal(res.e[m:], res.q[:-m] - res.q_ref[m:])
    assert np.array_equal(res.e[:m], res.q[0] - res.q_ref[:m])


# ----------------------------------------------------------------------------- velocity
def _seen_velocity(res, alpha):
    return (res.r - alpha * res.e) + res.dq_ref  # r = de + alpha e, de = dq_m - dq_ref


def test_difference_velocity_is_the_backward_difference_of_the_angle():
    cfg = _paper("plant.velocity.estimate=difference")
    res = simulate(cfg)
    dqm = _seen_velocity(res, np.array(cfg.controller.gains.alpha))
    back = np.diff(res.q, axis=0) / cfg.timing.Ts
    np.testing.assert_allclose(dqm[1:], back, rtol=0, atol=1e-9)
    np.testing.assert_allclose(dqm[0], res.dq[0], atol=1e-9)


def test_filtered_difference_is_a_first_order_lowpass():
    """Against scipy.signal.lfilter of the exact discretisation of 1 / (1 + s / wc)."""
    cut, ts = 40.0, 0.001
    cfg = _paper("plant.velocity.estimate=difference", f"plant.velocity.cutoff={cut}")
    res = simulate(cfg)
    dqm = _seen_velocity(res, np.array(cfg.controller.gains.alpha))
    beta = 1 - math.exp(-2 * math.pi * cut * ts)
    x = np.vstack([res.dq[0], np.diff(res.q, axis=0) / ts])
    for j in (0, 1):
        y, _ = lfilter([beta], [1, beta - 1], x[1:, j], zi=[(1 - beta) * res.dq[0, j]])
        np.testing.assert_allclose(dqm[1:, j], y, rtol=0, atol=1e-8)


def test_difference_refuses_velocity_noise_it_would_not_use():
    with pytest.raises(ValueError, match="dq_std"):
        TrialConfig(
            name="x", plant={"velocity": {"estimate": "difference"}, "noise": {"dq_std": 1e-3}}
        )
    with pytest.raises(ValueError, match="cutoff"):
        TrialConfig(name="x", plant={"velocity": {"cutoff": 10}})


# ----------------------------------------------------------------------------- elasticity
def test_elastic_joint_without_loss_conserves_energy():
    """Frictionless links, D = 0, no torque: kinetic + spring energy stays constant."""
    p = frictionless(nominal_params("consistent"))
    k, d, jm = np.array([2000.0, 800.0]), np.zeros(2), np.array([0.05, 0.01])
    drive = hw.make_drive(TrialConfig(name="x").plant.actuator)
    y = np.array([0.1, 0.5, 1.0, -0.5, 0.12, 0.48, 0.0, 0.0])

    def energy(y):
        q, dq, th, dth = y[0:2], y[2:4], y[4:6], y[6:8]
        return 0.5 * dq @ mass_matrix(q, p) @ dq + 0.5 * jm @ dth**2 + 0.5 * k @ (th - q) ** 2

    e0 = energy(y)
    h = 2e-4
    for _ in range(5000):
        y = hw.rk4_elastic(y, drive, np.zeros(2), 0.0, h, p, k, d, jm)
    assert abs(energy(y) - e0) / e0 < 1e-6


def test_a_stiff_joint_tends_to_the_rigid_arm_with_the_motor_inertia_added():
    """Against scipy's integration of (M(q) + diag(J_m)) q'' = tau - N(q, q')."""
    from dataclasses import replace

    from scararepro.core.model import bias

    p = replace(nominal_params("consistent"), coulomb_width=0.05)  # smooth: scipy's RK45 needs it
    jm, d = np.array([0.05, 0.01]), np.array([5.0, 1.0])
    drive = hw.make_drive(TrialConfig(name="x").plant.actuator)
    tau = np.array([3.0, -1.0])
    y0 = np.array([0.1, 0.5, 0.2, -0.3, 0.1, 0.5, 0.2, -0.3])

    def rigid(_t, y):
        q, dq = y[:2], y[2:]
        return np.concatenate(
            [dq, np.linalg.solve(mass_matrix(q, p) + np.diag(jm), tau - bias(q, dq, p))]
        )

    ref = solve_ivp(rigid, (0, 0.3), y0[:4], rtol=1e-11, atol=1e-12).y[:, -1]
    gaps = []
    for kk in (1e3, 1e4, 1e5):
        k = np.array([kk, kk])
        h = 0.5 * hw.elastic_step_limit(p, k, jm)
        y = y0.copy()
        for _ in range(int(round(0.3 / h))):
            y = hw.rk4_elastic(y, drive, tau, 0.0, 0.3 / int(round(0.3 / h)), p, k, d, jm)
        gaps.append(np.max(np.abs(y[:4] - ref)))
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 2e-3


def test_elasticity_needs_an_rk4_step_that_resolves_the_joint_mode():
    cfg = _paper("plant.elasticity.stiffness=30000")
    why = plant_problem(cfg)
    assert why and "timing.substeps to at least 2" in why
    assert plant_problem(_paper("plant.elasticity.stiffness=30000", "timing.substeps=2")) is None
    with pytest.raises(ValueError, match="substeps"):
        simulate(cfg)


def test_motor_side_encoder_reads_the_motor():
    el = ("plant.elasticity.stiffness=3000", "plant.elasticity.damping=[5, 2]", "timing.substeps=2")
    cfg = _paper(*el, "plant.elasticity.measure=motor")
    link = simulate(_paper(*el, "plant.elasticity.measure=link"))
    motor = simulate(cfg)
    # the link-side error is q - q_ref; on the motor side it differs by the spring's twist
    assert np.array_equal(link.e, link.q - link.q_ref)
    assert motor.status == "ok" and link.status == "ok"
    twist = np.max(np.abs(motor.e - (motor.q - motor.q_ref)))
    assert 1e-5 < twist < 0.05


# ----------------------------------------------------------------------------- stick-slip
def _one_joint_setup(static_scale=1.5, hold_joint1=False):
    """The nominal arm with stick friction; ``hold_joint1`` gives joint 1 a static level no
    torque here reaches, so that joint 2 moves alone (a closed form for one joint)."""
    p = nominal_params("consistent")
    stick = TrialConfig(name="x", plant={"friction": {"stick": {"static_scale": static_scale}}})
    sp = hw.stick_params(p, stick.plant.friction.stick)
    if hold_joint1:
        sp = hw.StickParams(fc=sp.fc, fs=(1e9, sp.fs[1]), vs=sp.vs)
    drive = hw.make_drive(stick.plant.actuator)
    return p, sp, drive


def test_a_joint_at_rest_stays_at_rest_below_the_static_level():
    p, sp, drive = _one_joint_setup()
    q, dq = np.array([0.2, 0.7]), np.zeros(2)
    state = hw.initial_stick_state(dq)
    u = 0.95 * np.array(sp.fs)
    for _ in range(200):
        q, dq = hw.stick_substep(q, dq, drive, u, 0.0, 1e-3, p, sp, state)
    assert np.array_equal(q, [0.2, 0.7]) and np.array_equal(dq, [0.0, 0.0])
    assert state.stuck == [True, True]


def test_breakaway_above_the_static_level_accelerates_with_the_excess():
    """Both joints above f_s: released at t = 0, M q'' = u - f_s sign at v = 0."""
    p, sp, drive = _one_joint_setup()
    q, dq = np.array([0.2, 0.7]), np.zeros(2)
    state = hw.initial_stick_state(dq)
    u = np.array(sp.fs) * np.array([1.2, -1.3])
    h = 1e-6
    q1, dq1 = hw.stick_substep(q, dq, drive, u, 0.0, h, p, sp, state)
    acc = np.linalg.solve(mass_matrix(q, p), u - np.sign(u) * np.array(sp.fs))
    np.testing.assert_allclose(dq1 / h, acc, rtol=1e-4)
    assert state.stuck == [False, False]


def test_steady_slip_satisfies_the_stribeck_balance():
    """A constant torque on joint 2 alone (joint 1 stuck): the terminal speed solves
    u = v2 v + f_c + (f_s - f_c) exp(-(v / v_s)^2) (a closed-form root)."""
    from scipy.optimize import brentq

    p, sp, drive = _one_joint_setup(static_scale=2.0, hold_joint1=True)
    q, dq = np.array([0.0, 0.5]), np.zeros(2)
    state = hw.initial_stick_state(dq)
    u = np.array([0.0, 2.5 * sp.fc[1] + 0.5])
    for _ in range(400):
        q, dq = hw.stick_substep(q, dq, drive, u, 0.0, 1e-3, p, sp, state)
    v = brentq(lambda v: p.v2 * v + hw.stribeck(v, sp.fc[1], sp.fs[1], sp.vs) - u[1], 1e-9, 10)
    assert state.stuck[0] and dq[0] == 0.0
    assert dq[1] == pytest.approx(v, rel=1e-6)


def test_a_reversing_joint_sticks_where_the_torque_cannot_break_it_free():
    """A joint coasting against friction stops at v = 0 (located inside the step) and stays
    stuck: the stop time matches the closed form of M_22 v' = -v2 v - f_c."""
    p, sp, drive = _one_joint_setup(static_scale=1.0, hold_joint1=True)
    q, dq = np.array([0.0, 0.5]), np.array([0.0, 0.3])
    state = hw.initial_stick_state(dq)
    m22, c, f = p.d, p.v2, sp.fc[1]
    t_stop = m22 / c * math.log(1 + c * 0.3 / f)  # v(t) = (v0 + f/c) e^{-ct/m} - f/c
    h, t, stopped = 1e-4, 0.0, None
    for _ in range(2000):
        q, dq = hw.stick_substep(q, dq, drive, np.zeros(2), 0.0, h, p, sp, state)
        t += h
        if stopped is None and state.stuck[1]:
            stopped = t
    assert dq[1] == 0.0 and state.stuck[1]
    assert stopped == pytest.approx(t_stop, abs=h)


def test_stick_friction_refused_with_elasticity():
    with pytest.raises(ValueError, match="stick with elasticity"):
        TrialConfig(name="x", plant={"friction": {"stick": {}}, "elasticity": {"stiffness": 1e3}})


def test_hardware_options_are_out_of_the_hash_while_off():
    base = TrialConfig(name="x")
    off = TrialConfig(
        name="x",
        plant={"actuator": {}, "delay": {"command": 0}, "velocity": {}, "engine": "analytic"},
    )
    assert base.config_hash() == off.config_hash()
    assert (
        TrialConfig(name="x", plant={"delay": {"command": 1}}).config_hash() != base.config_hash()
    )
