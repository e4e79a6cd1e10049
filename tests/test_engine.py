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

import importlib.util
import subprocess
import sys

import numpy as np
import pytest
from conftest import make_trial

from scararepro.core import engine, loop
from scararepro.core import metrics as metrics_mod
from scararepro.core.controllers import CONTROLLERS
from scararepro.core.saturation import SATURATIONS
from scararepro.core.sim import simulate as ref_simulate

#: The registry entries the kernel compiles (an observer with an ``engine_code``, a
#: saturation with a scalar form): a plugin's other entries run on the reference loop only
#: (``engine.check_supported`` declines them; tests/test_plugins.py).
COMPILED_KINDS = sorted(k for k, e in CONTROLLERS.items() if e.engine_code is not None)
COMPILED_SATURATIONS = sorted(n for n, e in SATURATIONS.items() if e.scalar is not None)
#: The compiled observers that adapt weights (a settings section of their own).
ADAPTIVE_KINDS = [k for k in COMPILED_KINDS if CONTROLLERS[k].section is not None]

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
@pytest.mark.parametrize("sat", COMPILED_SATURATIONS)
@pytest.mark.parametrize("kind", COMPILED_KINDS)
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
    # hardware realism (issue 14, docs/model.md 2.3)
    "delay_command": {"plant": {"delay": {"command": 3}}},
    "delay_measurement": {"plant": {"delay": {"measurement": 2}, "noise": {"q_std": 1e-4}},
                          "timing": {"seed": 3}},
    "delay_both_faults": {"plant": {"delay": {"command": 1, "measurement": 4},
                                    "noise": {"q_std": 1e-4, "dq_std": 1e-3}},
                          "faults": {"rate": 0.05, "hold_samples": 5}},
    "velocity_difference": {"plant": {"velocity": {"estimate": "difference"},
                                      "quantisation": {"q_step": 1e-4}}},
    "velocity_filtered": {"plant": {"velocity": {"estimate": "difference", "cutoff": 80.0},
                                    "noise": {"q_std": 1e-5}},
                          "faults": {"rate": 0.05, "hold_samples": 3}},
    "actuator_lag": {"plant": {"actuator": {"bandwidth": [20.0, 35.0]}}},
    "actuator_rate": {"plant": {"actuator": {"rate_limit": 400.0}}},
    "actuator_lag_and_rate": {
        "plant": {"actuator": {"bandwidth": 30.0, "rate_limit": [300.0, 900.0]}},
        "timing": {"substeps": 2}},
    "actuator_one_joint": {"plant": {"actuator": {"bandwidth": [15.0, 300.0]}}},
    # damped enough that the MLP's loop stays well-conditioned (at damping [2, 1] it takes
    # the loop fallback on ~1/3 of the samples and rounding decides which); a motor-side
    # encoder with J_m = (0.05, 0.01) makes these gains diverge in ~15 samples
    "elastic_link": {"plant": {"elasticity": {"stiffness": [3000.0, 1500.0],
                                              "damping": [5.0, 2.0], "measure": "link",
                                              "motor_inertia": [0.05, 0.01]}},
                     "timing": {"substeps": 2}},
    "elastic_motor": {"plant": {"elasticity": {"stiffness": [3000.0, 1500.0],
                                               "damping": [5.0, 2.0], "motor_inertia": [0.5, 0.1],
                                               "measure": "motor"}},
                      "timing": {"substeps": 2}},
    "elastic_lagged_drive": {"plant": {"elasticity": {"stiffness": [3000.0, 1500.0],
                                                      "damping": [5.0, 2.0], "measure": "link",
                                                      "motor_inertia": [0.05, 0.01]},
                                       "actuator": {"bandwidth": 40.0, "rate_limit": 500.0}},
                             "timing": {"substeps": 2}},
}  # fmt: skip


@pytest.mark.parametrize("kind", ADAPTIVE_KINDS)
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_every_option_matches_reference(option, kind):
    from conftest import deep_update

    assert_equivalent(cfg_of(**deep_update({"controller": {"kind": kind}}, OPTIONS[option])))


#: Every hardware option the kernel implements at once, with noise and quantisation.
HARDWARE_ALL = {
    "plant": {
        "delay": {"command": 2, "measurement": 1},
        "velocity": {"estimate": "difference", "cutoff": 100.0},
        "actuator": {"bandwidth": [40.0, 60.0], "rate_limit": 600.0},
        # link side: with J_m = (0.5, 0.1) and the motor read (elastic_motor alone is fine)
        # the MLP's loop turns ill-conditioned here and a 1e-16 change of the initial error
        # moves u by ~700 in the reference itself
        "elasticity": {"stiffness": [3000.0, 1500.0], "damping": [5.0, 2.0],
                       "motor_inertia": [0.05, 0.01], "measure": "link"},
        "noise": {"q_std": 1e-5},
        "quantisation": {"q_step": 1e-5},
    },
    "timing": {"substeps": 2, "seed": 11},
}  # fmt: skip


@pytest.mark.parametrize("target", ["measurement", "command"])
@pytest.mark.parametrize("kind", COMPILED_KINDS)
def test_all_hardware_options_with_faults_match_reference(kind, target):
    from conftest import deep_update

    faults = {"faults": {"rate": 0.05, "hold_samples": 4, "target": target}}
    over = deep_update(deep_update(HARDWARE_ALL, faults), {"controller": {"kind": kind}})
    ref, _ = assert_equivalent(cfg_of(**over))
    assert ref.status == "ok"


#: Stick-slip dry friction (hardware.stick_substep): a faster, smaller trajectory than BASE's
#: so that the joints reverse inside T_SHORT, stick (v = 0 exactly) and break away again.
STICK = {
    "plant": {"friction": {"stick": {"static_scale": 1.5, "stribeck_velocity": 0.02}}},
    "trajectory": {"amplitude": [0.2, 0.15], "omega": [6.0, 9.0]},
}
STICK_OPTIONS = {
    "coulomb_level": {"plant": {"friction": {"stick": {"static_scale": 1.0}}}},
    "static_level": {},
    "two_substeps": {"timing": {"substeps": 2}},
    # the true plant's ArmParams switch at 0.5 s (the paper's at 25 s); the stick state
    # carries over
    "payload_change": {"plant": {"payload": {"change": {"time": 0.5, "mass": 1.0}}}},
    # from rest on a smooth start: both joints stuck at k = 0 (initial_stick_state)
    "from_rest": {"trajectory": {"smooth_start": {"duration": 0.3}, "initial_error": [0.0, 0.0],
                                 "initial_velocity_error": [0.0, 0.0]}},
    # joint 1 nearly still: it sticks alone, with joint 2, and slips while joint 2 sticks
    "joint1_nearly_still": {"trajectory": {"amplitude": [0.005, 0.15],
                                           "initial_error": [0.0, 0.0],
                                           "initial_velocity_error": [0.0, 0.0]}},
    # b4 / 10: at the default the MLP's B weights wind up while joint 2 is stuck (u does not
    # move it) until its loop takes the fallback on ~1/3 of the samples and rounding decides
    # which, in the reference itself
    "drive_and_delays": {"plant": {"actuator": {"bandwidth": [30.0, 45.0], "rate_limit": 500.0},
                                   "delay": {"command": 2, "measurement": 1}},
                         "controller": {"gains": {"b4": 0.05}},
                         "timing": {"substeps": 2}},
    "noise_faults_measurement": {"plant": {"noise": {"q_std": 1e-4, "dq_std": 1e-3}},
                                 "faults": {"rate": 0.05, "hold_samples": 4,
                                            "target": "measurement"},
                                 "timing": {"seed": 5}},
    "noise_faults_command": {"plant": {"noise": {"q_std": 1e-5},
                                       "velocity": {"estimate": "difference", "cutoff": 100.0},
                                       "quantisation": {"q_step": 1e-5}},
                             "faults": {"rate": 0.05, "hold_samples": 4, "target": "command"},
                             "timing": {"seed": 6}},
}  # fmt: skip


@pytest.mark.parametrize("kind", COMPILED_KINDS)
@pytest.mark.parametrize("option", sorted(STICK_OPTIONS))
def test_stick_friction_matches_reference(option, kind):
    """The compiled stick-slip plant against hardware.stick_substep, events and all.

    Not bit-exact, for the reasons of the module docstring plus one: with both joints
    slipping the reference solves ``M ddq = rhs`` with ``np.linalg.solve`` (OpenBLAS's
    dgesv, whose triangular solves use FMA) and the kernel with ``_solve2`` (the same LU,
    without FMA): an ulp of the larger term per call. The events (sign change, secant
    fraction, ``|hold| > f_s``) are continuous in the state except at their thresholds,
    and a stuck joint's velocity is reset to exactly 0, so those ulps do not grow either:
    the measured differences are ~1e-14 (series) and ~1e-16 (relative IAE), the contract's
    tolerances hold with their margin.
    """
    from conftest import deep_update

    over = deep_update(deep_update(STICK, STICK_OPTIONS[option]), {"controller": {"kind": kind}})
    cfg = cfg_of(**over)
    assert loop.run(cfg, engine="auto")[1] == "numba"
    ref, fast = assert_equivalent(cfg)
    assert ref.status == "ok"
    # the scenario exercises the events: some joint is at rest (v = 0 exactly) at a sample
    # after moving, in both loops alike
    stuck = ref.dq == 0.0
    assert stuck[1:].any(), "no joint ever stuck: the scenario tests no event"
    np.testing.assert_array_equal(fast.dq == 0.0, stuck)
    if option == "from_rest":
        assert stuck[0].all()
    if option == "joint1_nearly_still":  # every branch of hardware._accel_and_hold
        assert stuck.all(axis=1).any() and (stuck[:, 0] & ~stuck[:, 1]).any()
        assert (~stuck[:, 0] & stuck[:, 1]).any() and (~stuck).all(axis=1).any()


def test_stick_substep_matches_hardware_step_by_step():
    """engine._stick_substep against hardware.stick_substep on random states: stuck and
    slipping joints, friction against the motion, with and without the drive, events."""
    from dataclasses import replace

    from scararepro.core import hardware as hw
    from scararepro.core.model import nominal_params

    rng = np.random.default_rng(14)
    p = replace(nominal_params("consistent"), coulomb_width=0.01)
    row = np.array([float(getattr(p, f)) for f in engine.ARM_FIELDS])
    smooth = row.copy()
    smooth[8:10] = 0.0
    stick = make_trial(plant={"friction": {"stick": {"static_scale": 1.5}}}).plant.friction.stick
    sp = hw.stick_params(p, stick)
    spa = np.array([*sp.fc, *sp.fs, sp.vs])
    events = 0
    for n in range(400):
        q = rng.uniform(-2.0, 2.0, 2)
        dq = rng.choice([0.0, 1e-3, -1e-3, 0.05, -0.05, 0.5, -0.5], 2)
        u = rng.uniform(-4.0, 4.0, 2)
        drive = hw.make_drive(make_trial(plant={"actuator": {"bandwidth": 40.0}}).plant.actuator)
        drive.tau = rng.uniform(-4.0, 4.0, 2)
        if n % 2:
            drive = hw.make_drive(make_trial().plant.actuator)
        st = hw.initial_stick_state(dq)
        st.direction = [d if d != 0.0 else float(rng.choice([-1.0, 1.0])) for d in st.direction]
        stuck = np.array(st.stuck)
        sdir = np.array(st.direction)
        dv = np.array([*drive.tau, *u, *drive.wc, *drive.rate])
        h = rng.choice([1e-3, 5e-3])
        qr, vr = hw.stick_substep(q, dq, drive, u, 0.0, h, p, sp, st)
        out = engine._stick_substep(
            q[0], q[1], dq[0], dq[1], 0.0, h, smooth, spa, stuck, sdir, dv, not drive.ideal
        )
        np.testing.assert_allclose(out, [*qr, *vr], rtol=0.0, atol=1e-13)
        assert list(stuck) == st.stuck and list(sdir) == st.direction
        events += int((np.asarray(vr) == 0.0).any())
    assert events > 50


def test_stick_friction_changes_the_closed_loop():
    """The kernel does not ignore the option: stick-slip differs from the tanh law."""
    from conftest import deep_update

    smooth = engine.simulate(cfg_of(**deep_update(STICK, {"plant": {"friction": {"stick": None}}})))
    stick = engine.simulate(cfg_of(**STICK))
    assert np.abs(stick.q - smooth.q).max() > 1e-4
    assert (stick.dq == 0.0).any() and not (smooth.dq == 0.0).any()


def test_elastic_step_limit_refused_as_by_reference():
    """Too coarse an RK4 step for the joint mode: both loops raise the same ValueError."""
    cfg = cfg_of(plant={"elasticity": {"stiffness": 1e5}})
    with pytest.raises(ValueError, match="timing.substeps") as ref_err:
        ref_simulate(cfg)
    with pytest.raises(ValueError, match="timing.substeps") as fast_err:
        engine.simulate(cfg)
    assert str(fast_err.value) == str(ref_err.value)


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
    import scararepro.core.controllers as ctl

    monkeypatch.setattr(ctl, "LOOP_DET_MIN", 1.0 + 1e-9)
    ref, fast = assert_equivalent(cfg_of(controller={"kind": "grnn"}))
    assert ref.loop_fallbacks > 0


# ------------------------------------------------------------------ divergence
UNBOUNDED = {"dq_max": 1e300, "e_max": 1e300, "w_max": 1e300}


@pytest.mark.parametrize(
    "over, reason",
    [
        ({"plant": {"dq_max": 0.6}}, "|dq| = "),
        # the range bounds lifted (docs 2.6), so that the state runs on to inf / nan
        ({"controller": {"gains": {"b1": 1e10}}, "plant": UNBOUNDED}, "non-finite state"),
        # smc: with an observer, the 2x2 loop solve on 1e130-sized weights is a cancellation
        # whose sign (fallback or not) is decided by rounding in both implementations
        (
            {"controller": {"kind": "smc", "gains": {"b1": 1e40}}, "plant": UNBOUNDED},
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
    res, used = loop.run(cfg, engine="auto")
    assert used == "reference" and res.status == "ok"


def test_unknown_config_key_off_default_is_unsupported(monkeypatch):
    """A schema key the kernel does not know runs only at its default value."""
    monkeypatch.setattr(engine, "KNOWN_KEYS", engine.KNOWN_KEYS - {"faults.rate"})
    engine.check_supported(cfg_of())  # at its default: fine
    with pytest.raises(engine.EngineUnsupported, match="faults.rate"):
        engine.check_supported(cfg_of(faults={"rate": 0.1}))


def test_auto_falls_back_for_an_observer_the_kernel_does_not_compile(monkeypatch):
    """Issue 10 defect: ``available`` said yes, then ``prepare`` raised EngineUnsupported."""
    import scararepro.core.controllers as ctl

    class Shifted(ctl.NoObserver):  # an observer class the kernel has no branch for
        def terms(self, qbar):
            return np.full(2, 0.01), np.zeros((2, 2))

    entry = ctl.ControllerKind("grnn", lambda cfg, lo, hi: Shifted(), "grnn", None)
    monkeypatch.setitem(ctl.CONTROLLERS, "grnn", entry)
    cfg = cfg_of(controller={"kind": "grnn"})
    assert not engine.available(cfg)
    with pytest.raises(engine.EngineUnsupported, match="'grnn' has no compiled observer"):
        engine.prepare(cfg)
    res, used = loop.run(cfg, engine="auto")
    assert used == "reference" and res.status == "ok"
    assert "no compiled observer" in res.extra["engine_fallback"]
    assert np.all(res.delta_hat == 0.01)
    with pytest.raises(engine.EngineUnsupported, match="no compiled observer"):
        loop.run(cfg, engine="numba")


def test_auto_fallback_for_an_uncompiled_observer_through_the_cli(cli, tmp_path, monkeypatch):
    """``scararepro run`` (engine auto) runs such a trial on the reference, not aborts."""
    import json

    from conftest import write_experiment

    import scararepro.core.controllers as ctl

    class Custom(ctl.NoObserver):
        pass

    entry = ctl.ControllerKind("grnn", lambda cfg, lo, hi: Custom(), "grnn", None)
    monkeypatch.setitem(ctl.CONTROLLERS, "grnn", entry)
    path = write_experiment(tmp_path / "e.yaml", [{"name": "g", "controller": {"kind": "grnn"}}],
                            defaults={"timing": {"T": 0.05}})  # fmt: skip
    result = cli("run", path, "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.stderr
    m = json.loads((tmp_path / "runs/exp/g/metrics.json").read_text())
    assert m["engine"] == "reference" and m["status"] == "ok"


def test_known_keys_cover_the_schema():
    """Every key of the schema is implemented by the kernel or refused off its default:
    exactly the keys of ``REFERENCE_ONLY``. A key added to the schema shows up here, to be
    decided on."""
    unknown = {".".join(p) for p in engine._unknown_paths(engine.known_keys())}
    covered = {
        k for k in unknown if any(k == r or k.startswith(r + ".") for r in engine.REFERENCE_ONLY)
    }
    assert unknown == covered
    assert {
        r
        for r in engine.REFERENCE_ONLY
        if not any(k == r or k.startswith(r + ".") for k in unknown)
    } == set()
    assert engine.known_keys() >= {"controller.grnn", "controller.mlp"}


def test_numba_engine_refuses_an_uncompilable_saturation_in_one_line(monkeypatch):
    from scararepro.core import saturation

    def plain(x):  # a Python function numba cannot call from compiled code
        return x

    entry = saturation.Saturation("np_only", np.tanh, lambda x: plain(x), "", 99)
    monkeypatch.setitem(SATURATIONS, "np_only", entry)
    cfg = cfg_of(saturation={"kind": "np_only"})
    with pytest.raises(engine.EngineUnsupported) as info:
        loop.run(cfg, engine="numba")
    assert "np_only" in str(info.value) and "\n" not in str(info.value)
    assert loop.run(cfg, engine="auto")[1] == "reference"


def test_run_rejects_unknown_engine():
    with pytest.raises(ValueError, match="engine"):
        loop.run(cfg_of(), engine="fortran")


# ------------------------------------------------------------------ memory, imports
def test_full_50s_trial_fits_in_tens_of_megabytes():
    res = engine.simulate(make_trial(timing={"T": 50.0, "Ts": 0.001}))
    nbytes = sum(getattr(res, f).nbytes for f in FIELDS)
    # 50 001 samples x 19 float64 columns = 7.6 MB; the DataFrame of to_pandas() doubles it
    assert nbytes < 20e6, nbytes
    assert len(res.t) == 50_001


def test_cli_import_keeps_heavy_modules_out():
    code = (
        "import sys, scararepro.cli.app; "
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
        "import sys\nfrom scararepro.cli.app import app\n"
        f"try:\n    app(['run', {str(cfg)!r}, '--out', {str(tmp_path / 'runs')!r}])\n"
        "except SystemExit:\n    pass\n"
        "print('HEAVY=' + ','.join(m for m in ('matplotlib', 'weasyprint', 'dask') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY=\n" in out.stdout + "\n", out.stdout + out.stderr
    assert (tmp_path / "runs/exp/g/metrics.json").is_file()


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


# ------------------------------------------------------------------ the MuJoCo plant
HAVE_MUJOCO = importlib.util.find_spec("mujoco") is not None
needs_mujoco = pytest.mark.skipif(not HAVE_MUJOCO, reason="mujoco not installed")

#: plant.engine mujoco (docs/mujoco.md): 2 s, the sign-law Coulomb term as frictionloss.
MUJOCO = {
    "timing": {"T": 2.0},
    "plant": {"engine": "mujoco", "friction": {"coulomb_width": 0.0}},
}
MUJOCO_OPTIONS = {
    "frictionloss": {},
    "no_dry_friction": {"plant": {"friction": {"coulomb_scale": 0.0}}},  # no constraint solver
    # MujocoArm.set_params in the reference, a second model in the kernel
    "payload_change": {"plant": {"payload": {"change": {"time": 0.5, "mass": 1.0}}}},
    "actuator_filter": {"plant": {"actuator": {"bandwidth": 100.0}}, "timing": {"substeps": 2}},
    "u_max": {"plant": {"u_max": 9.0}},
    # friction.stick at the Coulomb level is MuJoCo's frictionloss in both loops
    "stick_as_frictionloss": {"plant": {"friction": {"stick": {"static_scale": 1.0}}}},
    "delay_noise_faults": {"plant": {"delay": {"command": 1, "measurement": 2},
                                     "noise": {"q_std": 1e-4, "dq_std": 1e-3}},
                           "faults": {"rate": 0.05, "hold_samples": 4}, "timing": {"seed": 9}},
    "velocity_faults_command": {"plant": {"velocity": {"estimate": "difference",
                                                       "cutoff": 100.0},
                                          "quantisation": {"q_step": 1e-5}},
                                "faults": {"rate": 0.05, "hold_samples": 4,
                                           "target": "command"}},
    "everything": {"plant": {"payload": {"change": {"time": 0.5, "mass": 1.0}},
                             "actuator": {"bandwidth": [80.0, 120.0]},
                             "delay": {"command": 2, "measurement": 1},
                             "noise": {"q_std": 1e-5}},
                   "faults": {"rate": 0.05, "hold_samples": 3}, "timing": {"substeps": 2}},
}  # fmt: skip


def mujoco_cfg(kind: str, option: str):
    from conftest import deep_update

    over = deep_update(deep_update(MUJOCO, MUJOCO_OPTIONS[option]), {"controller": {"kind": kind}})
    return cfg_of(**over)


@needs_mujoco
@pytest.mark.parametrize("kind", COMPILED_KINDS)
@pytest.mark.parametrize("option", sorted(MUJOCO_OPTIONS))
def test_mujoco_plant_matches_reference(option, kind):
    """The kernel's MuJoCo branch against sim._TruePlant's (MujocoArm): the same mj_step on
    the same inputs. The series differ only by the controller's ulps (numpy's matmul
    against the kernel's loops, as on the analytic plant: ~1e-14 here); the plant itself is
    bit-identical (next test)."""
    cfg = mujoco_cfg(kind, option)
    assert engine.unsupported_reason(cfg) is None
    ref, fast = assert_equivalent(cfg)
    assert ref.status == "ok"
    assert fast.extra["engine"] == "numba"


@needs_mujoco
@pytest.mark.parametrize("option", ["frictionloss", "payload_change", "actuator_filter"])
def test_mujoco_plant_is_bit_identical_to_mujoco_arm(option):
    """The kernel's states are exactly what ``MujocoArm.step`` (and ``set_params`` at the
    payload change) gives for the kernel's own commands: no ulp lost in the branch."""
    from dataclasses import replace

    from scararepro.core.mujoco_plant import MujocoArm
    from scararepro.core.scenario import plant_params

    cfg = mujoco_cfg("grnn", option)
    fast = engine.simulate(cfg)
    pc, sub = cfg.plant, cfg.timing.substeps
    bw = pc.actuator.bandwidth
    tc = None if bw is None else (1 / (2 * np.pi * bw[0]), 1 / (2 * np.pi * bw[1]))
    arm = MujocoArm(
        replace(plant_params(cfg, pc.payload.mass), coulomb_width=0.0),
        pc.link_lengths, cfg.timing.Ts / sub, actuator_tc=tc,
    )  # fmt: skip
    arm.reset(fast.q[0], fast.dq[0])
    change = pc.payload.change
    q, dq = [fast.q[0]], [fast.dq[0]]
    changed = False
    for k in range(len(fast.t) - 1):
        if change is not None and not changed and fast.t[k] >= change.time:
            arm.set_params(replace(plant_params(cfg, change.mass), coulomb_width=0.0))
            changed = True
        qk, dqk = arm.step(fast.u[k], sub)
        q.append(qk)
        dq.append(dqk)
    np.testing.assert_array_equal(np.array(q), fast.q)
    np.testing.assert_array_equal(np.array(dq), fast.dq)


@needs_mujoco
def test_mujoco_model_for_equals_set_params():
    """The kernel's model after the payload change (``MujocoArm.model_for``) is, array by
    array, the model that ``set_params`` edits mid-run, with the same sizes as the data."""
    from dataclasses import replace

    from scararepro.core.model import nominal_params, with_payload
    from scararepro.core.mujoco_plant import MujocoArm

    base = replace(nominal_params("consistent"), coulomb_width=0.0)  # frictionloss on
    links = (0.445, 0.355)
    p0, p1 = with_payload(base, 0.5, links), with_payload(base, 1.0, links)
    a = MujocoArm(p0, links, 1e-3)
    a.reset([0.3, -0.2], [0.5, 1.0])
    a.step([1.0, -0.5], 7)
    a.set_params(p1)
    b = MujocoArm(p0, links, 1e-3)
    after = b.model_for(p1)
    assert b.params is p0 and after is not b.model
    names = [n for n in dir(a.model) if not n.startswith("_")]
    compared = 0
    for n in names:
        x = getattr(a.model, n)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(getattr(after, n), x, err_msg=n)
            compared += 1
        elif isinstance(x, int | float):
            assert getattr(after, n) == x, n
    assert compared > 50
    assert after.stat.meaninertia == a.model.stat.meaninertia
    assert not np.array_equal(after.body_mass, b.model.body_mass)  # b's own model unchanged


@needs_mujoco
def test_mujoco_plant_runs_compiled_from_the_disk_cache_in_fresh_processes():
    """``kernel.run_trial`` stays cached with the MuJoCo branch: mj_step's address is an
    argument read at each call, not a constant of the compiled code. Two fresh processes run
    a MuJoCo and an analytic trial; the second loads the kernel from the cache (no miss, one
    signature) and both give the same bits."""
    code = (
        "import sys; sys.path.insert(0, 'tests')\n"
        "from conftest import make_trial\n"
        "from scararepro.core import engine\n"
        "out = []\n"
        "for e in ('mujoco', 'analytic'):\n"
        "    cfg = make_trial(timing={'T': 0.2}, plant={'engine': e, 'coriolis': 'consistent',"
        " 'friction': {'coulomb_width': 0.0}}, controller={'kind': 'grnn'})\n"
        "    r = engine.simulate(cfg)\n"
        "    out.append(float(r.q[-1, 0]).hex())\n"
        "st = engine.run_trial.stats\n"
        "print(sum(st.cache_misses.values()), sum(st.cache_hits.values()),"
        " len(engine.run_trial.signatures), *out)\n"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    first, second = (r.stdout.split() for r in runs)
    assert second[:3] == ["0", "1", "1"], (runs[1].stdout, runs[1].stderr)
    assert first[3:] == second[3:]
    assert second[3] != second[4]  # the two plants are not silently the same code path


def test_mujoco_config_unsupported_without_mujoco(monkeypatch):
    """Without the package the engine refuses in one line (``auto`` would fall back; the
    reference refuses too, in scenario.plant_problem)."""
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    cfg = cfg_of(timing={"T": 0.05}, plant={"engine": "mujoco"})
    why = engine.unsupported_reason(cfg)
    assert why is not None and "mujoco" in why and "\n" not in why
    assert engine.unsupported_reason(cfg_of(timing={"T": 0.05})) is None


def test_analytic_engine_runs_without_mujoco():
    """The kernel's non-MuJoCo path neither imports nor needs mujoco."""
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "from scararepro.config import TrialConfig\n"
        "from scararepro.core import engine\n"
        "r = engine.simulate(TrialConfig(name='x', timing={'T': 0.05}))\n"
        "print(r.status, sys.modules['mujoco'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["ok", "None"], out.stderr


# ------------------------------------------------------------------ the kernel's shape
def test_supported_keys_are_derived_from_the_kernel_groups():
    """``engine.KNOWN_KEYS`` is the union of the keys the groups of kernel_groups read: every
    parameter group of a ``Trial`` declares its keys, and a key whose group stops reading it
    becomes one the kernel refuses off its default."""
    from typing import get_type_hints

    from scararepro.core import kernel_groups as kg

    assert engine.KNOWN_KEYS == kg.known_keys()
    groups = set(get_type_hints(kg.Trial).values()) - {kg.Network}  # read via the registry
    assert groups == set(kg.GROUP_KEYS), groups ^ set(kg.GROUP_KEYS)
    without_faults = kg.known_keys() - set(kg.GROUP_KEYS[kg.Faults])
    unknown = {".".join(p) for p in engine._unknown_paths(without_faults)}
    assert {"faults.rate", "faults.target"} <= unknown


def test_no_kernel_function_is_over_80_lines():
    """Issue 23: the compiled loop in named stages, none over ~80 lines."""
    import ast
    import inspect

    from scararepro.core import kernel

    tree = ast.parse(inspect.getsource(kernel))
    lengths = {
        f.name: f.end_lineno - f.lineno + 1 for f in tree.body if isinstance(f, ast.FunctionDef)
    }
    assert "run_trial" in lengths and len(lengths) > 20
    assert max(lengths.values()) <= 80, sorted(lengths.items(), key=lambda kv: -kv[1])[:3]
    assert not hasattr(engine, "_run")


def test_kernel_arm_row_has_exactly_the_arm_parameters():
    """kernel_groups.ArmRow repeats model.ArmParams' fields for numba (a NamedTuple of
    floats): the two must name the same fields in the same order, or a parameter added to
    the model would be silently missing from the compiled plant (engine.py builds the row
    by name from ``ARM_FIELDS``)."""
    from dataclasses import fields

    from scararepro.core.kernel_groups import ArmRow
    from scararepro.core.model import ArmParams

    assert ArmRow._fields == tuple(f.name for f in fields(ArmParams))
