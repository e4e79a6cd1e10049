"""The compiled engine against its oracle, the reference loop ``sim.simulate``.

Tolerances. The two implementations run the same equations in the same order except for
the summation order inside numpy's matmul / einsum / BLAS (the kernel uses plain loops),
i.e. differences of a few ulp per sample. The closed loop is contracting, so those do
not grow: over these short trials the series agree to ~1e-14 and the IAE to ~1e-16
relative. We assert IAE to 1e-12 relative (the brief's contract) and series to 1e-10
absolute (rad, rad/s and command units, all O(1)), which leaves 4 orders of margin and
still fails on any real equation difference (those show up at >= 1e-6).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import make_trial

from scararepro import engine
from scararepro import metrics as metrics_mod
from scararepro.controllers import CONTROLLERS
from scararepro.runner import trial_metrics
from scararepro.saturation import SATURATIONS
from scararepro.sim import simulate as ref_simulate

IAE_RTOL = 1e-12  # the engine contract; see the module docstring
SERIES_ATOL = 1e-10  # absolute, on O(1) quantities; see the module docstring
T_SHORT = 0.6  # [s]: 600 samples, long enough for the observer and the clipping to act
FIELDS = ("t", "q", "dq", "q_ref", "dq_ref", "e", "r", "u", "delta_hat", "w_norms")

#: A scenario where every part of the loop acts: initial error, payload mismatch.
BASE = {
    "timing": {"T": T_SHORT},
    "trajectory": {"initial_error": [0.05, -0.05], "initial_velocity_error": [0.1, 0.0]},
    "plant": {"payload": {"mass": 0.5}, "coriolis": "consistent"},
}


def cfg_of(**over):
    from conftest import deep_update

    return make_trial(**deep_update(BASE, over))


def assert_equivalent(cfg, rtol=0.0):
    ref = ref_simulate(cfg)
    fast = engine.simulate(cfg)
    assert (fast.status, fast.diverged_at, fast.reason) == (ref.status, ref.diverged_at, ref.reason)
    assert fast.loop_fallbacks == ref.loop_fallbacks
    for f in FIELDS:
        a, b = getattr(ref, f), getattr(fast, f)
        assert a.shape == b.shape, f
        np.testing.assert_allclose(b, a, rtol=rtol, atol=SERIES_ATOL, err_msg=f)
    iae_ref = metrics_mod.iae(ref.t, ref.e)
    iae_fast = metrics_mod.iae(fast.t, fast.e)
    assert iae_ref > 0
    assert abs(iae_fast - iae_ref) <= IAE_RTOL * iae_ref, (iae_fast, iae_ref)
    return ref, fast


# ------------------------------------------------------------------ registry contract
@pytest.mark.parametrize("loop", ["solve", "previous"])
@pytest.mark.parametrize("law_form", ["paper", "textbook"])
@pytest.mark.parametrize("sat", sorted(SATURATIONS))
@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_controller_and_saturation_matches_reference(kind, sat, law_form, loop):
    assert_equivalent(
        cfg_of(
            controller={"kind": kind, "law_form": law_form, "loop": loop}, saturation={"kind": sat}
        )
    )


OPTIONS = {
    "noise": {"plant": {"noise": {"q_std": 1e-4, "dq_std": 1e-3}}, "timing": {"seed": 7}},
    "payload_change": {"plant": {"payload": {"change": {"time": 0.3, "mass": 2.0}}}},
    # clipping on ~60 % of the samples; a tighter limit winds the observer up (it adapts
    # with the unclipped u, as the reference does) until the loop is ill-conditioned
    "u_max": {"plant": {"u_max": 9.0}},
    "quantisation": {"plant": {"quantisation": {"q_step": 1e-4, "dq_step": 1e-3}}},
    "substeps": {"timing": {"substeps": 3}},
    "sign_coulomb": {"plant": {"friction": {"coulomb_width": 0.0}}},
    "printed_plant": {"plant": {"coriolis": "printed", "inertia_scale": 1.3}},
    "consistent_model": {"controller": {"model_coriolis": "consistent"}},
    "adapt_sin_atan": {"controller": {"adaptation_signal": "sin_atan"}},
    "diagonal": {"controller": {"grnn": {"input_coupling": "diagonal"}}},
    "big_grnn": {"controller": {"grnn": {"points": [5, 5, 3, 3], "chi_points": [4, 4]}}},
    "per_joint_gains": {"controller": {"gains": {"alpha": [2.0, 3.0], "xi": [0.5, 0.2]}}},
    "cartesian": {
        "trajectory": {"space": "cartesian", "centre": [0.45, 0.0], "amplitude": [0.15, 0.1]}
    },
    "smooth_start": {"trajectory": {"smooth_start": {"duration": 0.4}}},
    "fault_measurement": {"faults": {"rate": 0.05, "hold_samples": 5, "target": "measurement"},
                          "plant": {"noise": {"q_std": 1e-4}}},
    "fault_command": {"faults": {"rate": 0.05, "hold_samples": 5, "target": "command"}},
    "robust_sigma": {"controller": {"robust": {"kind": "sigma", "sigma": 2.0}}},
    "robust_emod": {"controller": {"robust": {"kind": "emod", "nu": 2.0}}},
    "robust_deadzone": {"controller": {"robust": {"kind": "deadzone", "d0": 0.05}}},
    "robust_projection": {"controller": {"robust": {"kind": "projection", "bound": 0.02}}},
}  # fmt: skip


@pytest.mark.parametrize("kind", ["grnn", "mlp"])
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_every_option_matches_reference(option, kind):
    from conftest import deep_update

    assert_equivalent(cfg_of(**deep_update({"controller": {"kind": kind}}, OPTIONS[option])))


@pytest.mark.parametrize(
    "mlp, gains",
    [
        ({"hidden_gain": 0.0}, {}),
        # raw tanh features have ~hidden/2 times the regressor energy: the same rate needs
        # b3, b4 / 10, else the loop is ill-conditioned and rounding differences grow chaotically
        ({"feature_scaling": "none"}, {"b3": 5.0, "b4": 0.05}),
        ({"hidden": 7}, {}),
    ],
)
def test_mlp_variants_match_reference(mlp, gains):
    assert_equivalent(cfg_of(controller={"kind": "mlp", "mlp": mlp, "gains": gains}))


def test_u_max_actually_clips():
    _, fast = assert_equivalent(cfg_of(controller={"kind": "smc"}, plant={"u_max": 3.0}))
    assert np.abs(fast.u).max() == 3.0


def test_loop_fallback_counted_like_reference(monkeypatch):
    """A LOOP_DET_MIN above 1 forces the fallback at every sample where B != 0."""
    import scararepro.controllers as ctl

    monkeypatch.setattr(ctl, "LOOP_DET_MIN", 1.0 + 1e-9)
    ref, fast = assert_equivalent(cfg_of(controller={"kind": "grnn"}))
    assert ref.loop_fallbacks > 0


# ------------------------------------------------------------------ divergence
@pytest.mark.parametrize(
    "over, reason",
    [
        ({"plant": {"dq_max": 0.6}}, "|dq| = "),
        ({"controller": {"gains": {"b1": 1e10}}, "plant": {"dq_max": 1e300}}, "non-finite state"),
        # smc: with an observer, the 2x2 loop solve on 1e130-sized weights is a cancellation
        # whose sign (fallback or not) is decided by rounding in both implementations
        (
            {"controller": {"kind": "smc", "gains": {"b1": 1e40}}, "plant": {"dq_max": 1e300}},
            "non-finite control",
        ),
    ],
    ids=["dq_max", "state", "control"],
)
@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the reference's overflow warnings
def test_diverging_trial_diverges_at_same_time_with_same_reason(over, reason):
    # values reach 1e300 before the stop: compare relative to them as well
    ref, fast = assert_equivalent(cfg_of(**over), rtol=1e-12)
    assert ref.status == "diverged" and ref.reason.startswith(reason), ref.reason
    assert len(fast.t) < round(T_SHORT / 1e-3) + 1


# ------------------------------------------------------------------ fallback to reference
def test_user_saturation_falls_back_to_reference(monkeypatch):
    monkeypatch.setitem(SATURATIONS, "cubic_clip", lambda x: np.clip(x - x**3 / 3, -1, 1))
    cfg = cfg_of(saturation={"kind": "cubic_clip"})
    with pytest.raises(engine.EngineUnsupported, match="cubic_clip"):
        engine.simulate(cfg)
    assert not engine.available(cfg)
    res, used = engine.run(cfg, engine="auto")
    assert used == "reference" and res.status == "ok"


def test_unknown_config_key_off_default_is_unsupported(monkeypatch):
    """A schema key the kernel does not know runs only at its default value."""
    monkeypatch.setattr(engine, "KNOWN_KEYS", engine.KNOWN_KEYS - {"faults.rate"})
    engine.check_supported(cfg_of())  # at its default: fine
    with pytest.raises(engine.EngineUnsupported, match="faults.rate"):
        engine.check_supported(cfg_of(faults={"rate": 0.1}))


def test_run_rejects_unknown_engine():
    with pytest.raises(ValueError, match="engine"):
        engine.run(cfg_of(), engine="fortran")


# ------------------------------------------------------------------ batch
def test_batch_metrics_equal_reference_metrics():
    cfgs = [
        cfg_of(name="grnn", controller={"kind": "grnn"}),
        cfg_of(name="mlp", controller={"kind": "mlp"}, timing={"T": 0.4}),
        cfg_of(name="smc-noise", controller={"kind": "smc"}, plant={"noise": {"q_std": 1e-4}}),
        cfg_of(name="diverges", plant={"dq_max": 0.6}),
    ]
    out = engine.simulate_batch(cfgs, chunk_bytes=1)  # one trial per chunk
    out2 = engine.simulate_batch(cfgs)  # all in one chunk, in parallel
    assert out.series is None and len(out.metrics) == len(cfgs)
    for cfg, m, m2 in zip(cfgs, out.metrics, out2.metrics, strict=True):
        ref = ref_simulate(cfg)
        want = trial_metrics(cfg, ref)
        assert m == m2
        assert m["trial"] == cfg.name
        for k in ("status", "diverged_at", "reason", "loop_fallbacks"):
            assert m[k] == want[k], k
        for k in metrics_mod.compute(ref.t[:3], ref.e[:3], ref.u[:3]):
            v = want[k]
            assert m[k] == pytest.approx(v, rel=IAE_RTOL, abs=0, nan_ok=True), k
    assert out.metrics[-1]["status"] == "diverged"


def test_batch_decimated_series_are_reference_rows():
    cfgs = [cfg_of(name=k, controller={"kind": k}) for k in ("grnn", "mlp")]
    out = engine.simulate_batch(cfgs, store="decimated", decimate=7)
    assert out.series is not None
    for cfg, s in zip(cfgs, out.series, strict=True):
        ref = ref_simulate(cfg)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(s, f), getattr(ref, f)[::7], atol=SERIES_ATOL)


def test_batch_rejects_bad_arguments():
    with pytest.raises(ValueError, match="store"):
        engine.simulate_batch([cfg_of()], store="everything")
    with pytest.raises(ValueError, match="decimate"):
        engine.simulate_batch([cfg_of()], store="decimated", decimate=0)


# ------------------------------------------------------------------ memory, imports
def test_full_50s_trial_fits_in_tens_of_megabytes():
    res = engine.simulate(make_trial(timing={"T": 50.0, "Ts": 0.001}))
    nbytes = sum(getattr(res, f).nbytes for f in FIELDS)
    # 50 001 samples x 19 float64 columns = 7.6 MB; the DataFrame of to_pandas() doubles it
    assert nbytes < 20e6, nbytes
    assert len(res.t) == 50_001


def test_cli_import_keeps_heavy_modules_out():
    code = (
        "import sys, scararepro.cli; "
        "print(','.join(m for m in ('matplotlib', 'weasyprint', 'dask', 'numba') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_run_command_does_not_import_plotting_or_dask(tmp_path):
    """The whole `scararepro run` path (config, engine, runner, storage) stays light."""
    from conftest import write_experiment

    cfg = write_experiment(tmp_path / "e.yaml", [{"name": "g", "controller": {"kind": "grnn"}}],
                           defaults={"timing": {"T": 0.05}})  # fmt: skip
    code = (
        "import sys\nfrom scararepro.cli import app\n"
        f"try:\n    app(['run', {str(cfg)!r}, '--out', {str(tmp_path / 'runs')!r}])\n"
        "except SystemExit:\n    pass\n"
        "print('HEAVY=' + ','.join(m for m in ('matplotlib', 'weasyprint', 'dask') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY=\n" in out.stdout + "\n", out.stdout + out.stderr
    assert (tmp_path / "runs/exp/g/metrics.json").is_file()


@pytest.mark.parametrize(
    "n, units, window, skip",
    [(3001, "deg", 0.02, 1.0), (3001, "rad", 0.0001, 0.0), (1200, "deg", 0.02, 5.0),
     (1, "deg", 0.02, 1.0), (2, "rad", 0.02, 0.0)],
)  # fmt: skip
def test_compiled_metrics_equal_metrics_compute(n, units, window, skip):
    """The batch's compiled metrics against metrics.compute, key by key."""
    rng = np.random.default_rng(n)
    t = np.arange(n) * 1e-3
    eu = np.cumsum(rng.standard_normal((n, 4)), axis=0) * 1e-2
    want = metrics_mod.compute(
        t, eu[:, :2], eu[:, 2:], units=units, chatter_window=window, chatter_skip=skip
    )
    got = np.zeros(len(engine.METRIC_KEYS))
    scale = 180.0 / np.pi if units == "deg" else 1.0
    engine._metrics(t, eu, n, scale, window, skip, got)
    assert set(want) == set(engine.METRIC_KEYS)
    for i, k in enumerate(engine.METRIC_KEYS):
        assert got[i] == pytest.approx(want[k], rel=IAE_RTOL, abs=0, nan_ok=True), k


def test_batch_falls_back_to_metrics_compute_when_metrics_py_changes(monkeypatch):
    """If the compiled metrics no longer match metrics.compute, the batch uses the latter."""
    cfgs = [cfg_of(name="a"), cfg_of(name="b", plant={"dq_max": 0.6})]
    compiled = engine.simulate_batch(cfgs).metrics
    monkeypatch.setitem(engine._METRICS_MATCH, "ok", False)
    python = engine.simulate_batch(cfgs).metrics
    for m, p in zip(compiled, python, strict=True):
        assert m.keys() == p.keys()
        for k in engine.METRIC_KEYS:
            assert m[k] == pytest.approx(p[k], rel=IAE_RTOL, abs=0, nan_ok=True), k
        assert (m["status"], m["reason"]) == (p["status"], p["reason"])


@pytest.mark.parametrize("n", [1, 2, 3, 10, 101, 1000, 4096])
def test_order_statistics_equal_numpy(n):
    """The compiled P99 and median (quickselect) against numpy, with ties."""
    rng = np.random.default_rng(n)
    for a in (rng.standard_normal(n), np.round(rng.standard_normal(n), 1), np.ones(n)):
        assert engine._p99(a.copy()) == np.percentile(a, 99.0)
        t = np.concatenate([[0.0], np.cumsum(np.abs(a) + 1e-3)])
        assert engine._median_diff(t, len(t)) == np.median(np.diff(t))


@pytest.mark.parametrize("kind", ["sigma", "emod", "deadzone", "projection"])
def test_robust_modifications_change_the_weights(kind):
    """The robust options are not silently ignored: the weights differ from kind none."""
    par = {"sigma": {"sigma": 2.0}, "emod": {"nu": 2.0}, "deadzone": {"d0": 0.05},
           "projection": {"bound": 0.02}}[kind]  # fmt: skip
    plain = engine.simulate(cfg_of())
    robust = engine.simulate(cfg_of(controller={"robust": {"kind": kind, **par}}))
    assert np.abs(robust.w_norms - plain.w_norms).max() > 1e-6
    if kind == "projection":
        assert robust.w_norms.max() <= 0.02 * (1 + 1e-12)
