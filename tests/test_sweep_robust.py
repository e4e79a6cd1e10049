"""Robust adaptation options (controller.robust): each modification's defining property."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from scararepro.config import ControllerConfig, RobustAdaptation, TrialConfig
from scararepro.core.controllers import SMC, GRNNObserver, MLPObserver, adapt

LO = np.array([-0.5, 0.8, -0.4, -0.6])  # [rad, rad, rad/s, rad/s] observer input range
HI = np.array([0.5, 1.6, 0.4, 0.6])
DT = 1e-3  # [s]


def grnn(**rb):
    return GRNNObserver(ControllerConfig().grnn, LO, HI, 50.0, 0.5, RobustAdaptation(**rb))


def mlp(**rb):
    return MLPObserver(ControllerConfig().mlp, LO, HI, 50.0, 0.5, RobustAdaptation(**rb))


def test_none_is_the_plain_step():
    w, step = np.ones(3), np.array([0.1, -0.2, 0.3])
    adapt(w, step, 50.0, DT, RobustAdaptation(), np.ones(2))
    assert np.array_equal(w, 1.0 + step)


def test_sigma_modification_decays_weights_with_zero_error():
    obs = grnn(kind="sigma", sigma=2.0)
    obs.w_mn[:] = 1.0
    obs.w_m[:] = -3.0
    qbar = 0.5 * (LO + HI)
    for _ in range(10):
        obs.update(np.zeros(2), qbar, np.array([1.0, 2.0]), DT)
    f = (1.0 - DT * 50.0 * 2.0) ** 10  # w_mn leaks at gain b3 = 50, w_m at b4 = 0.5
    np.testing.assert_allclose(obs.w_mn, f, rtol=1e-13)
    np.testing.assert_allclose(obs.w_m, -3.0 * (1.0 - DT * 0.5 * 2.0) ** 10, rtol=1e-13)
    # the paper's law leaves the weights where they are when s = 0
    plain = grnn()
    plain.w_mn[:] = 1.0
    plain.update(np.zeros(2), qbar, np.ones(2), DT)
    assert np.all(plain.w_mn == 1.0)


def test_e_modification_leaks_in_proportion_to_the_error():
    s = np.array([0.3, -0.4])  # ||s|| = 0.5
    w = np.full(4, 2.0)
    step = np.full(4, 0.01)
    adapt(w, step, 50.0, DT, RobustAdaptation(kind="emod", nu=1.0), s)
    np.testing.assert_allclose(w, 2.0 + 0.01 - DT * 50.0 * 1.0 * 0.5 * 2.0, rtol=1e-14)
    w0 = np.full(4, 2.0)
    adapt(w0, np.zeros(4), 50.0, DT, RobustAdaptation(kind="emod", nu=1.0), np.zeros(2))
    assert np.all(w0 == 2.0)  # zero error: no leakage (unlike sigma-modification)


@pytest.mark.parametrize("kind", ["grnn", "mlp"])
def test_dead_zone_stops_updates_inside_and_not_outside(kind):
    d0 = 0.05  # [rad/s]
    cfg = ControllerConfig(kind=kind, robust={"kind": "deadzone", "d0": d0})
    ctl = SMC(cfg, "tanh", LO, HI)
    q, dq = np.array([0.0, 1.2]), np.zeros(2)
    alpha = ctl.alpha
    before = [np.copy(a) for a in vars(ctl.observer).values() if isinstance(a, np.ndarray)]
    e = np.array([0.01, -0.01])
    de = -alpha * e + np.array([0.02, -0.03])  # r = de + alpha e = (0.02, -0.03): |r| < d0
    ctl.step(q, dq, np.zeros(2), e, de, DT)
    after = [a for a in vars(ctl.observer).values() if isinstance(a, np.ndarray)]
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    de_out = -alpha * e + np.array([0.2, 0.0])  # |r_1| = 0.2 > d0: the weights move
    ctl.step(q, dq, np.zeros(2), e, de_out, DT)
    w = ctl.observer.weight_norms()
    assert w[0] > 0.0


@pytest.mark.parametrize("make", [grnn, mlp])
def test_projection_keeps_every_weight_array_inside_the_bound(make):
    bound = 0.05
    obs = make(kind="projection", bound=bound)
    rng = np.random.default_rng(1)
    for _ in range(300):
        qbar = rng.uniform(LO, HI)
        obs.update(rng.normal(0.0, 1.0, 2), qbar, rng.normal(0.0, 5.0, 2), DT)
        a, b = obs.weight_norms()
        # scaling by bound / ||W|| leaves ||W|| = bound up to one rounding per element
        assert a <= bound * (1 + 1e-12) and b <= bound * (1 + 1e-12)
    assert max(obs.weight_norms()) == pytest.approx(bound, rel=1e-12)  # the bound is active


def test_config_validation_and_hash_stability():
    default = TrialConfig(name="t")
    assert "robust" not in default.model_dump(mode="json")["controller"]
    same = TrialConfig(name="t", controller={"robust": {"kind": "none"}})
    assert same.config_hash() == default.config_hash()
    on = TrialConfig(name="t", controller={"robust": {"kind": "sigma", "sigma": 0.1}})
    assert on.model_dump(mode="json")["controller"]["robust"]["kind"] == "sigma"
    assert on.config_hash() != default.config_hash()
    for kind, key in (("sigma", "sigma"), ("emod", "nu"), ("deadzone", "d0"),
                      ("projection", "bound")):  # fmt: skip
        with pytest.raises(ValidationError, match=f"needs {key} > 0"):
            RobustAdaptation(kind=kind)


def test_a_robust_trial_runs_in_the_loop():
    from scararepro.core.sim import simulate

    cfg = TrialConfig(
        name="t", timing={"T": 0.3},
        controller={"kind": "grnn", "robust": {"kind": "projection", "bound": 1e-3}},
    )  # fmt: skip
    res = simulate(cfg)
    assert res.status == "ok"
    assert np.all(res.w_norms <= 1e-3 * (1 + 1e-12))
