"""The cut between the schema and the core's registries (issue 24): the config validates
kinds against ``core.controllers``' registries, so nothing below the config in the layers
of pyproject.toml may import it, not even for type checking (import-linter's contract
leaves type-checking imports out, so this test holds that part)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[1] / "scararepro" / "core"
#: The core modules the layers put below scararepro.config.
BELOW_CONFIG = (
    "contracts", "controllers", "hardware", "mujoco_plant", "saturation", "model", "settings",
    "metric_registry", "trajectory_registry",
)  # fmt: skip


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


@pytest.mark.parametrize("name", BELOW_CONFIG)
def test_module_below_the_config_never_imports_it(name):
    mods = _imports(CORE / f"{name}.py")
    assert not {m for m in mods if m == "scararepro.config" or m.startswith("scararepro.config.")}


def test_the_check_sees_a_type_checking_import(tmp_path):
    """The case where it must fail: an import under ``if TYPE_CHECKING:`` is seen."""
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                   "    from scararepro.config import TrialConfig\n")  # fmt: skip
    assert "scararepro.config" in _imports(src)


def test_config_sections_satisfy_the_settings_protocols():
    """The controllers run on config objects typed by core.settings (mypy checks the
    types; this checks the attributes exist at run time)."""
    from scararepro.config import ControllerConfig
    from scararepro.core import settings

    cfg = ControllerConfig()
    for proto, obj in [
        (settings.ControllerSettings, cfg), (settings.GainSettings, cfg.gains),
        (settings.GRNNSettings, cfg.grnn), (settings.MLPSettings, cfg.mlp),
        (settings.RobustSettings, cfg.robust),
    ]:  # fmt: skip
        names = [n for n, v in vars(proto).items() if isinstance(v, property)]
        assert names and all(hasattr(obj, n) for n in names), proto
