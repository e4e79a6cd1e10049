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


def _axes(lo, hi, points, margin):
    """Physical centres and widths per coordinate of the GRNN grid, from the docs' rule:
    the range widened by ``margin`` of its span (span floored at 0.1) each side, ``n``
    equally spaced centres (one neuron: the middle, width the whole widened range)."""
    out = []
    for a, b, n in zip(lo, hi, points, strict=True):
        span = max(b - a, 0.1)
        a, b = a - margin * span, b + margin * span
        if n > 1:
            out.append((np.linspace(a, b, n), (b - a) / (n - 1)))
        else:
            out.append((np.array([(a + b) / 2]), b - a))
    return out


def _basis(axes, x, spread):
    grids = np.meshgrid(*[c for c, _ in axes], indexing="ij")
    d2 = sum(
        ((x[i] - g.ravel()) / w) ** 2 for i, (g, (_, w)) in enumerate(zip(grids, axes, strict=True))
    )
    g = np.exp(-d2 / (2 * spread**2))
    return g / g.sum()


class _Shadow:
    """An independent re-implementation of eq. (13) with eqs. (19), (29)-(30), written from
    docs/model.md: its own basis functions, weights, loop solve (np.linalg.solve) and
    updates. Only the MLP's random initial weights are copied (their distribution is
    tested in test_observers.py)."""

    def __init__(self, cfg, ctrl, sat):
        c = cfg.controller
        self.c, self.g, self.sat, self.kind = c, c.gains, SATURATIONS[sat], c.kind
        self.m_hat = nominal_params(c.model_coriolis)
        self.u_prev = np.zeros(2)
        lo, hi = ctrl.lo, ctrl.hi
        if self.kind == "grnn":
            self.ax = _axes(lo, hi, c.grnn.points, c.grnn.margin)
            self.chi_ax = _axes(lo[:2], hi[:2], c.grnn.chi_points, c.grnn.margin)
            self.wa = np.zeros((int(np.prod(c.grnn.points)), 2))
            self.wb = np.zeros((int(np.prod(c.grnn.chi_points)), 2, 2))
        elif self.kind == "mlp":
            self.w1, self.cc = ctrl.observer.w1.copy(), ctrl.observer.c.copy()
            self.mid, self.half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 0.05)
            self.fs = 1 / np.sqrt(c.mlp.hidden)
            self.wa = np.zeros((c.mlp.hidden, 2))
            self.wb = np.zeros((c.mlp.hidden, 2, 2))

    def _features(self, qbar):
        if self.kind == "grnn":
            sp = self.c.grnn.spread
            return _basis(self.ax, qbar, sp), _basis(self.chi_ax, qbar[:2], sp)
        h = np.tanh(self.w1 @ ((qbar - self.mid) / self.half) + self.cc) * self.fs
        return h, h

    def step(self, q, dq, ddq, e, de, dt):
        g, alpha, xi = self.g, np.asarray(self.g.alpha_pair), np.asarray(self.g.xi_pair)
        r = de + alpha * e
        acc = ddq - g.b1 * self.sat(g.b2 * r) - xi * np.sign(r)
        if self.c.law_form == "textbook":
            acc = acc - alpha * de
        m = mass_matrix(q, self.m_hat)
        v = bias(q, dq, self.m_hat) + m @ acc
        self.fallback = False
        if self.kind == "smc":
            return v, np.zeros(2)
        qbar = np.concatenate([q, dq])
        psi, chi = self._features(qbar)
        a, b = self.wa.T @ psi, np.tensordot(chi, self.wb, axes=1)
        k = np.eye(2) + m @ b
        u = np.linalg.solve(k, v - m @ a) if abs(np.linalg.det(k)) >= 0.1 else None
        self.fallback = u is None
        if u is None:
            dh = a + b @ self.u_prev
            u = v - m @ dh
        else:
            dh = a + b @ u
        s = self.sat(g.b2 * r)
        if self.kind == "mlp":
            sens = self.wa @ s + np.einsum("kij,i,j->k", self.wb, s, u)
        self.wa = self.wa + dt * g.b3 * np.outer(psi, s)
        self.wb = self.wb + dt * g.b4 * chi[:, None, None] * np.outer(s, u)[None]
        if self.kind == "mlp" and self.c.mlp.hidden_gain > 0:
            th = psi / self.fs
            gz = dt * self.c.mlp.hidden_gain * sens * self.fs * (1 - th * th)
            self.w1 = self.w1 + np.outer(gz, (qbar - self.mid) / self.half)
            self.cc = self.cc + gz
        self.u_prev = u
        return u, dh


@pytest.mark.parametrize(("kind", "sat"), COMBOS, ids=IDS)
@pytest.mark.parametrize("law_form", ["paper", "textbook"])
def test_controller_contract(kind, sat, law_form):
    cfg, ctrl = _controller(kind, sat, law_form)
    shadow = _Shadow(cfg, ctrl, sat)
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
        # against the independent implementation: the same formulas evaluated in another
        # order (meshgrid basis, LAPACK solve, out-of-place updates); roundoff ~1e-15
        # relative per step, grown over 200 steps of adaptation: 1e-8 relative is loose
        u_ref, dh_ref = shadow.step(q, dq, ddq, e, de, DT)
        scale = 1 + np.abs(u_ref).max()
        np.testing.assert_allclose(u, u_ref, rtol=1e-8, atol=1e-8 * scale)
        np.testing.assert_allclose(dh, dh_ref, rtol=1e-8, atol=1e-8 * (1 + np.abs(dh_ref).max()))
        assert fb == shadow.fallback
    if kind == "smc":
        assert all(np.all(dh == 0) for _, dh, _ in out)
    else:  # the observer did learn something in 0.2 s, so the comparison is not vacuous
        assert max(np.abs(dh).max() for _, dh, _ in out[-10:]) > 1e-3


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
