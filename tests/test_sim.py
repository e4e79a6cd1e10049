"""Closed-loop oracles: exact-model tracking vs the linearised loop, adaptation, determinism."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import deep_update, make_trial
from scipy.linalg import expm

from scararepro.core.model import mass_matrix
from scararepro.core.scenario import plant_params
from scararepro.core.sim import simulate
from scararepro.core.trajectories import reference
from scararepro.results import runner
from scararepro.results.storage import read_series

E0 = 0.002  # initial position error [rad], both joints
# Slow Lissajous: the first joint-velocity reversals are at pi / (2 w) = 5.2 s and 2.6 s,
# after T. With Coulomb friction as sign(dq) a sampled controller cannot compensate the
# flip inside a sample (the plant sticks near dq = 0 for ~0.3 s), so an exact-model
# oracle has to stay away from reversals; see the report of issue 2.
MATCHED = {
    "controller": {"kind": "smc"},
    "trajectory": {"omega": [0.3, 0.6], "initial_error": [E0, E0]},
    "plant": {"coriolis": "printed", "friction": {"coulomb_width": 0.0}},
    "timing": {"T": 2.5, "Ts": 0.001},
}


def _closed_loop_matrix(law_form: str, alpha: float, k: float) -> np.ndarray:
    """Linearised error dynamics in (r, e) with s'(0) = 1 and k = b1 b2.

    paper (eq. 14): dr = alpha de - k r = (alpha - k) r - alpha^2 e;  de = r - alpha e.
    textbook:       dr = -k r;                                       de = r - alpha e.
    """
    if law_form == "paper":
        return np.array([[alpha - k, -alpha * alpha], [1.0, -alpha]])
    return np.array([[-k, 0.0], [1.0, -alpha]])


def _zoh_bound(cfg) -> float:
    """Quasi-static error caused by the zero-order hold [rad].

    Within a sample u is held, so the plant's acceleration drifts from the designed one by
    d(tau) = tau d/dt[M^-1 (u - N)] - tau dddq_ref, with mean over the sample
    |d| <= (Ts/2) (sup|dddq_ref| + ||M^-1||_inf max(v1, v2) sup|ddq_ref|): the viscous
    term dominates (M^-1 V ~ 150 /s for joint 2). A constant d on dr gives, at DC, r = alpha e
    and e = d / (alpha b1 b2) for both law forms.
    """
    g = cfg.controller.gains
    alpha = g.alpha_pair[0]
    t = np.linspace(0.0, cfg.timing.T, 2501)
    q, _, ddq = reference(cfg.trajectory, t)
    p = plant_params(cfg, 0.0)
    minv = max(np.abs(np.linalg.inv(mass_matrix(qq, p))).sum(axis=1).max() for qq in q)
    jerk = np.abs(np.gradient(ddq, t, axis=0)).max()
    d = cfg.timing.Ts / 2 * (jerk + minv * max(p.v1, p.v2) * np.abs(ddq).max())
    return d / (alpha * g.b1 * g.b2)


@pytest.mark.parametrize("law_form", ["paper", "textbook"])
def test_exact_model_tracks_like_the_linearised_loop(law_form):
    cfg = make_trial(**deep_update(MATCHED, {"controller": {"law_form": law_form}}))
    res = simulate(cfg)
    assert res.status == "ok"
    g = cfg.controller.gains
    alpha, k = g.alpha_pair[0], g.b1 * g.b2
    a = _closed_loop_matrix(law_form, alpha, k)
    lam = np.linalg.eigvals(a)
    # characteristic polynomials: paper s^2 + k s + alpha k; textbook (s + k)(s + alpha)
    trace = -k if law_form == "paper" else -(k + alpha)
    np.testing.assert_allclose(np.poly(a), [1.0, -trace, alpha * k], rtol=1e-12)
    assert np.all(lam.real < 0)
    # linear response from e(0) = E0, de(0) = 0 -> r(0) = alpha E0
    step = expm(a * cfg.timing.Ts)  # exact transition over one sample
    x, e_lin = np.array([alpha * E0, E0]), np.empty(len(res.t))
    for i in range(len(res.t)):
        e_lin[i], x = x[1], step @ x
    bound = _zoh_bound(cfg)
    # safety factor 2: the bound neglects the Coriolis rates and sampling of the relay xi sign(r)
    dev = np.abs(res.e - e_lin[:, None]).max()
    assert dev < 2 * bound, f"{law_form}: |e - e_lin| = {dev:.3g} > 2 x ZOH bound {bound:.3g}"
    # steady state: after the linear transient has fallen below the bound (slow eigenvalue
    # ~ -alpha: ~1.3 s here), the error stays within the ZOH residual
    below = np.abs(e_lin) < bound
    t_settle = res.t[np.argmax(below & np.flip(np.cumprod(np.flip(below))).astype(bool))]
    assert t_settle < cfg.timing.T - 0.5
    steady = np.abs(res.e[res.t >= t_settle]).max()
    assert steady < 3 * bound, f"{law_form}: steady |e| = {steady:.3g} > 3 x {bound:.3g}"


def test_a_model_mismatch_breaks_the_exact_model_bound():
    # the oracle above can fail: with 20 % more viscous friction than the nominal model the
    # same loop leaves the bound by two orders of magnitude (a 1 kg payload barely shows on
    # this slow reference: ~1x the bound)
    cfg = make_trial(**deep_update(MATCHED, {"plant": {"friction": {"viscous_scale": 1.2}}}))
    res = simulate(cfg)
    assert np.abs(res.e[res.t >= 1.5]).max() > 10 * _zoh_bound(cfg)


def test_grnn_lowers_iae_under_a_payload_mismatch(tmp_path):
    # A 1 kg tip payload raises M by m J^T J (~40 % of m22) and is unknown to the nominal
    # model: the non-adaptive SMC keeps a persistent error, whereas the GRNN's estimate of
    # the mismatch (eqs. 29-30, b3 = 50) builds up within ~1 s. Default (paper-scale) gains,
    # T = 3 s: long enough for the observer to learn, short for the test budget.
    iae = {}
    for kind in ("smc", "grnn"):
        cfg = make_trial(controller={"kind": kind}, plant={"payload": {"mass": 1.0}},
                         timing={"T": 3.0})  # fmt: skip
        out = runner.run_trial(cfg, tmp_path / kind)
        assert out.metrics["status"] == "ok"
        iae[kind] = out.metrics["IAE"]
    assert iae["grnn"] < 0.9 * iae["smc"], iae


def test_same_config_and_seed_give_identical_bits(tmp_path):
    cfg = make_trial(controller={"kind": "grnn"}, plant={"noise": {"q_std": 1e-4, "dq_std": 1e-3}},
                     timing={"T": 1.0, "seed": 7})  # fmt: skip
    a = runner.run_trial(cfg, tmp_path / "a")
    b = runner.run_trial(cfg, tmp_path / "b")
    assert (tmp_path / "a/metrics.json").read_bytes() == (tmp_path / "b/metrics.json").read_bytes()
    sa, sb = read_series(tmp_path / "a"), read_series(tmp_path / "b")
    assert list(sa.columns) == list(sb.columns)
    for col in sa.columns:
        assert np.array_equal(sa[col].to_numpy(), sb[col].to_numpy()), col
    assert json.loads((tmp_path / "a/metrics.json").read_text())["seed"] == 7
    # NaN-safe: a 1 s trial's chattering window (chatter_skip 1 s) is empty: NaN in both
    assert a.metrics.keys() == b.metrics.keys()
    assert all(x == b.metrics[k] or (x != x and b.metrics[k] != b.metrics[k])
               for k, x in a.metrics.items())  # fmt: skip


def test_diverging_trial_is_reported_not_written_as_nans():
    cfg = make_trial(plant={"dq_max": 0.2})  # the reference itself moves at 0.5 rad/s
    res = simulate(cfg)
    assert res.status == "diverged" and res.reason and "dq_max" in res.reason
    assert 0.0 < res.diverged_at < cfg.timing.T
    assert np.all(np.isfinite(res.q)) and len(res.t) < 2001
