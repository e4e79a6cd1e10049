"""Config loading at the boundary: every bad file exits 2 with one line naming file, key, line."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from conftest import DATA
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scararepro.config import ConfigError, TrialConfig, load_experiment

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
            "kind": st.sampled_from(["smc", "grnn", "mlp"]),
            "law_form": st.sampled_from(["paper", "textbook"]),
            "gains": st.fixed_dictionaries({}, optional={
                "b1": pos, "b3": st.floats(0, 100), "alpha": st.one_of(pos, st.tuples(pos, pos)),
            }),
        }),
        "saturation": st.fixed_dictionaries({"kind": st.sampled_from(["sat", "tanh", "sin_atan"])}),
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
