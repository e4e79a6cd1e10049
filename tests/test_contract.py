"""One contract over the whole registry: every controller x every saturation."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_trial

from scararepro.core.controllers import CONTROLLERS, SMC
from scararepro.core.model import bias, mass_matrix, nominal_params
from scararepro.core.saturation import SATURATIONS
from scararepro.core.sim import simulate
from scararepro.core.trajectories import reference_range

COMBOS = [(c, s) for c in sorted(CONTROLLERS) for s in sorted(SATURATIONS)]
IDS = [f"{c}-{s}" for c, s in COMBOS]
DT = 1e-3  # [s]
K = 200  # steps of the bounded-input sequence (0.2 s of adaptation)


def _inputs(seed: int = 3):
    """A bounded input sequence: |q| <= pi, |dq| <= 3, |ddq_ref| <= 2, |e| <= .5, |de| <= 3."""
    rng = np.random.default_rng(seed)
    u = lambda lim: rng.uniform(-lim, lim, size=(K, 2))  # noqa: E731
    return u(np.pi), u(3.0), u(2.0), u(0.5), u(3.0)


def _controller(kind, sat, law_form="paper"):
    cfg = make_trial(controller={"kind": kind, "law_form": law_form}, saturation={"kind": sat})
    lo, hi = reference_range(cfg.trajectory, cfg.timing.T)
    return cfg, SMC(cfg.controller, sat, lo, hi)


def _run(ctrl):
    out = []
    for q, dq, ddq, e, de in zip(*_inputs(), strict=True):
        co = ctrl.step(q, dq, ddq, e, de, DT)
        out.append((co.u, co.delta_hat, co.loop_fallback))
    return out


@pytest.mark.parametrize(("kind", "sat"), COMBOS, ids=IDS)
@pytest.mark.parametrize("law_form", ["paper", "textbook"])
def test_controller_contract(kind, sat, law_form):
    cfg, ctrl = _controller(kind, sat, law_form)
    out = _run(ctrl)
    g = cfg.controller.gains
    m_hat = nominal_params(cfg.controller.model_coriolis)
    xi, alpha = max(g.xi_pair), max(g.alpha_pair)
    for (q, dq, ddq, e, de), (u, dh, fb) in zip(zip(*_inputs(), strict=True), out, strict=True):
        assert u.shape == (2,) and dh.shape == (2,)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(dh))
        # The law (eq. 13 with compensation) is u = N^ + M^ (acc - delta^), with
        # acc = ddq_ref - b1 s(b2 r) - xi sign(r) [- alpha de]; since |s| <= 1,
        # |u| <= |N^| + ||M^||_inf (|ddq_ref| + b1 + xi [+ alpha |de|] + |delta^|).
        mq = mass_matrix(q, m_hat)
        m = np.abs(mq).sum(axis=1).max()
        acc_max = np.abs(ddq).max() + g.b1 + xi
        if law_form == "textbook":
            acc_max += alpha * np.abs(de).max()
        bound = np.abs(bias(q, dq, m_hat)).max() + m * (acc_max + np.abs(dh).max())
        assert np.abs(u).max() <= bound * (1 + 1e-12), (np.abs(u).max(), bound)
        if not fb:
            # the algebraic loop delta^(u) <-> u(delta^) is solved: u and delta^ agree
            r = de + np.asarray(g.alpha_pair) * e
            acc = ddq - g.b1 * SATURATIONS[sat](g.b2 * r) - np.asarray(g.xi_pair) * np.sign(r)
            if law_form == "textbook":
                acc = acc - np.asarray(g.alpha_pair) * de
            np.testing.assert_allclose(
                u,
                bias(q, dq, m_hat) + mq @ (acc - dh),
                rtol=1e-9,
                atol=1e-9 * (1 + np.abs(u).max()),
            )
    if kind == "smc":
        assert all(np.all(dh == 0) for _, dh, _ in out)


@pytest.mark.parametrize(("kind", "sat"), COMBOS, ids=IDS)
def test_controller_is_deterministic(kind, sat):
    a = _run(_controller(kind, sat)[1])
    b = _run(_controller(kind, sat)[1])
    for (ua, da, fa), (ub, db, fb) in zip(a, b, strict=True):
        assert np.array_equal(ua, ub) and np.array_equal(da, db) and fa == fb


@pytest.mark.parametrize(("kind", "sat"), COMBOS, ids=IDS)
def test_noise_seed_changes_the_run_and_same_seed_repeats_it(kind, sat):
    def run(seed):
        cfg = make_trial(
            controller={"kind": kind},
            saturation={"kind": sat},
            plant={"noise": {"q_std": 1e-4, "dq_std": 1e-3}},
            timing={"T": 0.2, "seed": seed},
        )
        return simulate(cfg)

    a, b, c = run(1), run(1), run(2)
    assert a.status == "ok"
    for name in ("q", "dq", "e", "u", "delta_hat"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.e, c.e) and not np.array_equal(a.u, c.u)
