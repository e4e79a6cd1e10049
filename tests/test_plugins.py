"""Plugins (issue 25, point 2): docs/extending.md's example plugin file, loaded both ways (named
by a config's ``plugins:`` and as an installed entry point), runs through ``scararepro run``
on every engine that supports each entry, with an oracle per entry; bad plugins give one line
and exit 2; the plugins a trial uses are in its config hash and in the manifest.

Units of analysis: one trial's stored series (the oracles) and one CLI invocation (exit
code, stderr line). The CLI runs in subprocesses: a plugin registers into the process's
registries, and each way must start from a clean process.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import write_experiment

from scararepro import plugins
from scararepro.config import ConfigError, ControllerConfig, load_experiment
from scararepro.core.saturation import SATURATIONS

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "extending.md"
OFFSET = (0.01, -0.02)  # [rad] the encoder offset of the effect's trial
GOAL, MOVE_S = (0.3, 1.5), 0.25  # [rad], [s] the minimum-jerk move of the reference's trial
T = 0.4  # [s]
NAMES = ("sat", "obs", "fx", "trj")


def doc_plugin() -> str:
    """The fenced python block of docs/extending.md that starts ``# my_plugin.py``."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    hits = [b for b in blocks if b.startswith("# my_plugin.py")]
    assert len(hits) == 1, "docs/extending.md has one example plugin file"
    return hits[0]


def _experiment(folder: Path, named: bool) -> Path:
    trials = [
        {"name": "sat", "saturation": {"kind": "soft_sign"}},
        {"name": "obs", "controller": {"kind": "bias"}},
        {
            "name": "fx",
            "controller": {"kind": "smc"},
            "plant": {"effects": [{"kind": "encoder_offset", "options": {"offset": OFFSET}}]},
        },
        {
            "name": "trj",
            "trajectory": {"space": "min_jerk", "options": {"goal": GOAL, "duration": MOVE_S}},
        },
    ]
    path = write_experiment(folder / "toys.yaml", trials, {"timing": {"T": T}}, name="toys")
    if named:
        path.write_text("plugins: [./my_plugin.py]\n" + path.read_text(), encoding="utf-8")
    return path


def _scararepro(args, cwd: Path, pythonpath: Path | None = None):
    env = dict(os.environ)
    env.pop(plugins.DISABLE_ENV, None)
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-m", "scararepro", *map(str, args)],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip


def _trial(out: Path, name: str) -> tuple[dict, pd.DataFrame]:
    d = out / "toys" / name
    return json.loads((d / "metrics.json").read_text()), pd.read_parquet(d / "series.parquet")


def _check_oracles(out: Path) -> dict[str, dict]:
    """Each entry's oracle on the stored series; returns the metrics of every trial."""
    got = {}
    for name in NAMES:
        m, s = _trial(out, name)
        assert m["status"] == "ok", m
        u = s[["u1", "u2"]].to_numpy()
        # the metric: max |u_i| over the trial, the built-in per-joint peaks' maximum
        assert m["u_peak"] == max(m["u1_max_abs"], m["u2_max_abs"]) == np.abs(u).max()
        got[name] = m
    _, s = _trial(out, "obs")
    # the observer: delta^_k = sum_{j<k} Ts b3 sat(b2 r_j) (eq. 29, Psi = 1, no leak), with
    # the paper's b2 = 5, b3 = 50 (the schema's defaults) and sin(atan)
    r = s[["r1", "r2"]].to_numpy()
    step = 0.001 * 50.0 * SATURATIONS["sin_atan"](5.0 * r)
    want = np.vstack([np.zeros((1, 2)), np.cumsum(step, axis=0)[:-1]])
    np.testing.assert_allclose(s[["delta_hat1", "delta_hat2"]].to_numpy(), want, rtol=1e-12,
                               atol=1e-15)  # fmt: skip
    assert np.abs(want).max() > 1e-4  # it did adapt: the comparison is not of zeros
    _, s = _trial(out, "fx")
    # the effect: the controller reads q + offset, so the stored error e = q_read - q_ref
    # is the true error q - q_ref plus the offset, to rounding (|q| ~ 1 rad: 1e-15)
    true_e = s[["q1", "q2"]].to_numpy() - s[["q1_ref", "q2_ref"]].to_numpy()
    np.testing.assert_allclose(s[["e1", "e2"]].to_numpy() - true_e, np.tile(OFFSET, (len(s), 1)),
                               rtol=0, atol=1e-14)  # fmt: skip
    _, s = _trial(out, "trj")
    # the reference: from the default start (0, 1.2) to GOAL, reached at MOVE_S and held
    ref = s[["q1_ref", "q2_ref"]].to_numpy()
    held = s["t"].to_numpy() >= MOVE_S
    assert held.sum() > 100 and np.array_equal(ref[0], [0.0, 1.2])
    np.testing.assert_allclose(ref[held], np.tile(GOAL, (held.sum(), 1)), rtol=0, atol=1e-15)
    assert np.all(s.loc[held, ["dq1_ref", "dq2_ref"]].to_numpy() == 0.0)
    return got


def _check_engines(folder: Path, pythonpath: Path | None, every: bool = True) -> None:
    """reference, auto and numba on the toys; the compiled saturation agrees with the
    reference to the engine contract (1e-12 relative IAE). ``every=False``: ``auto`` (numba
    where it can, the reference loop elsewhere) and the ``numba`` refusal only."""
    cfg = folder / "toys.yaml"
    runs = {}
    if not every:
        out = folder / "runs-auto"
        res = _scararepro(["run", cfg, "--out", out, "--engine", "auto"], folder, pythonpath)
        assert res.returncode == 0, res.stderr
        auto = _check_oracles(out)
        assert [auto[n]["engine"] for n in NAMES] == ["numba", "reference", "reference", "numba"]
        _check_refused(folder, pythonpath)
        return
    for engine in ("reference", "auto"):
        out = folder / f"runs-{engine}"
        res = _scararepro(["run", cfg, "--out", out, "--engine", engine], folder, pythonpath)
        assert res.returncode == 0, res.stderr
        runs[engine] = _check_oracles(out)
    ref, auto = runs["reference"], runs["auto"]
    engines = [auto[n]["engine"] for n in NAMES]
    assert engines == ["numba", "reference", "reference", "numba"]
    for n in ("sat", "trj"):
        assert auto[n]["IAE"] == pytest.approx(ref[n]["IAE"], rel=1e-12, abs=0)
    for n in ("obs", "fx"):  # the same loop and code: the same numbers, bit for bit
        assert auto[n]["IAE"] == ref[n]["IAE"] and auto[n]["config_hash"] == ref[n]["config_hash"]
    # numba: the saturation runs compiled; a trial it cannot run is refused before any runs
    out = folder / "runs-numba"
    args = ["run", cfg, "--out", out, "--engine", "numba", "--trial", "sat", "--trial", "trj"]
    res = _scararepro(args, folder, pythonpath)
    assert res.returncode == 0, res.stderr
    for n in ("sat", "trj"):
        m, _ = _trial(out, n)
        assert m["engine"] == "numba" and m["IAE"] == auto[n]["IAE"]
    _check_refused(folder, pythonpath)


def _check_refused(folder: Path, pythonpath: Path | None) -> None:
    """``--engine numba`` on trials it cannot run: one line, exit 2, nothing written."""
    cfg = folder / "toys.yaml"
    res = _scararepro(["run", cfg, "--out", folder / "runs-refused", "--engine", "numba"], folder,
                      pythonpath)  # fmt: skip
    assert res.returncode == 2 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert (
        "trial 'obs': --engine numba: controller kind 'bias' has no compiled observer" in lines[0]
    )
    assert not (folder / "runs-refused" / "toys").exists()


def test_the_docs_example_plugin_named_by_the_config_runs_on_every_engine(tmp_path):
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    _experiment(tmp_path, named=True)
    _check_engines(tmp_path, None)
    man = json.loads((tmp_path / "runs-auto" / "toys" / "manifest.json").read_text())
    (rec,) = man["plugins"]
    assert rec["source"] == "file" and rec["path"] == str(tmp_path / "my_plugin.py")
    from scararepro.digest import file_sha256

    assert rec["sha256"] == file_sha256(tmp_path / "my_plugin.py")
    assert sorted(rec["registered"]) == [
        "controller:bias", "effect:encoder_offset", "metric:u_peak", "saturation:soft_sign",
        "trajectory:min_jerk",
    ]  # fmt: skip
    m, _ = _trial(tmp_path / "runs-auto", "obs")
    assert [p["sha256"] for p in m["plugins"]] == [rec["sha256"]]


def _install(site: Path, source: str) -> None:
    """A distribution ``scararepro-toys 0.3.1`` in ``site`` with the entry point
    ``toys = scararepro_toys`` of group scararepro.plugins (as pip would write it)."""
    pkg = site / "scararepro_toys"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(source, encoding="utf-8")
    info = site / "scararepro_toys-0.3.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: scararepro-toys\nVersion: 0.3.1\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(
        "[scararepro.plugins]\ntoys = scararepro_toys\n", encoding="utf-8"
    )
    (info / "top_level.txt").write_text("scararepro_toys\n", encoding="utf-8")


def test_the_docs_example_plugin_as_an_installed_entry_point_runs_with_engine_auto(tmp_path):
    site = tmp_path / "site"
    _install(site, doc_plugin())
    work = tmp_path / "work"
    work.mkdir()
    _experiment(work, named=False)
    _check_engines(work, site, every=False)  # the engines' agreement: the test above
    man = json.loads((work / "runs-auto" / "toys" / "manifest.json").read_text())
    (rec,) = man["plugins"]
    assert (rec["source"], rec["name"], rec["distribution"], rec["version"]) == (
        "entry_point", "toys", "scararepro-toys", "0.3.1",
    )  # fmt: skip
    # each trial's record names the installed plugin whose entry it selects (or whose metric
    # it carries)
    for n in NAMES:
        m, _ = _trial(work / "runs-auto", n)
        assert [(p["source"], p["version"]) for p in m["plugins"]] == [("entry_point", "0.3.1")]


# ------------------------------------------------------------------ in-process: the loader
@pytest.fixture
def clean_plugins():
    """Unload every plugin a test loaded (its registry entries and modules)."""
    before = set(plugins._LOADED)
    yield
    for key in set(plugins._LOADED) - before:
        plugins.forget(plugins._LOADED[key])


def _hashes(path: Path) -> dict[str, str]:
    return {t.name: t.config_hash() for t in load_experiment(path).trials}


def test_the_config_hash_follows_the_plugin_file_not_its_place(tmp_path, clean_plugins):
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    cfg = _experiment(tmp_path, named=True)
    h1 = _hashes(cfg)
    exp = load_experiment(cfg)
    assert all(t.plugins and t.plugins[0].source == "file" for t in exp.trials)
    # the same file in another folder: the same hashes (a moved plugin is the same code); in
    # one process the second copy would register the same names again, which is refused
    for p in plugins.loaded():
        plugins.forget(p)
    other = tmp_path / "moved"
    other.mkdir()
    (other / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    assert _hashes(_experiment(other, named=True)) == h1
    # an edited file: new hashes; loading it again in the same process is refused
    (other / "my_plugin.py").write_text(doc_plugin() + "\n# edited\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"changed since it was loaded in this process"):
        load_experiment(other / "toys.yaml")
    for p in plugins.loaded():
        plugins.forget(p)
    h2 = _hashes(other / "toys.yaml")
    assert set(h2) == set(h1) and all(h2[n] != h1[n] for n in h1)


def test_a_trial_without_plugins_keeps_its_hash_when_plugins_are_loaded(tmp_path, clean_plugins):
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    plain = write_experiment(tmp_path / "plain.yaml", [{"name": "a"}])
    before = _hashes(plain)
    _hashes(_experiment(tmp_path, named=True))  # loads the plugin (a metric among its entries)
    assert _hashes(plain) == before
    assert load_experiment(plain).trials[0].plugins == ()


def test_entry_points_load_at_config_load_and_can_be_disabled(tmp_path, monkeypatch, clean_plugins):
    site = tmp_path / "site"
    _install(site, doc_plugin())
    monkeypatch.syspath_prepend(str(site))
    cfg = write_experiment(
        tmp_path / "e.yaml", [{"name": "a", "saturation": {"kind": "soft_sign"}}]
    )
    monkeypatch.setenv(plugins.DISABLE_ENV, "1")
    with pytest.raises(ConfigError, match="unknown saturation 'soft_sign'"):
        load_experiment(cfg)
    monkeypatch.delenv(plugins.DISABLE_ENV)
    (trial,) = load_experiment(cfg).trials
    assert [(p.source, p.name, p.version) for p in trial.plugins] == [
        ("entry_point", "toys", "0.3.1")
    ]
    # a trial that selects none of its entries: not in its hash (its metric is recorded in
    # metrics.json, not hashed: docs/extending.md), the hash it had without the plugin
    plain = write_experiment(tmp_path / "plain.yaml", [{"name": "a"}])
    (p_trial,) = load_experiment(plain).trials
    assert p_trial.plugins == ()
    monkeypatch.setenv(plugins.DISABLE_ENV, "1")
    assert load_experiment(plain).trials[0].config_hash() == p_trial.config_hash()


def test_a_broken_installed_plugin_is_one_line_naming_the_entry_point(
    tmp_path, monkeypatch, cli, clean_plugins
):
    site = tmp_path / "site"
    _install(site, "import numpy\nraise ImportError('needs libfoo')\n")
    monkeypatch.syspath_prepend(str(site))
    cfg = write_experiment(tmp_path / "e.yaml", [{"name": "a"}])
    res = cli("run", cfg, "--out", tmp_path / "runs")
    assert res.exit_code == 2 and "Traceback" not in res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert line == (
        f"error: {cfg}: installed plugin (scararepro.plugins) entry point 'toys' "
        "(scararepro_toys) of scararepro-toys 0.3.1: import failed: ImportError: needs libfoo"
    )
    assert "scararepro_toys" not in sys.modules


BROKEN_SAT = """from scararepro.core.saturation import register
register("soft_sign", description="x / (1 + |x|)", scalar=lambda x: x / (1.0 + abs(x)))
"""


@pytest.mark.parametrize(
    ("files", "plugins_yaml", "message"),
    [
        ({}, "[./nope.py]", r"plugins\[0\] \(line 1\): \./nope\.py: no such file"),
        ({"p.py": "raise RuntimeError('boom')\n"}, "[./p.py]",
         r"plugins\[0\] \(line 1\): \./p\.py: import failed: RuntimeError: boom$"),
        ({"p.py": "def (:\n"}, "[./p.py]", r"import failed: SyntaxError"),
        ({"p.py": "x = 1\n"}, "[./p.py]", r"\./p\.py: registered nothing"),
        ({"p.py": BROKEN_SAT}, "[./p.py]",
         r"fails the saturation contract: saturation 'soft_sign': s\(-inf\), s\(inf\) = nan, nan"),
        ({}, "[no_such_module_xyz]", r"no_such_module_xyz: import failed: ModuleNotFoundError"),
        ({}, "./p.py", r"plugins \(line 1\): expected a list of module names or \.py files"),
    ],
    ids=["missing", "raises", "syntax", "nothing", "contract", "module", "not-a-list"],
)  # fmt: skip
def test_a_bad_plugin_is_one_line_exit_2_and_leaves_no_entry(
    tmp_path, cli, clean_plugins, files, plugins_yaml, message
):
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    cfg = write_experiment(tmp_path / "e.yaml", [{"name": "a"}])
    cfg.write_text(f"plugins: {plugins_yaml}\n" + cfg.read_text(), encoding="utf-8")
    before = {r: set(reg) for r, reg in plugins.REGISTRIES.items()}
    res = cli("run", cfg, "--out", tmp_path / "runs")
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith(f"error: {cfg}: plugins")
    assert re.search(message, lines[0]), lines[0]
    assert {r: set(reg) for r, reg in plugins.REGISTRIES.items()} == before
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    ("trial", "message"),
    [
        ({"plant": {"effects": [{"kind": "encoder_ofset"}]}},
         r"unknown hardware effect 'encoder_ofset'; expected one of \['encoder_offset'\]"),
        ({"plant": {"effects": [{"kind": "encoder_offset", "options": {"ofset": 1}}]}},
         r"takes \['offset'\]; got 'ofset'; did you mean 'offset'\?"),
        ({"controller": {"kind": "bias", "options": {"lek": 1}}},
         r"controller kind 'bias' takes \['leak'\]; got 'lek'; did you mean 'leak'\?"),
        ({"controller": {"kind": "grnn", "options": {"leak": 1}}},
         r"controller kind 'grnn' takes no options; got 'leak'"),
        ({"plugins": ["./my_plugin.py"]},
         r"trials\[0\]\.plugins \(line \d+\): plugins is a top-level key"),
        ({"trajectory": {"space": "min_jrk"}},
         r"unknown trajectory space 'min_jrk'; did you mean 'min_jerk'\?"),
        ({"trajectory": {"space": "min_jerk", "options": {"goal": [1, 2], "speed": 1}}},
         r"trajectory 'min_jerk' takes \['duration', 'goal', 'start'\]; got 'speed'"),
        ({"trajectory": {"space": "min_jerk"}, "robot": {"urdf": "arm.urdf"}},
         r"a plugin's reference is for the SR-800"),
    ],
    ids=["effect-kind", "effect-option", "observer-option", "builtin-option", "trial-level",
         "trajectory-space", "trajectory-option", "trajectory-robot"],
)  # fmt: skip
def test_plugin_keys_of_a_trial_are_validated(tmp_path, clean_plugins, trial, message):
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    cfg = write_experiment(tmp_path / "e.yaml", [{"name": "a", **trial}])
    cfg.write_text("plugins: [./my_plugin.py]\n" + cfg.read_text(), encoding="utf-8")
    with pytest.raises(ConfigError, match=message):
        load_experiment(cfg)


def test_observer_options_are_resolved_with_their_defaults(tmp_path, clean_plugins):
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    cfg = write_experiment(tmp_path / "e.yaml", [
        {"name": "a", "controller": {"kind": "bias"}},
        {"name": "b", "controller": {"kind": "bias", "options": {"leak": 0.5}}},
    ])  # fmt: skip
    cfg.write_text("plugins: [./my_plugin.py]\n" + cfg.read_text(), encoding="utf-8")
    a, b = load_experiment(cfg).trials
    assert a.controller.options == {"leak": 0.0} and b.controller.options == {"leak": 0.5}
    assert a.config_hash() != b.config_hash()


def test_a_spawned_worker_loads_the_trials_plugins_itself(tmp_path, clean_plugins):
    """A worker started without the parent's imports (spawn, as a Dask worker) gets the
    trial (its plugins' paths and hashes inside) and loads them before simulating."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from scararepro.core import loop

    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    exp = load_experiment(_experiment(tmp_path, named=True))
    cfg = next(t for t in exp.trials if t.name == "obs").model_copy(
        update={"timing": exp.trials[0].timing.model_copy(update={"T": 0.05})}
    )
    here, _ = loop.run(cfg, "reference")
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        there, used = pool.submit(loop.run, cfg, "reference").result(timeout=300)
    assert used == "reference"
    np.testing.assert_array_equal(there.delta_hat, here.delta_hat)
    assert np.abs(here.delta_hat).max() > 0
    # a plugin file changed since the trial was configured is refused there, in one line
    (tmp_path / "my_plugin.py").write_text(doc_plugin() + "\n# edited\n", encoding="utf-8")
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        with pytest.raises(ConfigError, match=r"changed since the trial was configured"):
            pool.submit(loop.run, cfg, "reference").result(timeout=300)


#: docs/extending.md's table rows whose count is one plugin file, and the registry each adds to.
ONE_FILE_ROWS = {
    "a saturation": "saturation",
    "an observer": "controller",
    "a metric": "metric",
    "a reference trajectory": "trajectory",
    "a hardware effect of the true plant": "effect",
}


def test_the_docs_file_counts_are_what_the_example_needs(tmp_path, clean_plugins):
    """The table says 1 file for each of these; the example is that one file, and loading it
    (no edit of the package) adds one entry to each registry, each passing its contract."""
    table = {}
    for row in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| (a [^|]+?|an [^|]+?)\s+\| \*\*(\d+)\*\*: ([^|]*)\|", row)
        if m:
            table[m.group(1)] = (int(m.group(2)), m.group(3))
    for name in ONE_FILE_ROWS:
        count, what = table[name]
        assert count == 1 and "a plugin file" in what, (name, table[name])
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    plugin = plugins.load("./my_plugin.py", tmp_path, lambda k: ControllerConfig(kind=k))
    added = sorted(item.split(":")[0] for item in plugin.registered)
    assert added == sorted(ONE_FILE_ROWS.values())


def test_a_plugin_effect_on_a_described_arm_runs_on_the_reference_loop(tmp_path, clean_plugins):
    """The n-joint compiled loop declines ``plant.effects`` as the SR-800's does; ``auto``
    then runs the reference loop, which applies the effect on every joint (the Panda's 7)."""
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    from scararepro.core import loop

    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    text = (ROOT / "configs" / "examples" / "panda.yaml").read_text(encoding="utf-8")
    cfg_file = tmp_path / "panda.yaml"
    cfg_file.write_text(f"plugins: [{tmp_path / 'my_plugin.py'}]\n" + text, encoding="utf-8")
    exp = load_experiment(cfg_file)
    cfg = exp.trials[0]
    eff = {"effects": [{"kind": "encoder_offset", "options": {"offset": 0.003}}]}
    plant = type(cfg.plant).model_validate({**cfg.plant.model_dump(), **eff})
    cfg = cfg.model_copy(
        update={"plant": plant, "timing": cfg.timing.model_copy(update={"T": 0.03})}
    )
    assert "plant.effects" in (loop.unsupported_reason(cfg) or "")
    res, used = loop.run(cfg, "auto")
    assert used == "reference" and res.status == "ok" and res.e.shape[1] == 7
    np.testing.assert_allclose(res.e - (res.q - res.q_ref), 0.003, rtol=0, atol=1e-14)


def test_engine_numba_pre_run_check_asks_the_loop_that_would_run(tmp_path, cli, clean_plugins):
    """``--engine numba --dry-run`` passes a described arm (the n-joint kernel runs it) and
    the SR-800's paper trials, and refuses a trial with a plugin's effect, in one line."""
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    for name in ("examples/panda.yaml", "paper/exp1-controllers.yaml"):
        res = cli("run", ROOT / "configs" / name, "--engine", "numba", "--dry-run",
                  "--out", tmp_path / "runs")  # fmt: skip
        assert res.exit_code == 0, res.stderr
    (tmp_path / "my_plugin.py").write_text(doc_plugin(), encoding="utf-8")
    cfg = _experiment(tmp_path, named=True)
    res = cli("run", cfg, "--engine", "numba", "--dry-run", "-k", "fx", "--out", tmp_path / "r")
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        f"error: {cfg}: trial 'fx': --engine numba: hardware effect 'encoder_offset' "
        "(plant.effects) is not compiled (--engine auto runs it on the reference loop)"
    )
