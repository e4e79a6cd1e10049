"""One contract over each registry (scararepro.core.contracts), applied to every entry, and
the oracles of the built-in controllers: every controller x every saturation.

The contracts are the ones the plugin loader applies to a plugin's entries; each clause has
its case where it must fail below. ``_Shadow`` is an independent re-implementation of the
built-in observers only (``SHADOW_KINDS``): a new observer gets the registry contract, the
determinism and seed tests, and needs its own oracle, not an edit here."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from conftest import make_trial

from scararepro.config import ControllerConfig
from scararepro.core import contracts
from scararepro.core.contracts import ContractError
from scararepro.core.controllers import CONTROLLERS, SMC, NoObserver, register_controller
from scararepro.core.hardware import EFFECTS, register_effect
from scararepro.core.metric_registry import METRICS, Metric, register_metric
from scararepro.core.model import bias, mass_matrix, nominal_params
from scararepro.core.saturation import SATURATIONS, Saturation
from scararepro.core.sim import simulate
from scararepro.core.trajectories import reference_range
from scararepro.core.trajectory_registry import TRAJECTORIES, TrajectoryKind

COMBOS = [(c, s) for c in sorted(CONTROLLERS) for s in sorted(SATURATIONS)]
IDS = [f"{c}-{s}" for c, s in COMBOS]
#: The kinds ``_Shadow`` re-implements (the built-in observers).
SHADOW_KINDS = ("smc", "grnn", "mlp")
SHADOW_COMBOS = [(c, s) for c, s in COMBOS if c in SHADOW_KINDS]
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


@pytest.mark.parametrize(("kind", "sat"), SHADOW_COMBOS, ids=[f"{c}-{s}" for c, s in SHADOW_COMBOS])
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


# ------------------------------------------------------------- the registries' contracts
@pytest.mark.parametrize("name", sorted(SATURATIONS))
def test_every_saturation_passes_the_saturation_contract(name):
    contracts.check_saturation(SATURATIONS[name])


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_controller_kind_passes_the_observer_contract(kind):
    contracts.check_observer(CONTROLLERS[kind], ControllerConfig(kind=kind))


@pytest.mark.parametrize("name", sorted(METRICS))
def test_every_added_metric_passes_the_metric_contract(name):
    contracts.check_metric(METRICS[name])


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_added_effect_passes_the_effect_contract(name):
    contracts.check_effect(EFFECTS[name])


_L = 1.0 - 1e-4  # a limit short of 1


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_every_added_trajectory_passes_the_trajectory_contract(name):
    contracts.check_trajectory(TRAJECTORIES[name])


def test_the_built_in_references_pass_the_trajectory_contract():
    """The contract is the one the schema's own references obey (joint and Cartesian)."""
    from scararepro.config import CartesianLissajous, JointLissajous
    from scararepro.core.trajectories import reference

    for trj in (JointLissajous(), CartesianLissajous(space="cartesian")):
        contracts.check_trajectory(
            TrajectoryKind(trj.space, lambda t, o, trj=trj: reference(trj, t), {})
        )


def _lissajous(t, options, dq_factor=1.0, ddq_sign=1.0):
    t = np.asarray(t)[:, None]
    w = np.array([1.0, 2.0])
    return np.sin(w * t), dq_factor * w * np.cos(w * t), -ddq_sign * w * w * np.sin(w * t)


@pytest.mark.parametrize(
    ("fn", "clause"),
    [
        (lambda t, o: _lissajous(t, o, dq_factor=0.5), "dq is not the derivative"),
        (lambda t, o: _lissajous(t, o, ddq_sign=-1.0), "ddq is not the derivative"),
        (lambda t, o: _lissajous(t, o)[:2], "must return the triple"),
        (lambda t, o: tuple(x[:, :1] for x in _lissajous(t, o)), "expected ("),
        (lambda t, o: tuple(x / (t[:, None] > 3) for x in _lissajous(t, o)), "not finite"),
        (lambda t, o: tuple(x + np.random.default_rng().random() for x in _lissajous(t, o)),
         "not deterministic"),
        (lambda t, o: (t.__setitem__(0, -1.0) or _lissajous(t, o)), "changed its argument"),
    ],
    ids=["dq", "ddq", "triple", "shape", "nan", "random", "mutate"],
)  # fmt: skip
def test_the_trajectory_contract_fails_each_clause(fn, clause):
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ContractError, match=re.escape(clause)):
            contracts.check_trajectory(TrajectoryKind("bad", fn, {}))


def _sat(fn, scalar=None):
    return Saturation("bad", fn, scalar, "", 0)


def _soft_sign(x):
    return x / (1.0 + np.abs(x))


@pytest.mark.parametrize(
    ("fn", "scalar", "clause"),
    [
        (lambda x: np.tanh(2.0 * x), None, "slope at 0 is 2"),
        (lambda x: np.tanh(x) * 1.5, None, "not bounded"),
        (lambda x: np.tanh(x) * np.where(x > 0, 1.0, 0.999), None, "not odd"),
        (lambda x: np.tanh(x) * np.exp(-1e-3 * x * x), None, "decreasing"),
        (lambda x: np.clip(x, -1, 1)[: len(np.ravel(x)) // 2 + 1], None, "shape"),
        (lambda x: np.where(np.isinf(x), np.sign(x), _L * np.tanh(x / _L)), None, "tend to 1"),
        (lambda x: np.tanh(x), lambda x: float(np.tanh(x)) + 1e-12, "scalar("),
        (lambda x: x * np.nan, None, "not finite"),
        # the docs' example before issue 25: x / (1 + |x|) is nan at +-inf (inf / inf)
        (_soft_sign, None, "s(-inf), s(inf) = nan, nan"),
    ],
    ids=["slope", "bound", "odd", "monotone", "shape", "limit", "scalar", "nan", "inf"],
)
def test_the_saturation_contract_fails_each_clause(fn, scalar, clause):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ContractError, match=re.escape(clause)):
            contracts.check_saturation(_sat(fn, scalar))


def test_soft_sign_passes_once_its_infinities_are_handled():
    """x / (1 + |x|) has a kink in s' at 0 (s(h)/h = 1 - h) and reaches 0.999 only at
    x = 1e3: both are a saturation's right; only its nan at +-inf was a defect."""

    def fn(x):
        x = np.asarray(x, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.where(np.isinf(x), np.sign(x), x / (1.0 + np.abs(x)))

    contracts.check_saturation(_sat(fn))


class _Obs:
    """An observer with a defect chosen by ``bug``."""

    count = 0

    def __init__(self, bug):
        self.bug, self.w = bug, np.zeros(2)
        _Obs.count += 1
        self.offset = _Obs.count if bug == "random" else 0

    def terms(self, qbar):
        if self.bug == "shape":
            return np.zeros(3), np.zeros((2, 2))
        if self.bug == "nan":
            return np.full(2, np.nan), np.zeros((2, 2))
        return self.w + self.offset, np.zeros((2, 2))

    def update(self, s, qbar, u, dt):
        if self.bug == "mutate":
            s *= 2.0
        self.w = self.w + dt * s

    def weight_norms(self):
        return (-1.0, 0.0) if self.bug == "negative" else (float(np.linalg.norm(self.w)), 0.0)


@pytest.mark.parametrize(
    ("bug", "clause"),
    [
        ("shape", "shape (3,), expected (2,)"),
        ("nan", "not finite"),
        ("mutate", "changed its arguments"),
        ("random", "not deterministic"),
        ("negative", "is negative"),
    ],
)
def test_the_observer_contract_fails_each_clause(bug, clause):
    from scararepro.core.controllers import ControllerKind

    entry = ControllerKind("bad", lambda cfg, lo, hi: _Obs(bug), None, None)
    with pytest.raises(ContractError, match=re.escape(clause)):
        contracts.check_observer(entry, ControllerConfig())


def test_the_observer_contract_fails_a_missing_method_and_a_raising_factory():
    from scararepro.core.controllers import ControllerKind

    entry = ControllerKind("bad", lambda cfg, lo, hi: object(), None, None)
    with pytest.raises(ContractError, match="lacks the method"):
        contracts.check_observer(entry, ControllerConfig())
    entry = ControllerKind("bad", lambda cfg, lo, hi: 1 / 0, None, None)
    with pytest.raises(ContractError, match="the factory raised ZeroDivisionError"):
        contracts.check_observer(entry, ControllerConfig())


@pytest.mark.parametrize(
    ("fn", "clause"),
    [
        (lambda t, e, u: float("nan"), "returned nan"),
        (lambda t, e, u: np.abs(e).sum(axis=0), "expected a float"),
        (lambda t, e, u: True, "expected a float"),
        (lambda t, e, u: float(np.random.default_rng().random()), "not deterministic"),
        (lambda t, e, u: float(e.sort(axis=0) or 0.0), "changed its arguments"),
        (lambda t, e, u: 1 / 0, "raised ZeroDivisionError"),
    ],
    ids=["nan", "array", "bool", "random", "mutate", "raise"],
)
def test_the_metric_contract_fails_each_clause(fn, clause):
    with pytest.raises(ContractError, match=re.escape(clause)):
        contracts.check_metric(Metric("bad", fn))


def test_an_added_metric_passes_and_reaches_compute():
    """A metric with a known value: the peak |u| of a command whose peak is known."""
    from scararepro.core import metrics

    entry = register_metric("_test_peak_u", lambda t, e, u: float(np.abs(u).max()), "1")
    try:
        contracts.check_metric(entry)
        t = np.linspace(0.0, 1.0, 11)
        u = np.zeros((11, 2))
        u[4, 1] = -3.5
        out = metrics.compute(t, np.zeros((11, 2)), u)
        assert out["_test_peak_u"] == 3.5 == out["u2_max_abs"]
    finally:
        METRICS.pop("_test_peak_u", None)


def test_an_added_metric_may_not_replace_a_built_in_one():
    from scararepro.core import metrics

    register_metric("IAE", lambda t, e, u: 0.0)
    try:
        with pytest.raises(ValueError, match="would replace a built-in metric"):
            metrics.compute(np.linspace(0, 1, 3), np.zeros((3, 2)), np.zeros((3, 2)))
    finally:
        METRICS.pop("IAE", None)


class _Eff:
    count = 0

    def __init__(self, bug):
        self.bug = bug
        _Eff.count += 1
        self.k = _Eff.count

    def measure(self, q, dq, t):
        if self.bug == "pair":
            return q
        if self.bug == "mutate":
            q += 1.0
        return q, dq

    def command(self, u, t):
        if self.bug == "shape":
            return u[:1]
        if self.bug == "random":
            return u + self.k
        return u


@pytest.mark.parametrize(
    ("bug", "clause"),
    [
        ("pair", "must return the pair"),
        ("mutate", "changed its arguments"),
        ("shape", "shape (1,), expected (2,)"),
        ("random", "not deterministic"),
    ],
)
def test_the_effect_contract_fails_each_clause(bug, clause):
    from scararepro.core.hardware import HardwareEffect

    entry = HardwareEffect("bad", lambda opts, ts, n: _Eff(bug), {})
    with pytest.raises(ContractError, match=re.escape(clause)):
        contracts.check_effect(entry)
    with pytest.raises(ContractError, match="expected a number"):
        contracts.check_effect(HardwareEffect("bad", lambda o, ts, n: _Eff(""), {"x": "a"}))


def test_registering_refuses_duplicates_in_every_registry():
    with pytest.raises(ValueError, match="already registered"):
        register_controller("grnn", lambda cfg, lo, hi: NoObserver())
    entry = register_effect("_test_fx", lambda o, ts, n: _Eff(""), {"a": 1.0})
    try:
        contracts.check_effect(entry)
        with pytest.raises(ValueError, match="already registered"):
            register_effect("_test_fx", lambda o, ts, n: _Eff(""))
    finally:
        EFFECTS.pop("_test_fx", None)
    with pytest.raises(ValueError, match="identifier"):
        register_metric("a b", lambda t, e, u: 0.0)
