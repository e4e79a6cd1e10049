"""The compiled n-joint loop (:mod:`scararepro.core.njoint_kernel`) against the reference
loop on described arms (issue 23): its nominal model against Pinocchio's, whole trials of
the Panda and the UR5 with every option it compiles, divergences, and the choice of loop.

Tolerances: the two loops do the same arithmetic in a different order (numba loops against
numpy/BLAS, an LU against LAPACK, MuJoCo's CRB/RNE against Pinocchio's CRBA/RNEA for the
nominal model), so they agree to rounding, amplified by the closed loop over the trial:
measured 2e-13 on ``u`` (|u| up to 70 N m) over 0.3 s; the bound is 1e-9 of each series'
largest value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from scararepro.config import load_experiment  # noqa: E402
from scararepro.core import loop, robot, sim  # noqa: E402
from scararepro.core import njoint_kernel as nk  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "configs" / "examples"
SERIES = ("q", "dq", "e", "r", "u", "delta_hat", "w_norms", "tip", "tip_ref")
#: The bound of :func:`_gap`: both loops' largest relative difference over every series.
TOL = 1e-9


def _trial(file: str, name: str, T: float = 0.2, **sections):
    """A trial of a shipped example, ``T`` long, its sections updated by ``sections``
    (``{"plant": {...}}``: merged into the trial's own)."""
    exp = load_experiment(EXAMPLES / file)
    cfg = next(c for c in exp.trials if c.name == name)
    upd = {"timing": cfg.timing.model_copy(update={"T": T})}
    for sec, val in sections.items():
        cur = getattr(cfg, sec)
        upd[sec] = type(cur).model_validate({**cur.model_dump(), **val})
    return cfg.model_copy(update=upd)


def _gap(a, b) -> float:
    """The largest ``|a - b| / max(|b|, 1)`` over every series (unit: one series), inf if
    the statuses or lengths differ."""
    if (a.status, a.diverged_at, a.reason, len(a.t)) != (b.status, b.diverged_at, b.reason,
                                                        len(b.t)):  # fmt: skip
        return np.inf
    worst = 0.0
    for f in SERIES:
        x, y = getattr(a, f), getattr(b, f)
        worst = max(worst, float(np.abs(x - y).max()) / max(float(np.abs(y).max()), 1.0))
    return worst


@pytest.mark.parametrize(
    ("file", "name"),
    [("panda.yaml", "nonadaptive_smc"), ("panda.yaml", "grnn_smc"), ("panda.yaml", "mlp_smc"),
     ("ur5.yaml", "grnn_smc")],
)  # fmt: skip
def test_the_compiled_loop_is_the_reference_on_the_examples(file, name):
    """The shipped examples' trials (0.3 s, the payload change at 0.15 s) on both loops."""
    cfg = _trial(file, name, T=0.3, plant={"payload": {"mass": 0.5, "change": {
        "time": 0.15, "mass": 1.0}}})  # fmt: skip
    a, b = nk.simulate(cfg), sim.simulate(cfg)
    assert a.status == "ok" and np.abs(b.u).max() > 1.0  # a trial that does something
    assert _gap(a, b) <= TOL


#: Every option the kernel compiles, each on the 7-joint GRNN-SMC (0.1 s).
OPTIONS = {
    "noise+quantisation": {"plant": {"noise": {"q_std": 1e-4, "dq_std": 1e-3},
                                     "quantisation": {"q_step": 1e-4, "dq_step": 1e-3}}},
    "delays": {"plant": {"delay": {"measurement": 1, "command": 1}},
               "controller": {"gains": {"alpha": 2.0, "b1": 10.0, "b2": 2.0, "xi": 0.05,
                                        "b3": 50.0, "b4": 0.5}}},
    "velocity estimate": {"plant": {"velocity": {"estimate": "difference", "cutoff": 100.0}}},
    "faults on measurement": {"faults": {"rate": 0.05, "hold_samples": 3,
                                         "target": "measurement", "seed": 1}},
    "faults on command + estimate": {
        "faults": {"rate": 0.05, "hold_samples": 3, "target": "command", "seed": 1},
        "plant": {"velocity": {"estimate": "difference"}}},
    "u_max": {"plant": {"u_max": 60.0}},
    "actuator lag": {"plant": {"actuator": {"bandwidth": [200.0, 200.0]}}},
    "textbook, previous": {"controller": {"law_form": "textbook", "loop": "previous"}},
    "sigma": {"controller": {"robust": {"kind": "sigma", "sigma": 5.0}}},
    "emod": {"controller": {"robust": {"kind": "emod", "nu": 5.0}}},
    "projection": {"controller": {"robust": {"kind": "projection", "bound": 0.05}}},
    "deadzone": {"controller": {"robust": {"kind": "deadzone", "d0": 0.05}}},
    "diagonal coupling": {"controller": {"grnn": {"centres": "reference",
                                                  "reference_points": [50, 25], "spread": 1.0,
                                                  "input_coupling": "diagonal"}}},
    "tanh, linear adaptation": {"saturation": {"kind": "tanh"},
                                "controller": {"adaptation_signal": "linear"}},
    "gain vectors": {"controller": {"gains": {"alpha": [2, 2, 3, 3, 2, 2, 4], "b1": 50.0,
                                              "b2": [5, 5, 5, 5, 6, 6, 6], "xi": 0.5,
                                              "b3": 50.0, "b4": 0.5}}},
}  # fmt: skip


@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_every_compiled_option_is_the_reference(option):
    cfg = _trial("panda.yaml", "grnn_smc", T=0.1, **OPTIONS[option])
    a, b = nk.simulate(cfg), sim.simulate(cfg)
    assert a.status == "ok"
    assert _gap(a, b) <= TOL


def test_the_robust_laws_act():
    """The oracle must see each option: projection's bound holds the weights (and the
    series then differ from the plain law's), so equal series above are not vacuous."""
    plain = nk.simulate(_trial("panda.yaml", "grnn_smc", T=0.1))
    cfg = _trial("panda.yaml", "grnn_smc", T=0.1, **OPTIONS["projection"])
    held = nk.simulate(cfg)
    assert held.w_norms.max() <= 0.05 + 1e-12 < plain.w_norms.max()
    assert _gap(held, plain) > 1e-6


def test_the_oracle_fails_on_a_different_loop():
    """The comparison flags a loop that differs by a little: the gain b1 1e-6 larger."""
    cfg = _trial("panda.yaml", "grnn_smc", T=0.1)
    g = cfg.controller.gains.model_copy(update={"b1": 50.0 * (1 + 1e-6)})
    other = cfg.model_copy(update={"controller": cfg.controller.model_copy(update={"gains": g})})
    assert _gap(nk.simulate(other), sim.simulate(cfg)) > TOL


def test_a_divergence_stops_both_loops_at_the_same_sample():
    """``e_max`` below the initial error's growth: the same status, time, reason, length."""
    cfg = _trial("panda.yaml", "grnn_smc", T=0.2, plant={"e_max": 0.0501})
    a, b = nk.simulate(cfg), sim.simulate(cfg)
    assert b.status == "diverged" and "e_max" in (b.reason or "")
    assert _gap(a, b) <= TOL


@pytest.mark.parametrize("name", ["panda", "ur5", "sr800"])
def test_the_kernels_nominal_model_is_pinocchios(name):
    """:class:`NominalStage` (MuJoCo's CRB/RNE on an unperturbed copy, plus ``D dq + f
    sign dq``) against :class:`PinocchioNominal` at 40 random states; unit: one state,
    relative to the largest entry; bound 1e-12."""
    from test_robot import _desc

    d = _desc(name)
    pin = robot.PinocchioNominal(d)

    class Setup:
        desc, nominal = d, pin

    stage = nk.NominalStage(Setup, 1e-3)
    rng = np.random.default_rng(2)
    for _ in range(40):
        q, dq = rng.uniform(-2.0, 2.0, d.n), rng.uniform(-3.0, 3.0, d.n)
        m, nb = stage(q, dq)
        m_pin, nb_pin = pin.mass_matrix(q), pin.bias(q, dq)
        assert np.abs(m - m_pin).max() <= 1e-12 * np.abs(m_pin).max()
        assert np.abs(nb - nb_pin).max() <= 1e-12 * max(np.abs(nb_pin).max(), 1.0)


def test_the_nominal_cross_check_can_fail():
    """The same comparison on a nominal copy 1 % heavier: far outside 1e-12."""
    from test_robot import _desc

    d = _desc("panda")
    pin = robot.PinocchioNominal(d)

    class Setup:
        desc, nominal = d, pin

    stage = nk.NominalStage(Setup, 1e-3)
    stage.model.body_mass[:] *= 1.01
    q = np.full(d.n, 0.3)
    m, _ = stage(q, np.zeros(d.n))
    assert np.abs(m - pin.mass_matrix(q)).max() > 1e-6


def test_loop_run_chooses_the_compiled_loop_and_says_why_not():
    cfg = _trial("panda.yaml", "grnn_smc", T=0.05)
    res, used = loop.run(cfg)
    assert used == "numba" and "engine_fallback" not in res.extra
    res, used = loop.run(cfg, engine="reference")
    assert used == "reference"
    assert loop.compile_seconds(cfg, "auto") >= 0.0


def test_an_uncompiled_kind_falls_back_or_is_refused(monkeypatch):
    from scararepro.core.engine import EngineUnsupported

    monkeypatch.delitem(nk.KINDS, "grnn")
    cfg = _trial("panda.yaml", "grnn_smc", T=0.05)
    res, used = loop.run(cfg)
    assert used == "reference"
    assert res.extra["engine_fallback"] == "controller.kind 'grnn' is not compiled for n joints"
    with pytest.raises(EngineUnsupported, match="not compiled"):
        loop.run(cfg, engine="numba")


@pytest.mark.parametrize("kind", ["smc", "grnn", "mlp"])
def test_the_compiled_loop_on_the_sr800_urdf_is_the_analytic_trial(kind):
    """The strongest oracle, on the compiled loop: the SR-800 as a URDF (MuJoCo plant, the
    kernel's MuJoCo nominal model; the GRNN on its grid of 2.4) against the analytic model's
    reference trial (test_robot's exact settings, 1 s, payload change): IAE and series to
    1e-9 of their largest values."""
    from test_robot import _pair

    from scararepro.core import metrics

    a, g = _pair(kind)
    ra, rg = sim.simulate(a), nk.simulate(g)
    ia, ig = metrics.iae(ra.t, ra.e), metrics.iae(rg.t, rg.e)
    assert abs(ia - ig) <= 1e-9 * ia
    for f in ("q", "dq", "e", "u", "delta_hat", "w_norms"):
        x, y = getattr(ra, f), getattr(rg, f)
        assert np.abs(x - y).max() <= 1e-9 * max(np.abs(x).max(), 1.0), f


def test_a_plugin_effect_runs_on_the_reference_loop_per_joint(monkeypatch):
    """An added hardware effect (``plant.effects``, Python code) is not compiled: ``auto``
    runs the reference loop, which says why and applies it to every joint (here the drive
    applies half the command: the trial differs from the plain one)."""
    import scararepro.core.hardware as hw
    from scararepro.config import EffectConfig

    class Half:
        def measure(self, q, dq, t):
            return q, dq

        def command(self, u, t):
            return 0.5 * np.asarray(u)

    monkeypatch.setitem(
        hw.EFFECTS, "_half", hw.HardwareEffect("_half", lambda o, ts, n: Half(), {})
    )
    plain = _trial("panda.yaml", "nonadaptive_smc", T=0.05)
    cfg = plain.model_copy(update={"plant": plain.plant.model_copy(
        update={"effects": (EffectConfig(kind="_half"),)})})  # fmt: skip
    res, used = loop.run(cfg)
    assert used == "reference"
    assert res.extra["engine_fallback"] == "hardware effect '_half' (plant.effects) is not compiled"
    ref, _ = loop.run(plain)
    assert np.abs(res.q[-1] - ref.q[-1]).max() > 1e-4
