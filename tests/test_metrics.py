"""Metrics against closed forms (eq. 48 IAE/ITAE, RMS, max, total variation, chattering)."""

from __future__ import annotations

import numpy as np
import pytest

from scararepro.core import metrics

A, W, B = 0.3, 2.0 * np.pi, 0.05  # e1 = A sin(W t) [rad], e2 = B t [rad]
N_HALF = 6  # T = N_HALF half-periods, so the kinks of |sin| fall on grid nodes
T = N_HALF * np.pi / W


def _signal(n_per_half: int):
    t = np.linspace(0.0, T, N_HALF * n_per_half + 1)
    e = np.stack([A * np.sin(W * t), B * t], axis=1)
    return t, e


def _closed_forms():
    # int_0^{n pi / w} |sin w t| dt = 2 n / w;  int_0^{n pi / w} t |sin w t| dt = pi n^2 / w^2
    iae = 2 * A * N_HALF / W + B * T**2 / 2
    itae = A * np.pi * N_HALF**2 / W**2 + B * T**3 / 3
    return iae, itae


@pytest.mark.parametrize("n_per_half", [50, 100, 200])
def test_iae_itae_equal_closed_forms_within_trapezoid_bound(n_per_half):
    t, e = _signal(n_per_half)
    h = t[1] - t[0]
    iae_true, itae_true = _closed_forms()
    # Composite trapezoid on each smooth piece: |error| <= T h^2 max|f''| / 12.
    # IAE: f = A|sin Wt| + B t, f'' = -A W^2 |sin| -> max|f''| = A W^2.
    # ITAE: f = t A|sin Wt| + B t^2, |f''| = |A (2W cos - t W^2 sin) + 2B| <= A (2W + T W^2) + 2B.
    bound_iae = T * h**2 * A * W**2 / 12
    bound_itae = T * h**2 * (A * (2 * W + T * W**2) + 2 * B) / 12
    assert abs(metrics.iae(t, e) - iae_true) <= bound_iae
    assert abs(metrics.itae(t, e) - itae_true) <= bound_itae
    out = metrics.compute(t, e, np.zeros_like(e), units="rad")
    assert out["IAE"] == metrics.iae(t, e) and out["ITAE"] == metrics.itae(t, e)


def test_trapezoid_error_converges_as_h_squared():
    iae_true, itae_true = _closed_forms()
    err = {}
    for n in (50, 100):
        t, e = _signal(n)
        err[n] = (abs(metrics.iae(t, e) - iae_true), abs(metrics.itae(t, e) - itae_true))
    for k, name in enumerate(("IAE", "ITAE")):
        ratio = err[50][k] / err[100][k]
        assert 3.5 < ratio < 4.5, f"{name} error ratio {ratio:.3f} for h -> h/2, expected 4"


def test_deg_units_scale_every_error_metric_by_180_over_pi():
    t, e = _signal(50)
    rad = metrics.compute(t, e, np.zeros_like(e), units="rad")
    deg = metrics.compute(t, e, np.zeros_like(e), units="deg")
    for k in ("IAE", "ITAE", "IAE_1", "IAE_2", "rms_e1", "rms_e2", "max_abs_e1", "e_norm_max"):
        assert deg[k] == pytest.approx(rad[k] * 180 / np.pi, rel=1e-12), k


def test_rms_max_norm_and_total_variation_of_known_signals():
    t, e = _signal(100)  # peaks of sin(W t) at t = (k + 1/2) pi / W are grid nodes
    u = np.stack([4.0 * np.sin(W * t), np.full_like(t, -2.0)], axis=1)
    out = metrics.compute(t, e, u, units="rad")
    # rms of A sin over whole half-periods is A / sqrt(2); the trapezoid rule is exact for
    # sin^2 on a uniform grid over whole periods (an aliasing-free trigonometric sum).
    assert out["rms_e1"] == pytest.approx(A / np.sqrt(2), rel=1e-12)
    assert out["rms_e2"] == pytest.approx(B * T / np.sqrt(3), rel=1e-4)  # h^2 error ~ 1e-5
    assert out["max_abs_e1"] == pytest.approx(A, rel=1e-12)
    assert out["max_abs_e2"] == pytest.approx(B * T, rel=1e-12)
    np.testing.assert_allclose(metrics.error_norm(e), np.hypot(e[:, 0], e[:, 1]), rtol=1e-15)
    assert out["e_norm_max"] == pytest.approx(np.hypot(e[:, 0], e[:, 1]).max())
    # total variation of U sin over N half-periods = 2 U N (monotone between grid peaks)
    assert out["tv_u1_per_s"] == pytest.approx(2 * 4.0 * N_HALF / T, rel=1e-12)
    assert out["tv_u2_per_s"] == 0.0
    assert out["u1_max_abs"] == pytest.approx(4.0) and out["u2_max_abs"] == 2.0
    # u^2 integral: 16 T / 2 + 4 T
    assert out["u_sq_integral"] == pytest.approx(16 * T / 2 + 4 * T, rel=1e-9)
    assert out["duration"] == pytest.approx(T)


def test_chatter_pct_of_clean_and_dithered_sinusoids():
    ts, f, amp = 1e-3, 1.0, 10.0  # sample time [s], frequency [Hz], amplitude
    t = np.arange(0, 3001) * ts
    w = 2 * np.pi * f
    clean = amp * np.sin(w * t)
    half = int(round(0.02 / ts)) // 2  # half-width of the chatter_window = 0.02 s average
    # A centred mean over 2H+1 samples maps sin to D sin with
    # D = (1/(2H+1)) sum_j cos(w j h) ~ 1 - w^2 h^2 H (H+1) / 6, so the residual is
    # amp (1 - D): the clean sinusoid's "chattering" is this, about 0.07 %.
    resid = 100 * (1 - np.mean(np.cos(w * ts * np.arange(-half, half + 1))))
    dither_amp = 1.5
    dither = dither_amp * (-1.0) ** np.arange(len(t))  # square wave at the Nyquist rate
    u = np.stack([clean, clean + dither], axis=1)
    out = metrics.compute(t, np.zeros_like(u), u, units="rad", chatter_window=0.02)
    assert out["chatter_pct_u1"] == pytest.approx(resid, rel=0.05)
    assert out["chatter_pct_u1"] < 0.1
    # The average of 2H+1 alternating samples is +-dither/(2H+1), so the high-frequency part
    # is dither (1 - 1/(2H+1)) plus the sinusoid residual; max|u| = amp + dither at a peak.
    expected = 100 * dither_amp * (1 - 1 / (2 * half + 1)) / (amp + dither_amp)
    assert out["chatter_pct_u2"] == pytest.approx(expected, abs=resid * 1.5)


def test_moving_average_reproduces_linear_signals_at_every_sample():
    x = np.stack([np.linspace(-3, 5, 101), np.full(101, 2.0)], axis=1)
    for window in (1, 2, 7, 20, 300):
        np.testing.assert_allclose(metrics.moving_average(x, window), x, atol=1e-12)


def test_metrics_of_a_series_that_starts_later_are_shift_invariant():
    """A logged trial starting at t0 != 0: RMS, total variation per second, mean error norm,
    duration, IAE and the maxima depend only on t - t0; ITAE gains exactly t0 * IAE."""
    t, e = _signal(100)
    u = np.stack([4.0 * np.sin(W * t), np.cos(W * t)], axis=1)
    base = metrics.compute(t, e, u, units="rad")
    t0 = 7.25
    late = metrics.compute(t + t0, e, u, units="rad")
    keys = ("duration", "IAE", "IAE_1", "rms_e1", "rms_e2", "tv_u1_per_s", "tv_u2_per_s")
    for k in (*keys, "e_norm_mean", "e_norm_max", "max_abs_e1", "u_sq_integral"):
        # the same sums over shifted abscissae: differences of t + t0 round at eps * t0
        assert late[k] == pytest.approx(base[k], rel=1e-9), k
    # int t |e| over [t0, t0 + T] = int (s + t0) |e| ds = ITAE + t0 IAE (by definition)
    assert late["ITAE"] == pytest.approx(base["ITAE"] + t0 * base["IAE"], rel=1e-9)
    # and the closed forms: rms of A sin over whole half-periods is A / sqrt(2)
    assert late["rms_e1"] == pytest.approx(A / np.sqrt(2), rel=1e-9)
    assert late["tv_u1_per_s"] == pytest.approx(2 * 4.0 * N_HALF / T, rel=1e-9)
    assert late["duration"] == pytest.approx(T, rel=1e-12)


def test_mean_error_norm_on_uneven_sampling_is_the_time_average():
    """||e|| = 1 for t < 1 and 3 after, sampled densely early and sparsely late: the mean
    is the time average (1 * 1 + 3 * 1) / 2 = 2 up to the trapezoid across the jump."""
    t = np.concatenate([np.linspace(0.0, 1.0, 1001), [1.0 + 1e-6], np.linspace(1.1, 2.0, 10)])
    en = np.where(t <= 1.0, 1.0, 3.0)
    e = np.stack([en, np.zeros_like(en)], axis=1)
    out = metrics.compute(t, e, np.zeros_like(e), units="rad")
    # the jump is linearly interpolated over 1e-6 s: error 1e-6 * (3 - 1) / 2 / 2 s = 5e-7
    assert out["e_norm_mean"] == pytest.approx(2.0, abs=1e-6)
    # IAE over the same samples: 1 + 3 * (2 - 1) = 4 minus the same sliver
    assert out["IAE"] == pytest.approx(4.0, abs=2e-6)
    assert out["rms_e1"] == pytest.approx(np.sqrt((1 + 9) / 2), abs=1e-5)


# --------------------------------------------------------------------------- issue 13
# Short series, the chattering index's window and skip, the defaults: hand-computed values.
def test_a_single_sample_has_zero_integrals_and_duration():
    e = np.array([[0.3, -0.4]])  # ||e|| = 0.5 rad
    out = metrics.compute(np.array([3.0]), e, np.array([[1.0, 2.0]]), units="rad")
    for k in ("IAE", "ITAE", "duration", "IAE_1", "rms_e1", "rms_e2", "tv_u1_per_s"):
        assert out[k] == 0.0, k
    assert out["u_sq_integral"] == 0.0 and out["chatter_pct_u1"] == 0.0
    assert out["e_norm_mean"] == pytest.approx(0.5) and out["e_norm_max"] == pytest.approx(0.5)
    assert np.isnan(out["ITAE_over_IAE"])  # IAE = 0


def test_two_samples_half_a_second_apart_starting_late():
    """t = (2, 2.5): every integral is one trapezoid, by hand."""
    t = np.array([2.0, 2.5])
    e = np.array([[0.1, 0.0], [0.3, 0.0]])
    u = np.array([[1.0, 0.0], [3.0, 0.0]])
    out = metrics.compute(t, e, u, units="rad")
    assert out["duration"] == 0.5
    assert out["IAE"] == pytest.approx(0.5 * (0.1 + 0.3) / 2, rel=1e-12)  # 0.1
    assert out["ITAE"] == pytest.approx(0.5 * (2.0 * 0.1 + 2.5 * 0.3) / 2, rel=1e-12)
    assert out["ITAE_over_IAE"] == pytest.approx(2.375, rel=1e-12)
    assert out["e_norm_mean"] == pytest.approx(0.2, rel=1e-12)  # IAE / duration
    assert out["rms_e1"] == pytest.approx(np.sqrt(0.05), rel=1e-12)  # (0.01 + 0.09) / 2
    assert out["tv_u1_per_s"] == pytest.approx(4.0, rel=1e-12)  # |3 - 1| / 0.5
    assert out["u_sq_integral"] == pytest.approx(2.5, rel=1e-12)
    assert out["chatter_pct_u2"] == 0.0  # u2 = 0: max |u2| = 0


def test_itae_over_iae_is_the_error_weighted_mean_time():
    t = np.linspace(0.0, 1.0, 101)
    e = np.stack([np.full_like(t, 0.5), np.zeros_like(t)], axis=1)  # constant |e|
    out = metrics.compute(t, e, np.zeros_like(e), units="rad")
    assert out["ITAE_over_IAE"] == pytest.approx(0.5, rel=1e-12)  # mean of t over [0, 1]


def _chatter_series():
    """t = 0, .5, 1, 1.5; u1 = (0, 0, 4, 0); window 1 s = 2 samples: half-width 1.

    Centred means by hand: (0, 4/3, 4/3, 0) (the ends shrink to one sample), so
    |u - mean| = (0, 4/3, 8/3, 0) and max |u1| = 4."""
    t = np.array([0.0, 0.5, 1.0, 1.5])
    u = np.stack([np.array([0.0, 0.0, 4.0, 0.0]), np.zeros(4)], axis=1)
    return t, np.zeros_like(u), u


def test_chatter_index_skips_the_first_chatter_skip_seconds():
    t, e, u = _chatter_series()
    out = metrics.compute(t, e, u, units="rad", chatter_window=1.0, chatter_skip=1.0)
    # t >= 1 keeps (8/3, 0): the 99th percentile, linear between the sorted pair, 0.99 * 8/3
    assert out["chatter_pct_u1"] == pytest.approx(100 * 0.99 * (8 / 3) / 4, rel=1e-12)
    assert out["chatter_pct_u2"] == 0.0
    # a skip longer than the trial keeps every sample: sorted (0, 0, 4/3, 8/3), P99 at
    # position 2.97: 4/3 + 0.97 * 4/3
    out = metrics.compute(t, e, u, units="rad", chatter_window=1.0, chatter_skip=10.0)
    assert out["chatter_pct_u1"] == pytest.approx(100 * 1.97 * (4 / 3) / 4, rel=1e-12)


def test_a_window_of_one_sample_sees_no_chattering():
    t, e, u = _chatter_series()
    out = metrics.compute(t, e, u, units="rad", chatter_window=0.6, chatter_skip=0.0)
    assert out["chatter_pct_u1"] == 0.0  # round(0.6 / 0.5) = 1 sample: no averaging


def test_moving_average_by_hand():
    x = np.array([0.0, 1.0, 0.0, 1.0, 0.0])[:, None]
    # window 2 or 3: half-width 1 inside, 0 at the two ends
    for window in (2, 3):
        np.testing.assert_allclose(
            metrics.moving_average(x, window).ravel(), [0, 1 / 3, 2 / 3, 1 / 3, 0], rtol=1e-15
        )
    # window 1 is the signal itself, exactly (no cumulative-sum roundoff)
    big = np.array([[1e20], [1.0], [-1e20], [3.0]])
    assert np.array_equal(metrics.moving_average(big, 1), big)


def test_defaults_are_degrees_a_20_ms_window_and_a_1_s_skip():
    """The defaults, against values computed by hand: IAE in degrees, and a dither that
    lives only in [1, 2) s, seen by the index only with the 1 s skip and the 20 ms window."""
    ts, amp, dither = 1e-3, 10.0, 1.5
    t = np.arange(0, 3001) * ts
    e = np.stack([np.full_like(t, 0.01), np.zeros_like(t)], axis=1)  # rad
    clean = amp * np.sin(2 * np.pi * t)
    on = (t >= 1.0) & (t < 2.0)
    u = np.stack([clean + on * dither * (-1.0) ** np.arange(len(t)), clean], axis=1)
    out = metrics.compute(t, e, u)
    assert out["IAE"] == pytest.approx(0.01 * 180 / np.pi * 3.0, rel=1e-12)
    half = 10  # 20 ms / 1 ms = 20 samples: half-width 10, 21-sample centred mean
    resid = 100 * (1 - np.mean(np.cos(2 * np.pi * ts * np.arange(-half, half + 1))))
    expected = 100 * dither * (1 - 1 / (2 * half + 1)) / (amp + dither)
    assert out["chatter_pct_u1"] == pytest.approx(expected, abs=resid * 1.5)
    assert out["chatter_pct_u2"] < 0.1  # the clean sinusoid: its residual only


def test_compute_for_passes_every_metrics_setting():
    from scararepro.config import MetricsConfig

    t, e, u = _chatter_series()
    e = e + np.array([0.2, 0.0])  # |e1| = 0.2 rad over 1.5 s
    cfg = MetricsConfig(units="rad", chatter_window=1.0, chatter_skip=1.0)
    out = metrics.compute_for(cfg, t, e, u)
    assert out["IAE"] == pytest.approx(0.3, rel=1e-12)  # rad, not deg
    assert out["chatter_pct_u1"] == pytest.approx(100 * 0.99 * (8 / 3) / 4, rel=1e-12)


def _chatter_by_definition(t, u, window_s, skip_s):
    """docs/model.md's index written out: the centred mean of half-width
    ``min(round(window / Ts) // 2, k, N - 1 - k)`` by slices, then the 99th percentile of
    ``|u - mean|`` over ``t >= t0 + skip`` over ``max |u|``."""
    n, half = len(t), int(round(window_s / (t[1] - t[0]))) // 2
    hf = np.empty(n)
    for k in range(n):
        h = min(half, k, n - 1 - k)
        hf[k] = u[k] - u[k - h : k + h + 1].mean()
    keep = t >= t[0] + skip_s
    return 100.0 * np.percentile(np.abs(hf[keep]), 99.0) / np.abs(u).max()


def test_compute_takes_its_defaults_from_the_metrics_section_at_a_fine_step():
    """At Ts = 0.1 ms the window's samples resolve a 1 % change of ``chatter_window`` (200
    samples, against 202 for 0.0202 s: at 1 ms both round to 20), and a burst that lives
    only in [1, 1.01) s is 2 % of the samples kept after the 1 s skip, so a skip of 1.01 s
    drops it from the 99th percentile. compute's defaults, compute_for(MetricsConfig()) and
    the definition at the documented 20 ms / 1 s agree; the changed settings do not."""
    from scararepro.config import MetricsConfig

    ts = 1e-4
    t = np.arange(15_001) * ts
    rng = np.random.default_rng(3)
    burst = ((t >= 1.0) & (t < 1.01)) * 10.0 * (-1.0) ** np.arange(len(t))
    u = np.stack([rng.normal(0.0, 1.0, len(t)) + burst, np.sin(2 * np.pi * 50 * t)], axis=1)
    e = np.full_like(u, 0.01)
    out = metrics.compute(t, e, u)
    assert out == metrics.compute_for(MetricsConfig(), t, e, u)
    for j in (0, 1):
        want = _chatter_by_definition(t, u[:, j], 0.02, 1.0)
        assert out[f"chatter_pct_u{j + 1}"] == pytest.approx(want, rel=1e-9)
    # the oracle tells the neighbouring settings apart, by far more than its tolerance
    assert _chatter_by_definition(t, u[:, 1], 0.0202, 1.0) != pytest.approx(
        out["chatter_pct_u2"], rel=1e-4
    )
    assert _chatter_by_definition(t, u[:, 0], 0.02, 1.01) < 0.5 * out["chatter_pct_u1"]


def test_the_metrics_section_defaults_are_the_documented_ones():
    """docs/model.md: errors in degrees, a 20 ms window, a 1 s skip. Every stored trial's
    chattering index depends on them (module-level data, which mutmut does not mutate)."""
    from scararepro.config import MetricsConfig

    assert MetricsConfig().model_dump() == {
        "units": "deg",
        "chatter_window": 0.02,
        "chatter_skip": 1.0,
    }


def test_the_metrics_schema_version_names_this_set_of_keys():
    """metrics.json carries METRICS_SCHEMA; a reader relies on it for the keys below. A key
    added, renamed or removed must come with a new version (and this list)."""
    t, e, u = _chatter_series()
    per_joint = ("IAE_{}", "rms_e{}", "max_abs_e{}", "u{}_max_abs", "tv_u{}_per_s",
                 "chatter_pct_u{}")  # fmt: skip
    keys = {"IAE", "ITAE", "duration", "e_norm_max", "e_norm_mean", "u_sq_integral",
            "ITAE_over_IAE"} | {k.format(i) for k in per_joint for i in (1, 2)}  # fmt: skip
    assert (metrics.METRICS_SCHEMA, set(metrics.compute(t, e, u))) == (1, keys)


def test_a_window_of_one_sample_is_not_a_number():
    """T = chatter_skip (issue 25.7): only the last sample is in the window, where the centred
    average is the sample itself; the index is NaN, not round-off. One sample more: a number."""
    t = np.linspace(0.0, 1.0, 1001)
    u = np.stack([np.sin(40 * t) + 0.3 * np.sign(np.sin(900 * t)), np.cos(t)], axis=1)
    e = np.zeros_like(u)
    out = metrics.compute(t, e, u, units="rad", chatter_skip=1.0)
    assert np.isnan(out["chatter_pct_u1"]) and np.isnan(out["chatter_pct_u2"])
    assert np.isfinite(out["IAE"])  # the rest is unchanged
    out = metrics.compute(t, e, u, units="rad", chatter_skip=0.998)
    assert np.isfinite(out["chatter_pct_u1"]) and out["chatter_pct_u1"] > 0
