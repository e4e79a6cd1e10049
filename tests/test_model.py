"""Oracle tests of scararepro.core.model: structure of M and C, the paper's constants, energy."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import make_trial

from scararepro.core import model
from scararepro.core.model import (
    coriolis_matrix,
    forward_dynamics,
    forward_kinematics,
    frictionless,
    kinetic_energy,
    mass_matrix,
    mass_matrix_dot,
    nominal_params,
    with_payload,
)
from scararepro.core.scenario import plant_params
from scararepro.core.sim import rk4_step

Q_GRID = [
    np.array([q1, q2])
    for q1 in np.linspace(-np.pi, np.pi, 7)
    for q2 in np.linspace(-np.pi, np.pi, 25)
]
DQ_SET = [np.array(v) for v in ([1.0, 0.0], [0.0, 1.0], [0.7, -1.3], [-2.0, 3.0])]


def _plants():
    """Nominal (both Coriolis forms) and true plants with payloads and inertia scale."""
    out = {
        "nominal-printed": nominal_params("printed"),
        "nominal-consistent": nominal_params("consistent"),
    }
    for mass in (0.0, 1.0, 5.0):
        cfg = make_trial(plant={"payload": {"mass": mass}, "inertia_scale": 1.3})
        out[f"plant-{mass}kg"] = plant_params(cfg, mass)
    return out


PLANTS = _plants()


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_mass_matrix_symmetric_positive_definite(name):
    p = PLANTS[name]
    for q in Q_GRID:
        m = mass_matrix(q, p)
        assert np.array_equal(m, m.T), f"{name}: M(q) not symmetric at q={q}"
        eig = np.linalg.eigvalsh(m)
        assert eig.min() > 0, f"{name}: M(q) not positive definite at q={q}: {eig}"


def test_mass_matrix_dot_is_the_time_derivative():
    # central difference along q(t) = q + t dq: error (h^2/6) |d^3M/dt^3| <= h^2 b |dq|^3
    p = PLANTS["plant-1.0kg"]
    h = 1e-5
    for q in Q_GRID[::7]:
        for dq in DQ_SET:
            fd = (mass_matrix(q + h * dq, p) - mass_matrix(q - h * dq, p)) / (2 * h)
            tol = h * h * p.b * np.abs(dq).max() ** 3 + 1e-9  # + roundoff eps*|M|/h
            np.testing.assert_allclose(mass_matrix_dot(q, dq, p), fd, atol=tol)


@pytest.mark.parametrize(
    "name", ["nominal-consistent", "plant-0.0kg", "plant-1.0kg", "plant-5.0kg"]
)
def test_dM_minus_2C_is_skew_symmetric_for_a_consistent_arm(name):
    p = PLANTS[name]
    assert p.is_consistent
    for q in Q_GRID:
        for dq in DQ_SET:
            n = mass_matrix_dot(q, dq, p) - 2.0 * coriolis_matrix(q, dq, p)
            # entries are O(b |dq|) ~ 1; exact cancellation up to a few ulps
            np.testing.assert_allclose(n + n.T, 0.0, atol=1e-14, err_msg=f"{name} q={q} dq={dq}")


def test_printed_C_hat_breaks_skew_symmetry_by_the_derived_amount(reference_values):
    # With M = [[a + 2b c2, d + b c2], [., d]] and C = [[c11 s2 dq2, c12 s2 (dq1 + dq2)],
    # [c21 s2 dq1, 0]], c11 = c12 = -b: N = dM/dt - 2C has N11 = N22 = 0 and
    # N12 + N21 = (b s2 dq2 + 2 b s2 dq1) + (-b s2 dq2 - 2 c21 s2 dq1) = 2 (b - c21) s2 dq1.
    nm = reference_values["nominal_model"]
    b = nm["M_hat"]["m12"]["cos_q2"]
    c21 = nm["C_hat"]["c21"]["sin_q2_dq1"]
    p = nominal_params("printed")
    asym_max = 0.0
    for q in Q_GRID:
        for dq in DQ_SET:
            n = mass_matrix_dot(q, dq, p) - 2.0 * coriolis_matrix(q, dq, p)
            s = n + n.T
            expected = 2.0 * (b - c21) * np.sin(q[1]) * dq[0]
            np.testing.assert_allclose(np.diag(s), 0.0, atol=1e-14)
            np.testing.assert_allclose(s[0, 1], expected, atol=1e-14, rtol=1e-12)
            asym_max = max(asym_max, abs(s[0, 1]))
    # and it is not a rounding matter: |2 (b - c21)| = 0.49 at sin q2 = 1, dq1 = 1
    assert asym_max > 0.4


def test_constants_equal_the_papers_eq4(reference_values):
    nm = reference_values["nominal_model"]
    mh, ch, fh = nm["M_hat"], nm["C_hat"], nm["f_hat"]
    pairs = {
        "M11_CONST": mh["m11"]["const"],
        "M11_COS": mh["m11"]["cos_q2"],
        "M12_CONST": mh["m12"]["const"],
        "M12_COS": mh["m12"]["cos_q2"],
        "M22_CONST": mh["m22"]["const"],
        "C11_CONST": ch["c11"]["const"],
        "C11_SIN": ch["c11"]["sin_q2_dq2"],
        "C12_SIN": ch["c12"]["sin_q2_times_dq1_plus_dq2"],
        "C21_SIN": ch["c21"]["sin_q2_dq1"],
        "C22_CONST": ch["c22"]["const"],
        "F1_SIGN": fh["f1"]["sign_dq1"],
        "F2_SIGN": fh["f2"]["sign_dq2"],
    }
    for name, value in pairs.items():
        assert getattr(model, name) == value, f"model.{name} != eq. (4) value {value}"
    # the (a, b, d) form reproduces eq. (4)'s entries, e.g. m11 = a + 2b cos q2
    p = nominal_params("printed")
    q = np.array([0.0, 0.7])
    m = mass_matrix(q, p)
    c = np.cos(q[1])
    np.testing.assert_allclose(m[0, 0], mh["m11"]["const"] + mh["m11"]["cos_q2"] * c, rtol=1e-15)
    np.testing.assert_allclose(m[0, 1], mh["m12"]["const"] + mh["m12"]["cos_q2"] * c, rtol=1e-15)
    np.testing.assert_allclose(m[1, 1], mh["m22"]["const"], rtol=1e-15)


def test_payload_adds_m_JT_J():
    # A tip point mass m adds 0.5 m |J dq|^2 to the kinetic energy, i.e. m J^T J to M.
    links = (0.445, 0.355)
    p0 = nominal_params("consistent")
    p1 = with_payload(p0, 2.5, links)
    h = 1e-6
    for q in Q_GRID[::5]:
        fk = [
            forward_kinematics(q + h * e, links) - forward_kinematics(q - h * e, links)
            for e in np.eye(2)
        ]
        jac = np.stack(fk, axis=1) / (2 * h)
        np.testing.assert_allclose(
            mass_matrix(q, p1) - mass_matrix(q, p0), 2.5 * jac.T @ jac, atol=1e-8
        )
    assert p1.is_consistent


def test_forward_dynamics_solves_the_equation_of_motion():
    p = PLANTS["plant-1.0kg"]
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, dq, u = rng.normal(size=2) * 2, rng.normal(size=2) * 3, rng.normal(size=2) * 10
        ddq = forward_dynamics(q, dq, u, p)
        np.testing.assert_allclose(
            mass_matrix(q, p) @ ddq + model.bias(q, dq, p), u, rtol=1e-12, atol=1e-12
        )


def _energy_drift(p, q0, dq0, h, t_end):
    q, dq = q0.copy(), dq0.copy()
    e0 = kinetic_energy(q0, dq0, p)
    drift = 0.0
    for _ in range(int(round(t_end / h))):
        q, dq = rk4_step(q, dq, np.zeros(2), p, h)
        drift = max(drift, abs(kinetic_energy(q, dq, p) - e0))
    return drift / e0


def test_rk4_conserves_energy_of_the_unforced_frictionless_arm():
    cfg = make_trial(plant={"payload": {"mass": 1.0}})
    p = frictionless(plant_params(cfg, 1.0))
    q0, dq0 = np.array([0.3, 1.0]), np.array([2.0, -3.0])
    t_end = 2.0
    # A priori speed bound: E = 0.5 dq^T M dq >= 0.5 lambda_min |dq|^2, so |dq| <= Omega.
    lam_min = min(
        np.linalg.eigvalsh(mass_matrix(np.array([0.0, q2]), p)).min()
        for q2 in np.linspace(0, np.pi, 181)
    )
    omega = np.sqrt(2 * kinetic_energy(q0, dq0, p) / lam_min)  # [rad/s]
    drifts = {h: _energy_drift(p, q0, dq0, h, t_end) for h in (0.02, 0.01)}
    # Convergence order: RK4's global error is O(h^4), so halving h divides it by 2^4 = 16.
    ratio = drifts[0.02] / drifts[0.01]
    assert 10 < ratio < 22, f"energy drift ratio {ratio:.2f} for h -> h/2, expected ~16 (O(h^4))"
    # Size: the vector field depends on q through sin/cos q2 and is quadratic in dq, so the
    # k-th time derivative of the state scales like Omega^k. The local error per step is
    # <= (Omega h)^5 / 5! (Taylor remainder), summed over t_end / h steps:
    # |dE| / E <= t_end Omega^5 h^4 / 120.
    for h, drift in drifts.items():
        bound = t_end * omega**5 * h**4 / 120
        assert drift < bound, f"h={h}: relative energy drift {drift:.3g} > bound {bound:.3g}"


def test_friction_force_by_hand_sign_and_value():
    """eq. (4): f = V dq + Fc sign(dq), V = diag(31.8192, 12.5783), Fc = (1.0256, 1.7842).

    The same ``friction()`` is used by plant and model, so a flipped sign would cancel in
    the exact-model tests; here the force is computed by hand and must oppose the motion.
    """
    p = nominal_params()
    dq = np.array([0.3, -0.2])
    expected = np.array([31.8192 * 0.3 + 1.0256, 12.5783 * -0.2 - 1.7842])  # (10.57136, -4.29986)
    np.testing.assert_allclose(model.friction(dq, p), expected, rtol=1e-15)
    assert np.all(np.sign(model.friction(dq, p)) == np.sign(dq))  # opposes motion in M ddq
    # at rest: no force; the smoothed form fc tanh(dq / w) at dq = w gives fc tanh(1)
    np.testing.assert_array_equal(model.friction(np.zeros(2), p), np.zeros(2))
    ps = replace(frictionless(p), fc1=2.0, fc2=3.0, coulomb_width=0.01)
    np.testing.assert_allclose(
        model.friction(np.array([0.01, -0.02]), ps), [2.0 * np.tanh(1.0), -3.0 * np.tanh(2.0)]
    )
    # at q2 = 0 the Coriolis terms vanish (sin 0 = 0): N = f, and an arm moving with
    # dq and u = 0 decelerates: ddq = -M^-1 f, whose power dq . M ddq = -dq . f < 0
    q = np.array([0.4, 0.0])
    np.testing.assert_allclose(model.bias(q, dq, p), expected, rtol=1e-15)
    ddq = forward_dynamics(q, dq, np.zeros(2), p)
    assert float(dq @ mass_matrix(q, p) @ ddq) == pytest.approx(-float(dq @ expected), rel=1e-12)
    # the plant built from a config scales Coulomb by coulomb_scale with the same sign
    cfg = make_trial(plant={"friction": {"coulomb_scale": 2.0, "coulomb_width": 0.0}})
    pp = plant_params(cfg, 0.0)
    np.testing.assert_allclose(
        model.friction(dq, pp), [31.8192 * 0.3 + 2 * 1.0256, 12.5783 * -0.2 - 2 * 1.7842]
    )


# --------------------------------------------------------------------------- issue 13
def test_the_controllers_model_keeps_the_printed_c21_unless_asked():
    """nominal_params() is eq. (4) as printed (c21 = 0.3418); "consistent" sets c21 = b."""
    assert model.nominal_params().c21 == 0.3418
    assert model.nominal_params("printed").c21 == 0.3418
    assert model.nominal_params("consistent").c21 == model.nominal_params().b == 0.0954


def test_kinetic_energy_by_hand():
    p = model.nominal_params()
    # q2 = pi/2: cos q2 = 0 (to 6e-17), M = [[a, d], [d, d]]; dq = (2, 0): T = a dq1^2 / 2
    q, dq = np.array([0.3, np.pi / 2]), np.array([2.0, 0.0])
    assert model.kinetic_energy(q, dq, p) == pytest.approx(0.5 * p.a * 4.0, rel=1e-12)
    dq = np.array([0.0, 3.0])  # T = d dq2^2 / 2
    assert model.kinetic_energy(q, dq, p) == pytest.approx(0.5 * p.d * 9.0, rel=1e-12)


def test_forward_kinematics_of_a_batch_by_hand():
    links = (0.5, 0.25)
    q = np.array([[0.0, 0.0], [np.pi / 2, 0.0], [0.0, np.pi / 2]])
    p = model.forward_kinematics(q, links)
    # stretched along x; stretched along y; elbow at 90 degrees: (0.5, 0.25)
    np.testing.assert_allclose(p, [[0.75, 0.0], [0.0, 0.75], [0.5, 0.25]], atol=1e-15)
    np.testing.assert_allclose(model.forward_kinematics(q[2], links), [0.5, 0.25], atol=1e-15)
