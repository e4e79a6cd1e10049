"""Hardware effects on a described arm (issue 23): each one either runs per joint on both
loops (the equivalence is tests/test_robot_kernel.py) and does what it says, or is refused
before anything runs in one line naming the key, exit 2, nothing written."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from test_robot import SR800_URDF, _bad, _refused  # noqa: E402
from test_robot_kernel import _trial  # noqa: E402

from scararepro.core import njoint_kernel as nk  # noqa: E402

#: The effects that make no sense on (or are not built for) a MuJoCo arm: the key given,
#: the words the line must hold.
REFUSED = {
    "elasticity": ({"plant": {"elasticity": {"stiffness": [100.0, 100.0]},
                              "friction": {"coulomb_width": 0.0}}},
                   ("plant.elasticity", "not built")),
    "stick-slip": ({"plant": {"friction": {"coulomb_width": 0.0, "stick": {}}}},
                   ("plant.friction.stick", "robot.plant.frictionloss")),
    "rate limit": ({"plant": {"actuator": {"rate_limit": [100.0, 100.0]},
                              "friction": {"coulomb_width": 0.0}}},
                   ("plant.actuator.rate_limit",)),
    "two bandwidths": ({"plant": {"actuator": {"bandwidth": [10.0, 20.0]},
                                  "friction": {"coulomb_width": 0.0}}},
                       ("plant.actuator.bandwidth", "one value")),
    "SR-800 dynamics": ({"plant": {"dynamics": {"a": 3.0},
                                   "friction": {"coulomb_width": 0.0}}},
                        ("plant.dynamics",)),
    "SR-800 nominal": ({"controller": {"nominal": {"a": 3.0}}}, ("controller.nominal",)),
}  # fmt: skip


@pytest.mark.parametrize("what", sorted(REFUSED))
def test_what_makes_no_sense_on_a_robot_is_one_line_exit_2(cli, tmp_path, what):
    extra, needles = REFUSED[what]
    cfg = _bad(tmp_path, {"urdf": str(SR800_URDF)}, extra)
    _refused(cli, tmp_path, cfg, *needles)


def test_the_same_trial_without_the_refused_key_runs(cli, tmp_path):
    """The control of the refusals above: the same file and trial, no extra key, runs."""
    cfg = _bad(tmp_path, {"urdf": str(SR800_URDF)})
    res = cli("run", cfg, "--out", tmp_path / "runs", "--quiet")
    assert res.exit_code == 0, res.stderr


def test_measurement_effects_act_per_joint():
    """Noise reaches every joint's error (the 7 error series differ from the clean run's,
    each by about q_std); quantisation puts the measured angle on its grid; a measurement
    delay of d samples shows the controller the state of d samples before."""
    clean = nk.simulate(_trial("panda.yaml", "nonadaptive_smc", T=0.05))
    noisy = nk.simulate(_trial("panda.yaml", "nonadaptive_smc", T=0.05,
                               plant={"noise": {"q_std": 1e-3, "dq_std": 0.0}}))  # fmt: skip
    d = noisy.e - clean.e
    assert np.all(d.std(axis=0) > 2e-4) and np.all(d.std(axis=0) < 5e-3)
    step = 1e-3
    grid = {"quantisation": {"q_step": step, "dq_step": 0.0}}
    quant = nk.simulate(_trial("panda.yaml", "nonadaptive_smc", T=0.05, plant=grid))
    qm = quant.e + quant.q_ref  # what the controller measured
    assert np.abs(qm / step - np.round(qm / step)).max() < 1e-6
    late = nk.simulate(_trial("panda.yaml", "nonadaptive_smc", T=0.05,
                              plant={"delay": {"measurement": 3, "command": 0}}))  # fmt: skip
    seen = late.e + late.q_ref
    assert np.abs(seen[3:] - late.q[:-3]).max() < 1e-15
    assert np.abs(seen[:3] - late.q[0]).max() < 1e-15  # the line starts full of q(0)


def test_a_command_fault_holds_every_joints_last_command():
    lost = {"rate": 0.1, "hold_samples": 2, "target": "command", "seed": 3}
    cfg = _trial("panda.yaml", "nonadaptive_smc", T=0.1, faults=lost)
    from scararepro.core.scenario import fault_mask

    res = nk.simulate(cfg)
    mask = fault_mask(cfg, len(res.t))
    k = np.flatnonzero(mask[1:]) + 1
    assert len(k) > 3
    assert np.array_equal(res.u[k], res.u[k - 1])  # all 7 joints held
    assert not np.array_equal(res.u[1:][~mask[1:]], res.u[:-1][~mask[1:]])
