"""docs/extending.md holds: a saturation is one file (here imported by the caller; as a plugin
in tests/test_plugins.py), an observer in the package its module + its section, and adding
either leaves the stored config hashes of every other config unchanged."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import write_experiment

from scararepro.config import load_experiment
from scararepro.core import saturation

ROOT = Path(__file__).resolve().parents[1]

#: config_hash of each trial of configs/paper/exp1-controllers.yaml, as stored by every run
#: made before issue 10. A schema change that moves them orphans the stored results.
EXP1_HASHES = {
    "nonadaptive_smc": "319297041bf3c6de",
    "grnn_smc": "bd03ae69279ffe75",
    "mlp_smc": "4367b918f784744a",
}

TOY = '''"""A toy saturation, all in one file: x / (1 + |x|) (+-1 at +-inf)."""
import math

from scararepro.core.saturation import register


def soft_sign(x: float) -> float:
    if math.isinf(x):
        return math.copysign(1.0, x)
    return x / (1.0 + abs(x))


register("soft_sign", description="x / (1 + |x|)", scalar=soft_sign)
'''


def test_config_hashes_of_the_paper_configs_are_pinned():
    trials = load_experiment(ROOT / "configs/paper/exp1-controllers.yaml").trials
    assert {t.name: t.config_hash() for t in trials} == EXP1_HASHES


@pytest.fixture
def toy_saturation(tmp_path, monkeypatch):
    """Import a one-file saturation module from a temporary folder; unregister it after."""
    (tmp_path / "toy_sat.py").write_text(TOY, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("toy_sat")
    yield "soft_sign"
    saturation.SATURATIONS.pop("soft_sign", None)
    sys.modules.pop("toy_sat", None)


def test_a_one_file_saturation_runs_through_scararepro_run_on_both_engines(
    cli, tmp_path, toy_saturation
):
    entry = saturation.SATURATIONS[toy_saturation]
    np.testing.assert_array_equal(entry(np.array([-1.0, 3.0])), [-0.5, 0.75])
    path = write_experiment(
        tmp_path / "e.yaml",
        [{"name": "toy", "saturation": {"kind": toy_saturation}}],
        defaults={"timing": {"T": 0.3}, "trajectory": {"initial_error": [0.05, -0.05]}},
    )
    got = {}
    for eng in ("reference", "numba", "auto"):
        out = tmp_path / f"runs-{eng}"
        result = cli("run", path, "--out", out, "--engine", eng)
        assert result.exit_code == 0, result.stderr
        got[eng] = json.loads((out / "exp/toy/metrics.json").read_text())
    assert [got[e]["engine"] for e in ("reference", "numba", "auto")] == [
        "reference",
        "numba",
        "numba",
    ]
    assert got["numba"]["IAE"] == pytest.approx(got["reference"]["IAE"], rel=1e-12, abs=0)
    assert got["numba"]["status"] == "ok"


def test_a_new_optional_section_leaves_other_hashes_alone():
    """The one rule: a section declared with ``optional_section`` is out of the hash while
    off, so a new observer's settings do not move the hash of a trial that does not use it."""
    from pydantic import create_model

    from scararepro.config import ControllerConfig, TrialConfig, _Model, optional_section

    class ToyNet(_Model):
        width: int = 3

    Controller2 = create_model(
        "Controller2", __base__=ControllerConfig, toynet=(ToyNet, optional_section(ToyNet()))
    )
    Trial2 = create_model("Trial2", __base__=TrialConfig, controller=(Controller2, Controller2()))
    for t in load_experiment(ROOT / "configs/paper/exp1-controllers.yaml").trials:
        t2 = Trial2.model_validate(t.model_dump(mode="json"))
        assert t2.config_hash() == EXP1_HASHES[t.name]
        d = t.model_dump(mode="json")
        d["controller"]["toynet"] = {"width": 5}
        assert Trial2.model_validate(d).config_hash() != EXP1_HASHES[t.name]
        d["controller"]["toynet"] = {"width": 3}  # set, but at its default: off
        assert Trial2.model_validate(d).config_hash() == EXP1_HASHES[t.name]
