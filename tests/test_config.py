"""Config loading at the boundary: every bad file exits 2 with one line naming file, key, line."""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import pytest
import yaml
from conftest import DATA
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scararepro.config import ConfigError, TrialConfig, load_experiment
from scararepro.core.controllers import CONTROLLERS, LAW_FORMS
from scararepro.core.saturation import SATURATIONS

BAD = sorted((DATA / "bad_configs").glob("*.yaml"))
GOOD = DATA / "good" / "two_trials.yaml"


def _expected(path: Path) -> str:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    m = re.fullmatch(r"# expect: (.+)", first)
    assert m, f"{path.name}: first line must be '# expect: <key path>'"
    return m.group(1).strip()


def _check_error(result, path: Path, expect: str) -> None:
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    err = result.stderr
    assert "Traceback" not in err and "Traceback" not in result.stdout
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected a one-line message, got:\n{err}"
    msg = lines[0]
    assert msg.startswith("error: "), msg
    assert str(path) in msg, f"message does not name the file: {msg}"
    assert expect in msg, f"message does not name {expect!r}: {msg}"


def test_there_is_one_file_per_documented_case():
    names = {p.stem for p in BAD}
    for case in ("unknown_key", "wrong_type", "ts_nonpositive", "too_many_samples",
                 "negative_gain", "zero_neurons", "unknown_saturation", "unknown_controller",
                 "duplicate_key", "not_yaml", "top_level_list", "trial_override_bad_key",
                 "defaults_bad_key"):  # fmt: skip
        assert case in names


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_config_exits_2_with_one_line_naming_file_key_and_line(path, cli, tmp_path):
    expect = _expected(path)
    result = cli("run", path, "--out", tmp_path)
    _check_error(result, path, expect)
    msg = result.stderr
    # where YAML gives a line (every case but an empty document), the message cites it
    if path.read_text(encoding="utf-8").count("\n") > 1:
        assert re.search(r"\(line \d+\)", msg), f"no line number in: {msg}"
    assert not (tmp_path / "bad").exists(), "a bad config must not start a run"


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_config_line_number_is_the_offending_line(path):
    expect = _expected(path)
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    m = re.search(r"\(line (\d+)\)", str(info.value))
    if m is None or "." not in expect:
        return
    # the cited line holds the last key of the expected path (or the YAML syntax error)
    key = re.split(r"[.\[]", expect)[-1].rstrip("]")
    text = path.read_text(encoding="utf-8").splitlines()[int(m.group(1)) - 1]
    assert key in text, f"line {m.group(1)} ({text!r}) does not hold {key!r}"


def test_missing_file(cli, tmp_path):
    path = tmp_path / "nope.yaml"
    result = cli("run", path, "--out", tmp_path)
    _check_error(result, path, "does not exist")


def test_valid_set_override_changes_the_resolved_config(tmp_path):
    exp = load_experiment(GOOD, ["controller.gains.b1=40", "timing.T=1.5"])
    assert all(t.controller.gains.b1 == 40.0 and t.timing.T == 1.5 for t in exp.trials)
    base = load_experiment(GOOD)
    assert all(t.controller.gains.b1 == 20.0 for t in base.trials)
    assert [t.config_hash() for t in exp.trials] != [t.config_hash() for t in base.trials]
    # untouched keys keep the file's values (deep merge, not replace)
    assert [t.timing.Ts for t in exp.trials] == [t.timing.Ts for t in base.trials]


@pytest.mark.parametrize(
    ("override", "expect"),
    [
        ("controller.gains.b1=-1", "--set controller.gains.b1"),
        ("controller.gainz.b1=1", "--set controller.gainz"),
        ("nope.deeper=1", "--set nope.deeper"),
        ("timing.T=abc", "--set timing.T"),
        ("saturation.kind=sigmoid", "--set saturation.kind"),
        ("timing.T=1e9", "--set timing.T"),
        ("timing.T", "--set 'timing.T'"),
        ("timing.T=[1", "--set timing.T"),
    ],
)
def test_invalid_set_override_exits_2_naming_the_key(override, expect, cli, tmp_path):
    result = cli("run", GOOD, "--out", tmp_path, "--set", override)
    assert result.exit_code == 2
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert expect in result.stderr, result.stderr


def test_file_errors_are_not_blamed_on_an_unrelated_set(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text("experiment: e\ndefaults:\n  timing: {T: 1, Ts: -1}\ntrials:\n  - name: a\n")
    with pytest.raises(ConfigError, match=r"defaults\.timing\.Ts \(line 3\)"):
        load_experiment(path, ["timing.T=2"])


def test_defaults_error_in_a_section_the_trial_also_sets(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text(
        "experiment: e\ndefaults:\n  plant:\n    friction: {viscous_scale: -1}\n"
        "trials:\n  - name: a\n    plant: {payload: {mass: 1}}\n"
    )
    with pytest.raises(ConfigError, match=r"defaults\.plant\.friction\.viscous_scale \(line 4\)"):
        load_experiment(path)


def test_missing_trial_name_names_the_trial(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text("experiment: e\ntrials:\n  - controller: {kind: smc}\n")
    with pytest.raises(ConfigError, match=r"trials\[0\]\.name \(line 3\)"):
        load_experiment(path)


def test_trajectory_without_space_is_a_joint_trajectory(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text(
        "experiment: e\ntrials:\n  - name: a\n    trajectory: {amplitude: [0.3, 0.2]}\n"
    )
    (trial,) = load_experiment(path).trials
    assert trial.trajectory.space == "joint" and trial.trajectory.amplitude == (0.3, 0.2)


# --------------------------------------------------------------------------- round trip
pos = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)
pair = st.tuples(st.floats(-3, 3), st.floats(-3, 3))
trials = st.fixed_dictionaries(
    {"name": st.text(st.characters(min_codepoint=32, max_codepoint=0x2FFF), min_size=1,
                     max_size=20)},
    optional={
        "controller": st.fixed_dictionaries({}, optional={
            "kind": st.sampled_from(sorted(CONTROLLERS)),
            "law_form": st.sampled_from(sorted(LAW_FORMS)),
            "gains": st.fixed_dictionaries({}, optional={
                "b1": pos, "b3": st.floats(0, 100), "alpha": st.one_of(pos, st.tuples(pos, pos)),
            }),
        }),
        "saturation": st.fixed_dictionaries({"kind": st.sampled_from(sorted(SATURATIONS))}),
        "trajectory": st.one_of(
            st.fixed_dictionaries({"space": st.just("joint"), "centre": pair}),
            st.fixed_dictionaries({"space": st.just("cartesian"),
                                   "elbow": st.sampled_from(["up", "down"])}),
        ),
        "plant": st.fixed_dictionaries({}, optional={
            "payload": st.fixed_dictionaries({"mass": st.floats(0, 10)}),
            "u_max": st.one_of(st.none(), pos),
        }),
        "timing": st.fixed_dictionaries({"T": st.integers(10, 10_000).map(lambda n: n / 1000),
                                         "Ts": st.just(0.001),
                                         "seed": st.integers(0, 2**31)}),
    },
)  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=trials)
def test_config_round_trip_is_identity_and_hash_is_stable(raw):
    cfg = TrialConfig.model_validate(raw)
    dumped = cfg.model_dump(mode="json")
    again = TrialConfig.model_validate(dumped)
    assert again == cfg
    assert again.model_dump(mode="json") == dumped
    assert again.config_hash() == cfg.config_hash()
    # the dump survives YAML (what a resolved config in a manifest is read back as)
    assert TrialConfig.model_validate(yaml.safe_load(yaml.safe_dump(dumped))) == cfg
    # and the hash sees changes
    other = TrialConfig.model_validate({**dumped, "notes": dumped["notes"] + "x"})
    assert other.config_hash() != cfg.config_hash()


def test_T_must_be_a_whole_number_of_samples(tmp_path):
    """K = round(T / Ts) would silently change T; 0.0105 s at Ts = 1 ms is refused."""
    from scararepro.config import ConfigError, load_experiment

    f = tmp_path / "c.yaml"
    f.write_text("experiment: x\ntrials:\n  - name: a\n    timing: {T: 0.0105, Ts: 0.001}\n")
    with pytest.raises(ConfigError, match=r"trials\[0\]\.timing.*whole number of samples"):
        load_experiment(f)


# --------------------------------------------------------------------------- issue 13
# Every error path of the loader, with its whole one-line message written out by hand.
TOP = "['defaults', 'description', 'experiment', 'plugins', 'sweep', 'trials']"


def _message(tmp_path, text, overrides=None):
    path = tmp_path / "e.yaml"
    path.write_bytes(text.encode())
    with pytest.raises(ConfigError) as info:
        load_experiment(path, overrides)
    return str(info.value).replace(str(path), "F")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[1, 2]\n", "F: top level (line 1): expected a mapping with 'experiment' and 'trials', got a list"),  # noqa: E501
        ("", "F: top level (line 1): expected a mapping with 'experiment' and 'trials', got an empty document"),  # noqa: E501
        ("base: {}\n", "F: has 'base:' and no 'trials:': this is a sweep spec; run it with `scararepro sweep F`"),  # noqa: E501
        ("experiment: e\nbase: {}\ntrials: [{name: a}]\n", f"F: base (line 2): unknown key; expected one of {TOP}"),  # noqa: E501
        ("experiment: e\ntrails: []\n", f"F: trails (line 2): unknown key; did you mean 'trials'?; expected one of {TOP}"),  # noqa: E501
        ("trials: [{name: a}]\n", "F: experiment: expected a non-empty name without '/' (missing)"),
        ("experiment: a/b\ntrials: [{name: a}]\n", "F: experiment (line 1): expected a non-empty name without '/' (got 'a/b')"),  # noqa: E501
        ("experiment: ''\ntrials: [{name: a}]\n", "F: experiment (line 1): expected a non-empty name without '/' (got '')"),  # noqa: E501
        ("experiment: 3\ntrials: [{name: a}]\n", "F: experiment (line 1): expected a non-empty name without '/' (got 3)"),  # noqa: E501
        ("experiment: e\ndefaults: [1]\ntrials: [{name: a}]\n", "F: defaults (line 2): expected a mapping"),  # noqa: E501
        ("experiment: e\n", "F: trials: expected a non-empty list (missing)"),
        ("experiment: e\ntrials: []\n", "F: trials (line 2): expected a non-empty list (got [])"),
        ("experiment: e\ntrials: {a: 1}\n", "F: trials (line 2): expected a non-empty list (got {'a': 1})"),  # noqa: E501
        ("experiment: e\ntrials: " + "x" * 100 + "\n", "F: trials (line 2): expected a non-empty list (" + f"got {'x' * 100!r}"[:80] + ")"),  # noqa: E501
        ("experiment: e\ntrials:\n  - 3\n", "F: trials[0] (line 3): expected a mapping"),
        ("experiment: e\ntrials:\n  - name: a\n  - name: a\n", "F: trials[1].name (line 4): duplicate trial name 'a'"),  # noqa: E501
        # duplicate keys: the same text (composer), or the same value written twice (1, 0x1)
        ("experiment: e\nexperiment: f\n", "F: experiment (line 2): duplicate key (first at line 1)"),  # noqa: E501
        ("experiment: e\ntrials: [{name: a}]\ndefaults:\n  1: a\n  0x1: b\n", "F: duplicate key 1 at line 5 (first at line 4)"),  # noqa: E501
        # YAML errors: with a mark and a problem, and a reader error without either
        ("experiment: e\ntrials: [1\n", "F (line 3): not valid YAML: expected ',' or ']', but got '<stream end>'"),  # noqa: E501
        ("experiment: e\ntrials:\n  - \x07\n", "F: not valid YAML: unacceptable character #x0007: special characters are not allowed"),  # noqa: E501
    ],
)  # fmt: skip
def test_loader_error_messages_by_hand(tmp_path, text, message):
    assert _message(tmp_path, text) == message


TRIAL = "experiment: e\ntrials:\n  - name: a\n"


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ("trajectory: {space: polar}", "trajectory.space (line 4): Value error, unknown trajectory space 'polar'; expected one of ['joint', 'cartesian'] (a plugin registers others: docs/extending.md) (got 'polar')"),  # noqa: E501
        ("trajectory: {amplitud: [1, 2]}", "trajectory.amplitud (line 4): unknown key; did you mean 'amplitude'?"),  # noqa: E501
        ("trajectory: {amplitude: [-1, 1]}", "trajectory.amplitude[0] (line 4): Input should be greater than or equal to 0 (got -1)"),  # noqa: E501
        ("trajectory: {space: cartesian, amplitude: [-1, 1]}", "trajectory.amplitude[0] (line 4): Input should be greater than or equal to 0 (got -1)"),  # noqa: E501
        ("controller: {gains: {bb1: 1}}", "controller.gains.bb1 (line 4): unknown key; did you mean 'b1'?"),  # noqa: E501
        ("controller: {gains: {zzz: 1}}", "controller.gains.zzz (line 4): unknown key"),
        ("controller: {gains: {alpha: abc}}", "controller.gains.alpha (line 4): Input should be a valid number, unable to parse string as a number (got 'abc')"),  # noqa: E501
        ("controller: {gains: {alpha: [1, -1]}}", "controller.gains.alpha (line 4): Value error, must be >= 0 (got [1, -1])"),  # noqa: E501
        ("controller: {kind: foo}", f"controller.kind (line 4): Value error, unknown controller kind 'foo'; expected one of {sorted(CONTROLLERS)} (got 'foo')"),  # noqa: E501
        ("metrics: {units: grad}", "metrics.units (line 4): got 'grad'; expected 'rad' or 'deg'"),
        ("timing: {T: true}", "timing.T (line 4): Value error, got a boolean (YAML true/false/yes/no/on/off); expected a value (got True)"),  # noqa: E501
        ("controller: {gains: {alpha: [1, true]}}", "controller.gains.alpha (line 4): Value error, got a boolean (YAML true/false/yes/no/on/off); expected a value (got [1, True])"),  # noqa: E501
    ],
)  # fmt: skip
def test_trial_error_messages_by_hand(tmp_path, section, message):
    assert _message(tmp_path, TRIAL + "    " + section + "\n") == "F: trials[0]." + message


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("controller.gainz.b1=1", "F: --set controller.gainz.b1: unknown key; did you mean 'gains'?"),  # noqa: E501
        ("controller.gains={b1: -1}", "F: --set controller.gains.b1: Input should be greater than 0 (got -1)"),  # noqa: E501
        ("timing.T=abc", "F: --set timing.T: Input should be a valid number, unable to parse string as a number (got 'abc')"),  # noqa: E501
    ],
)  # fmt: skip
def test_set_error_messages_by_hand(tmp_path, override, message):
    assert _message(tmp_path, TRIAL, [override]) == message


def test_parse_overrides_splits_at_the_first_equals_and_refuses_empty_parts():
    from scararepro.config import parse_overrides

    assert parse_overrides(["plant.notes=a=b", "timing.T=2"]) == [
        ("plant.notes", "a=b"),
        ("timing.T", 2),
    ]
    for bad in ("a..b=1", ".a=1", "=1"):
        with pytest.raises(ConfigError) as info:
            parse_overrides([bad])
        assert str(info.value) == f"--set {bad!r}: empty key path"
    with pytest.raises(ConfigError, match=r"^--set 'a': expected KEY.PATH=VALUE$"):
        parse_overrides(["a"])


def test_overrides_do_not_touch_the_files_content(tmp_path):
    """--set writes into each trial's merged copy, never into defaults or the trials as read."""
    path = tmp_path / "e.yaml"
    path.write_text(
        "experiment: e\ndefaults:\n  controller: {gains: {b1: 10}}\n"
        "trials:\n  - {name: a, plant: {payload: {mass: 1}}}\n  - {name: b}\n"
    )
    exp = load_experiment(path, ["controller.gains.b1=40", "plant.payload.mass=2"])
    assert [t.controller.gains.b1 for t in exp.trials] == [40.0, 40.0]
    assert [t.plant.payload.mass for t in exp.trials] == [2.0, 2.0]
    assert exp.raw["defaults"] == {"controller": {"gains": {"b1": 10}}}
    assert exp.raw["trials"][0] == {"name": "a", "plant": {"payload": {"mass": 1}}}
    assert exp.raw["trials"][1] == {"name": "b"} and exp.overrides == tuple(
        ["controller.gains.b1=40", "plant.payload.mass=2"]
    )


def test_description_is_read_and_defaults_to_empty(tmp_path):
    path = tmp_path / "e.yaml"
    path.write_text("experiment: e\ndescription: hello\ntrials: [{name: a}]\n")
    assert load_experiment(path).description == "hello"
    path.write_text("experiment: e\ntrials: [{name: a}]\n")
    exp = load_experiment(path)
    assert exp.description == "" and exp.name == "e" and exp.source_path == str(path)


def test_load_yaml_refuses_a_folder_and_non_utf8_text(tmp_path):
    from scararepro.config import load_yaml

    with pytest.raises(ConfigError) as info:
        load_yaml(tmp_path)
    assert str(info.value) == f"{tmp_path}: not a regular file"
    bad = tmp_path / "b.yaml"
    bad.write_bytes(b"experiment: \xff\n")
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(bad))}: cannot read as UTF-8 text \("):
        load_yaml(bad)


# --------------------------------------------------------------------------- log trials
LOG = "experiment: e\n{defaults}trials:\n  - {{name: a, source: log, path: {path}{extra}}}\n"


def _log(tmp_path, path="logs/x.csv", defaults="", extra="", overrides=None):
    f = tmp_path / "exp" / "e.yaml"
    f.parent.mkdir(exist_ok=True)
    f.write_text(LOG.format(defaults=defaults, path=path, extra=extra))
    return f, load_experiment(f, overrides)


def test_log_trial_path_is_resolved_against_the_files_folder(tmp_path, monkeypatch):
    f, exp = _log(tmp_path)
    (trial,) = exp.trials
    assert trial.source == "log" and trial.path == str(tmp_path / "exp" / "logs" / "x.csv")
    assert _log(tmp_path, path="/abs/../abs/x.csv")[1].trials[0].path == "/abs/x.csv"
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert _log(tmp_path, path="~/x.csv")[1].trials[0].path == str(tmp_path / "home" / "x.csv")


def test_log_trial_drops_inherited_timing_and_trajectory_but_refuses_its_own(tmp_path):
    d = "defaults:\n  timing: {T: 1}\n  trajectory: {amplitude: [1, 1]}\n  plant: {u_max: 3}\n"
    _, exp = _log(tmp_path, defaults=d)
    assert exp.trials[0].plant.u_max == 3.0  # other defaults do reach it
    assert _log(tmp_path, overrides=["timing.T=2"])[1].trials[0].source == "log"
    with pytest.raises(ConfigError) as info:
        _log(tmp_path, extra=", timing: {T: 1}")
    assert str(info.value).endswith("e.yaml: trials[0].timing (line 3): unknown key")


def test_log_trial_errors_name_where_the_key_was_written(tmp_path):
    with pytest.raises(ConfigError) as info:
        _log(tmp_path, defaults="defaults:\n  plant: {u_max: -1}\n")
    assert str(info.value).endswith(
        "e.yaml: defaults.plant.u_max (line 3): Input should be greater than 0 (got -1)"
    )
    with pytest.raises(ConfigError) as info:
        _log(tmp_path, overrides=["plant.u_max=-1"])
    assert str(info.value).endswith(
        "e.yaml: --set plant.u_max: Input should be greater than 0 (got -1)"
    )
    with pytest.raises(ConfigError) as info:
        _log(tmp_path, extra=", plant: {u_max: -2}")
    assert str(info.value).endswith(
        "e.yaml: trials[0].plant.u_max (line 3): Input should be greater than 0 (got -2)"
    )


def test_log_config_hash_follows_the_file_not_its_path(tmp_path):
    from scararepro.config import LogTrialConfig

    def cfg(p):
        return LogTrialConfig(name="a", source="log", path=str(p))

    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("t,q1\n0,1\n")
    b.write_text("t,q1\n0,1\n")
    h = cfg(a).config_hash()
    # by hand (docstring): sha256 of the sorted JSON of the dump without path, plus the
    # log's own sha256, first 16 hex
    d = cfg(a).model_dump(mode="json")
    del d["path"]
    d["log_sha256"] = hashlib.sha256(a.read_bytes()).hexdigest()
    assert h == hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
    assert cfg(b).config_hash() == h  # the same bytes elsewhere: the same hash
    b.write_text("t,q1\n0,2\n")
    assert cfg(b).config_hash() != h
    d["log_sha256"] = "missing"
    want = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
    assert cfg(tmp_path / "absent.csv").config_hash() == want
    folder = tmp_path / "bag"  # a rosbag2 folder hashes its files
    folder.mkdir()
    (folder / "m.mcap").write_bytes(b"1")
    h1 = cfg(folder).config_hash()
    (folder / "m.mcap").write_bytes(b"2")
    assert cfg(folder).config_hash() != h1 and h1 not in (h, want)


def test_trial_config_hash_by_hand():
    cfg = TrialConfig(name="a")
    blob = json.dumps(cfg.model_dump(mode="json"), sort_keys=True).encode()
    assert cfg.config_hash() == hashlib.sha256(blob).hexdigest()[:16]


# --------------------------------------------------------------------------- sections
def test_optional_sections_are_left_out_of_the_dump_while_off():
    from scararepro.config import BagMapping, ControllerConfig, LogTrialConfig, RobustAdaptation

    c = ControllerConfig()
    assert c.robust == RobustAdaptation() and "robust" not in c.model_dump()
    on = ControllerConfig(robust=RobustAdaptation(kind="sigma", sigma=1.0))
    assert on.model_dump()["robust"]["kind"] == "sigma"
    assert RobustAdaptation().is_off() and not RobustAdaptation(kind="sigma", sigma=1.0).is_off()
    log = LogTrialConfig(name="a", source="log", path="x")
    assert "bag" not in log.model_dump()  # unset: None, off
    assert "bag" in LogTrialConfig(name="a", source="log", path="x", bag=BagMapping()).model_dump()
    assert not BagMapping().is_off()


def test_trajectory_instances_and_mappings_pick_their_space():
    import types

    from scararepro.config import CartesianLissajous, JointLissajous

    cart = TrialConfig(name="a", trajectory=CartesianLissajous(space="cartesian"))
    assert isinstance(cart.trajectory, CartesianLissajous)
    assert isinstance(TrialConfig(name="a", trajectory=JointLissajous()).trajectory, JointLissajous)
    # a read-only mapping without space is a joint trajectory, like a dict
    view = types.MappingProxyType({"amplitude": (0.3, 0.2)})
    t = TrialConfig.model_validate({"name": "a", "trajectory": view}).trajectory
    assert isinstance(t, JointLissajous) and t.amplitude == (0.3, 0.2)


def test_per_joint_gains_keep_their_order():
    from scararepro.config import Gains

    g = Gains(alpha=(1.0, 2.0), xi=3.0)
    assert g.alpha_pair == (1.0, 2.0) and g.xi_pair == (3.0, 3.0)


def test_where_an_error_is_blamed_when_defaults_trial_and_set_overlap(tmp_path):
    # the trial writes trajectory (centre) and defaults trajectory.amplitude: the deepest
    # written key that holds the error is the defaults'
    text = (
        "experiment: e\ndefaults:\n  trajectory: {amplitude: [-1, 1]}\n"
        "trials:\n  - name: a\n    trajectory: {centre: [0, 0]}\n"
    )
    assert _message(tmp_path, text) == (
        "F: defaults.trajectory.amplitude[0] (line 3): "
        "Input should be greater than or equal to 0 (got -1)"
    )
    # an error on a whole section written in defaults
    text = "experiment: e\ndefaults:\n  timing: {T: 0.0105, Ts: 0.001}\ntrials:\n  - name: a\n"
    assert _message(tmp_path, text).startswith("F: defaults.timing (line 3): T = ")
    # a --set above a key the trial wrote wins over the trial
    text = "experiment: e\ntrials:\n  - name: a\n    controller: {gains: {b1: 5}}\n"
    assert _message(tmp_path, text, ["controller.gains={b1: -1}"]) == (
        "F: --set controller.gains.b1: Input should be greater than 0 (got -1)"
    )
    # a trajectory that is not a mapping is blamed on trajectory, not trajectory.space
    text = TRIAL + "    trajectory: 3\n"
    assert _message(tmp_path, text) == (
        "F: trials[0].trajectory (line 4): "
        "Input should be a valid dictionary or instance of JointLissajous (got 3)"
    )


def test_a_log_trial_without_path_is_one_clean_line(tmp_path):
    msg = _message(tmp_path, "experiment: e\ntrials:\n  - {name: a, source: log}\n")
    assert re.match(r"^F: trials\[0\]\.path \(line \d+\): Field required", msg), msg


def test_fields_at_and_describe_without_a_section():
    from scararepro.config import _describe, _fields_at

    assert _fields_at(TrialConfig, ("notes", "x")) == []  # notes is a str, not a section
    assert _fields_at(TrialConfig, ("nope", "x")) == []
    assert _fields_at(TrialConfig, ("timing", "x")) == ["T", "Ts", "substeps", "seed"]
    assert _describe({"type": "extra_forbidden", "loc": ("x",)}) == "unknown key"
    assert _describe({"type": "extra_forbidden", "loc": ()}, TrialConfig) == "unknown key"


def test_optional_section_rule_for_a_new_section():
    """docs: ``name: Section = optional_section(Section())`` keeps old hashes: the section
    is dumped only when it differs from its default (no ``is_off``) or is not off."""
    from pydantic import BaseModel

    from scararepro.config import optional_section

    class Section(BaseModel):
        k: int = 0

    class WithOff(BaseModel):
        k: int = 0

        def is_off(self) -> bool:
            return self.k < 10

    class Holder(BaseModel):
        a: Section = optional_section(Section())
        b: WithOff = optional_section(WithOff())

    assert Holder().a == Section() and Holder().model_dump() == {}
    assert Holder(a=Section(k=1)).model_dump() == {"a": {"k": 1}}
    assert Holder(b=WithOff(k=3)).model_dump() == {}  # not the default, but off
    assert Holder(b=WithOff(k=30)).model_dump() == {"b": {"k": 30}}


def test_log_hash_of_a_folder_and_of_a_file_rewritten_in_the_same_instant(tmp_path):
    from scararepro.config import LogTrialConfig
    from scararepro.digest import path_sha256

    def cfg(p):
        return LogTrialConfig(name="a", source="log", path=str(p))

    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "m.mcap").write_bytes(b"1")
    d = cfg(folder).model_dump(mode="json")
    del d["path"]
    d["log_sha256"] = path_sha256(folder)
    want = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
    assert cfg(folder).config_hash() == want
    # the digest cache is keyed by size too: a longer file with the same mtime is re-read
    f = tmp_path / "x.csv"
    f.write_text("t\n0\n")
    h = cfg(f).config_hash()
    ns = f.stat().st_mtime_ns
    f.write_text("t\n0\n1\n")
    os.utime(f, ns=(ns, ns))
    assert cfg(f).config_hash() != h


# ----------------------------------------------------------------- hardware sections (issue 14)
def test_hardware_sections_take_a_scalar_or_a_pair_and_validate_their_bounds():
    from scararepro.config import TrialConfig

    p = TrialConfig(
        name="x", plant={"actuator": {"bandwidth": 50, "rate_limit": [100, 200.5]}}
    ).plant
    assert p.actuator.bandwidth == (50.0, 50.0) and p.actuator.rate_limit == (100.0, 200.5)
    assert not p.actuator.is_off() and TrialConfig(name="x").plant.actuator.is_off()
    el = TrialConfig(name="x", plant={"elasticity": {"stiffness": 3000}}).plant.elasticity
    assert el.stiffness == (3000.0, 3000.0) and el.damping == (0.0, 0.0)
    assert el.motor_inertia == (0.5, 0.1) and el.measure == "motor" and not el.is_off()
    assert TrialConfig(name="x").plant.elasticity.is_off()
    bad = [
        {"actuator": {"bandwidth": 0}},
        {"actuator": {"rate_limit": -1}},
        {"actuator": {"bandwidth": True}},
        {"delay": {"command": -1}},
        {"delay": {"measurement": 1001}},
        {"delay": {"command": 1.5}},
        {"elasticity": {"stiffness": [1000, 0]}},
        {"elasticity": {"stiffness": 1000, "damping": -1}},
        {"elasticity": {"stiffness": 1000, "measure": "gear"}},
        {"velocity": {"estimate": "kalman"}},
        {"velocity": {"estimate": "difference", "cutoff": 0}},
        {"friction": {"stick": {"static_scale": 0.99}}},
        {"friction": {"stick": {"stribeck_velocity": 0}}},
        {"engine": "bullet"},
    ]
    for plant in bad:
        with pytest.raises(ValueError):
            TrialConfig(name="x", plant=plant)
    assert (
        TrialConfig(name="x", plant={"delay": {"measurement": 1000}}).plant.delay.measurement
        == 1000
    )
    assert (
        TrialConfig(name="x", plant={"friction": {"stick": {}}}).plant.friction.stick.static_scale
        == 1.0
    )


def test_hardware_consistency_rules_name_the_keys():
    from scararepro.config import TrialConfig

    with pytest.raises(ValueError, match=r"noise\.dq_std and quantisation\.dq_step"):
        TrialConfig(
            name="x",
            plant={"velocity": {"estimate": "difference"}, "quantisation": {"dq_step": 1e-3}},
        )
    with pytest.raises(ValueError, match="filters the 'difference' estimate only"):
        TrialConfig(name="x", plant={"velocity": {"estimate": "measured", "cutoff": 50}})
    with pytest.raises(ValueError, match="friction.stick with elasticity is not implemented"):
        TrialConfig(name="x", plant={"friction": {"stick": {}}, "elasticity": {"stiffness": 1e3}})
    ok = TrialConfig(name="x", plant={"velocity": {"estimate": "difference", "cutoff": 50}})
    assert ok.plant.velocity.cutoff == 50.0
    # stick without elasticity, and elasticity without stick, are fine
    TrialConfig(name="x", plant={"friction": {"stick": {}}})
    TrialConfig(name="x", plant={"elasticity": {"stiffness": 1e3}})


def test_hardware_sections_are_out_of_the_dump_while_off_and_in_it_when_on():
    from scararepro.config import TrialConfig

    plant = TrialConfig(name="x").model_dump()["plant"]
    for key in ("actuator", "delay", "velocity", "elasticity", "engine"):
        assert key not in plant
    assert "stick" not in plant["friction"]
    on = TrialConfig(
        name="x",
        plant={"actuator": {"rate_limit": 9}, "delay": {"measurement": 1}, "engine": "mujoco",
               "velocity": {"estimate": "difference"}, "elasticity": {"stiffness": 10},
               "friction": {"coulomb_scale": 0.0}},
    ).model_dump()["plant"]  # fmt: skip
    assert on["actuator"] == {"bandwidth": None, "rate_limit": (9.0, 9.0)}
    assert on["delay"] == {"command": 0, "measurement": 1} and on["engine"] == "mujoco"
    assert on["velocity"] == {"estimate": "difference", "cutoff": None}
    assert on["elasticity"]["stiffness"] == (10.0, 10.0)


def test_a_sequence_or_mapping_used_as_a_key_is_one_line(tmp_path):
    for key in ("? [a, b]\n    : 1\n", "? {a: 1}\n    : 1\n"):
        f = tmp_path / "k.yaml"
        f.write_text("experiment: x\ntrials:\n  - name: a\n    " + key, encoding="utf-8")
        with pytest.raises(ConfigError) as exc:
            load_experiment(f)
        assert str(exc.value).startswith(f"{f}: line 4: a ")
        assert "used as a key; expected a plain key" in str(exc.value)


def test_a_log_trial_without_path_is_named_at_the_trial(tmp_path):
    f = tmp_path / "log.yaml"
    f.write_text(
        "experiment: x\ntrials:\n  - name: a\n  - name: b\n    source: log\n", encoding="utf-8"
    )
    with pytest.raises(
        ConfigError, match=r"log\.yaml: trials\[1\]\.path \(line 4\): Field required"
    ):
        load_experiment(f)


def test_module_level_defaults_and_limits_are_pinned():
    """Module-level data (class bodies, constants), which mutmut does not mutate.

    * Every default that enters the hash: a trial of defaults keeps the hash recorded when
      this test was written (stored results are found by it; a default changes only when
      that is the point, and then this value with it). tests/test_extending.py pins the
      paper configs' hashes the same way.
    * The in-memory bound of docs/logs.md, 4,000,000 samples: exactly that many is a trial,
      one more is refused with the limit in the message.
    """
    from scararepro.config import MAX_SAMPLES

    assert TrialConfig(name="x").config_hash() == "505c7ce1b7d3c067"
    assert MAX_SAMPLES == 4_000_000
    assert TrialConfig(name="x", timing={"T": 4000.0, "Ts": 1e-3}).timing.T == 4000.0
    with pytest.raises(ValueError, match="in-memory limit of 4,000,000"):
        TrialConfig(name="x", timing={"T": 4000.001, "Ts": 1e-3})
