"""ROS bags as logged trials (issue 15): export -> ingest round trips, mapping, bad bags.

Bags are written here with the rosbags Writer (no committed binaries, except the sample
bag in configs/examples/, made by ``scararepro export`` and labelled simulated).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import write_experiment
from typer.testing import CliRunner

pytest.importorskip("rosbags")

from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from scararepro.cli.app import app  # noqa: E402
from scararepro.config import BagMapping, LogTrialConfig, load_experiment  # noqa: E402
from scararepro.results import bags, logs  # noqa: E402
from scararepro.results.runner import run_experiment  # noqa: E402

TS = get_typestore(Stores.ROS2_HUMBLE)
JS = "sensor_msgs/msg/JointState"
EXAMPLES = Path(__file__).resolve().parents[1] / "configs" / "examples"


def _joint_8() -> dict:
    from scararepro.config import JointLissajous

    return JointLissajous().model_dump(mode="json")


JOINT_8 = _joint_8()


def joint_state(ns: int, names=("joint1", "joint2"), position=(), velocity=(), effort=()):
    T = TS.types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    return T[JS](
        header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
        name=list(names),
        position=np.asarray(position, dtype=float),
        velocity=np.asarray(velocity, dtype=float),
        effort=np.asarray(effort, dtype=float),
    )


def write_bag(path: Path, topics: dict, plugin=StoragePlugin.MCAP) -> Path:
    """``topics``: name -> list of (receive ns, message) or (type, [(ns, msg)])."""
    with Writer(path, version=9, storage_plugin=plugin) as w:
        items = []
        for name, msgs in topics.items():
            typ, msgs = msgs if isinstance(msgs, tuple) else (JS, msgs)
            c = w.add_connection(name, typ, typestore=TS)
            items += [(ns, c, typ, m) for ns, m in msgs]
        for ns, c, typ, m in sorted(items, key=lambda x: x[0]):
            w.write(c, ns, TS.serialize_cdr(m, typ))
    return path


def good_topics(n=50, dt_ns=10_000_000, names=("joint1", "joint2"), t0=10**9, **over):
    """A smooth 100 Hz run in the export layout; ``over`` replaces topics."""
    t = np.arange(n) * dt_ns / 1e9
    q = np.stack([0.2 + 0.1 * np.sin(t), 1.1 + 0.1 * np.cos(t)], 1)
    st, cmd, ref = [], [], []
    for k in range(n):
        ns = t0 + k * dt_ns
        st.append((ns, joint_state(ns, names, q[k], q[k] * 0.1)))
        cmd.append((ns, joint_state(ns, names, effort=[np.sin(k), np.cos(k)])))
        ref.append((ns, joint_state(ns, names, q[k] + 1e-3, q[k] * 0.1)))
    return {"/joint_states": st, "/joint_commands": cmd, "/reference": ref, **over}


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory) -> Path:
    """A 1 s noise-free run of the GRNN controller (1001 samples)."""
    tmp = tmp_path_factory.mktemp("sim")
    cfg = write_experiment(
        tmp / "sim.yaml",
        [{"name": "grnn", "controller": {"kind": "grnn"}}],
        defaults={"timing": {"T": 1.0, "Ts": 0.001}, "plant": {"payload": {"mass": 1}}},
        name="sim",
    )
    run_experiment(load_experiment(cfg), tmp / "runs")
    return tmp / "runs" / "sim"


@pytest.mark.parametrize("fmt", ["mcap", "rosbag2"])
def test_export_bag_then_ingest_gives_identical_metrics(sim_run, tmp_path, fmt):
    r = CliRunner()
    for f in (fmt, "csv"):
        res = r.invoke(app, ["export", str(sim_run), "--format", f, "--out", str(tmp_path / "ex")])
        assert res.exit_code == 0, res.output
    assert bags.is_bag(tmp_path / "ex" / f"grnn.{fmt}")
    dh = {"delta_hat": {"topic": "/delta_hat", "field": "effort"}}
    trials = [
        {"name": "bag", "source": "log", "path": f"ex/grnn.{fmt}", "bag": dh},
        {"name": "csv", "source": "log", "path": "ex/grnn.csv"},
    ]
    cfg = tmp_path / "ingest.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {"experiment": "ingest", "defaults": {"controller": {"kind": "grnn"}}, "trials": trials}
        )
    )
    res = r.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    a = json.loads((sim_run / "grnn" / "metrics.json").read_text())
    out = tmp_path / "runs" / "ingest"
    b = json.loads((out / "bag" / "metrics.json").read_text())
    c = json.loads((out / "csv" / "metrics.json").read_text())
    assert b["log"]["derived"] == [] and b["log"]["format"] == "bag"
    floats = [
        x for x in a
        if isinstance(a[x], float) and x not in ("T", "Ts") and not x.startswith("w_norm")
    ]  # fmt: skip
    assert floats and all(a[x] == b[x] == c[x] for x in floats), [x for x in floats if a[x] != b[x]]
    sa = pd.read_parquet(sim_run / "grnn" / "series.parquet")
    sb = pd.read_parquet(out / "bag" / "series.parquet")
    # stamps are integer ns: t = ns / 1e9 is the float nearest k Ts, which the simulation's
    # k * Ts may miss by an ulp (the metrics above still agree to the last bit)
    assert np.allclose(sa["t"], sb["t"], rtol=1e-15, atol=1e-18)
    # the weights and the true mismatch delta (only a simulation knows it) are not in a log
    skip = ("t", "delta1", "delta2")
    cols = [col for col in sa.columns if not col.startswith("w_norm") and col not in skip]
    pd.testing.assert_frame_equal(sa[cols], sb[cols], check_exact=True)


def test_bag_section_left_out_of_the_hash_when_unset(tmp_path):
    plain = LogTrialConfig(name="x", source="log", path=str(tmp_path / "a.csv"))
    assert "bag" not in plain.model_dump()
    with_bag = plain.model_copy(update={"bag": BagMapping()})
    assert "bag" in with_bag.model_dump() and with_bag.config_hash() != plain.config_hash()


def test_joints_matched_by_name_not_position(tmp_path):
    topics = good_topics()
    swapped = [
        (
            ns,
            joint_state(ns, ("joint2", "joint1"), m.position[::-1].copy(), m.velocity[::-1].copy()),
        )
        for ns, m in topics["/joint_states"]
    ]
    a = bags.read_bag(write_bag(tmp_path / "a", topics))
    b = bags.read_bag(write_bag(tmp_path / "b", {**topics, "/joint_states": swapped}))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq)
    assert len(a.t) == 50 and math.isclose(a.dt, 0.01) and a.t0 == 1.0


def test_sqlite3_storage_and_receive_time(tmp_path):
    topics = good_topics()
    a = bags.read_bag(write_bag(tmp_path / "a", topics, StoragePlugin.SQLITE3))
    b = bags.read_bag(tmp_path / "a", BagMapping(time="receive"))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)


def test_different_rates_linear_and_zoh_command(tmp_path):
    """A 50 Hz command on a 100 Hz state: refused, or held (zoh) under resample: linear."""
    topics = good_topics()
    slow = [(ns, joint_state(ns, effort=[float(k), -float(k)])) for k, (ns, _) in
            enumerate(topics["/joint_commands"][::2])]  # fmt: skip
    path = write_bag(tmp_path / "a", {**topics, "/joint_commands": slow})
    with pytest.raises(logs.LogError, match="'/joint_commands' .* is not stamped like"):
        bags.read_bag(path)
    d = bags.read_bag(path, resample="linear")
    assert d.u[:6, 0].tolist() == [0, 0, 1, 1, 2, 2], "zero-order hold"
    lin = bags.read_bag(path, BagMapping(command_hold="linear"), resample="linear")
    assert lin.u[:3, 0].tolist() == [0, 0.5, 1]


def bad_bags(tmp: Path) -> dict[str, tuple[Path, dict, list[str]]]:
    """name -> (bag, bag mapping, fragments the error must contain)."""
    g = good_topics()
    st = g["/joint_states"]
    f64 = "std_msgs/msg/Float64MultiArray"
    arr = TS.types[f64](layout=TS.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                        data=np.zeros(2))  # fmt: skip
    back = [*st[:10], (st[10][0], joint_state(st[8][0], position=[0.2, 1.1], velocity=[0, 0])),
            *st[11:]]  # fmt: skip
    dup = [*st[:10], (st[10][0], joint_state(st[9][0], position=[0.2, 1.1], velocity=[0, 0])),
           *st[11:]]  # fmt: skip
    short = [(ns, joint_state(ns, position=m.position, velocity=m.velocity[:1])) for ns, m in st]
    cases = {
        "missing_topic": ({k: v for k, v in g.items() if k != "/reference"}, {},
                          ["no topic '/reference' in the bag", "/joint_commands"]),
        "wrong_type": ({**g, "/reference": (f64, [(ns, arr) for ns, _ in st])}, {},
                       ["topic '/reference' has message type", JS]),
        "joint_name": (good_topics(names=("shoulder", "elbow")), {},
                       ["joint 'joint1' is not in JointState.name", "'shoulder'"]),
        "stamps_back": ({**g, "/joint_states": back}, {},
                        ["message 11 of topic '/joint_states'", "header stamp goes back"]),
        "stamps_dup": ({**g, "/joint_states": dup}, {},
                       ["message 11 of topic '/joint_states'", "header stamp repeats"]),
        "field_length": ({**g, "/joint_states": short}, {},
                         ["field 'velocity' has 1 values for 2 names"]),
        "empty_window": (g, {"window": [100, 200]},
                         ["no messages on topic", "in bag.window [100.0, 200.0] s"]),
        "offset_late": (g, {"reference": {"trajectory": JOINT_8, "offset": 100}},
                        ["bag.reference.offset = 100 s leaves 0 samples of '/joint_states'",
                         "spans 0 to 0.49 s"]),
    }  # fmt: skip
    out = {}
    for name, (topics, mapping, frags) in cases.items():
        out[name] = (write_bag(tmp / name, topics), mapping, frags)
    good = write_bag(tmp / "src", g)
    trunc = tmp / "truncated.mcap"
    data = next(good.glob("*.mcap")).read_bytes()
    trunc.write_bytes(data[: len(data) // 2])
    out["truncated"] = (trunc, {}, ["not a readable bag"])
    corrupt = tmp / "corrupt.db3"
    corrupt.write_bytes(b"SQLite format 3\x00" + b"\x13" * 3000)
    out["corrupt"] = (corrupt, {}, ["not a readable bag"])
    return out


@pytest.fixture(scope="module")
def bad(tmp_path_factory):
    return bad_bags(tmp_path_factory.mktemp("bad"))


@pytest.fixture()
def stored(tmp_path):
    """An experiment already stored from a good bag; returns (out, good trial, bytes)."""
    good = {"name": "good", "source": "log", "path": str(write_bag(tmp_path / "g", good_topics()))}
    cfg = tmp_path / "exp.yaml"
    cfg.write_text(yaml.safe_dump({"experiment": "bags", "trials": [good]}))
    out = tmp_path / "runs"
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 0, res.output
    files = sorted(p for p in out.rglob("*") if p.is_file())
    return out, good, {p: p.read_bytes() for p in files}


CASES = ("missing_topic", "wrong_type", "joint_name", "stamps_back", "stamps_dup",
         "field_length", "empty_window", "offset_late", "truncated", "corrupt")  # fmt: skip


@pytest.mark.parametrize("name", CASES)
def test_bad_bag_one_line_error_exit_2_nothing_touched(name, bad, stored, tmp_path):
    out, good, before = stored
    path, mapping, frags = bad[name]
    trial = {"name": "bad", "source": "log", "path": str(path), "format": "bag", "bag": mapping}
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"experiment": "bags", "trials": [good, trial]}))
    res = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out), "--fresh"])
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert str(path) in err and "Traceback" not in res.output
    for frag in frags:
        assert frag in err, (frag, err)
    after = sorted(p for p in out.rglob("*") if p.is_file())
    assert after == sorted(before), "files were added or removed"
    assert all(p.read_bytes() == before[p] for p in after), "a stored file changed"


def test_observe_accepts_a_bag(sim_run, tmp_path):
    r = CliRunner()
    res = r.invoke(app, ["export", str(sim_run), "-f", "mcap", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    res = r.invoke(app, ["observe", str(tmp_path / "grnn.mcap"), "--run", str(sim_run)])
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    assert summ["trial"] == "grnn"
    # issue 25.7: the bag's /delta_hat (export writes it) is read, so the replay is compared
    # with the logged estimate, as for a CSV: the same observer, the same samples, ~0
    assert "rms_logged_delta_hat" in summ and max(summ["rms_difference"]) < 1e-9
    assert summ["rms_logged_delta_hat"] == pytest.approx(summ["rms_delta_hat"], rel=1e-9)
    # a bag: mapping given without delta_hat leaves it out, as documented
    d = bags.read_bag(tmp_path / "grnn.mcap")
    assert d.delta_hat is not None
    no_dh = bags.read_bag(tmp_path / "grnn.mcap", BagMapping())
    assert no_dh.delta_hat is None and np.array_equal(no_dh.q, d.q)


def test_sample_bag_and_its_twin(tmp_path):
    """The committed sample bag (simulated) gives the metrics of its CSV twin."""
    exp = load_experiment(EXAMPLES / "hardware-vs-sim-bag.yaml")
    bag_cfg = next(t for t in exp.trials if t.source == "log")
    d = logs.read_trial_log(bag_cfg)
    csv = logs.read_log(EXAMPLES / "sample.csv")
    assert np.array_equal(d.q, csv.q) and np.array_equal(d.u, csv.u)
    # the values are bit-identical; t = ns / 1e9 may differ from the CSV's t by an ulp
    assert np.allclose(d.t, csv.t, rtol=1e-15, atol=1e-18)
    ref = logs.trial_metrics(bag_cfg, csv)
    assert d.metrics is not None and d.metrics.keys() == ref.keys()
    for k, v in ref.items():
        assert math.isclose(d.metrics[k], v, rel_tol=1e-12), k


def test_ros1_bag(tmp_path):
    from rosbags.rosbag1 import Writer as Writer1

    ts1 = get_typestore(Stores.ROS1_NOETIC)
    T = ts1.types
    path = tmp_path / "run.bag"
    with Writer1(path) as w:
        conns = {tp: w.add_connection(tp, JS, typestore=ts1) for tp in good_topics()}
        for tp, msgs in good_topics().items():
            for ns, m in msgs:
                hdr = T["std_msgs/msg/Header"](seq=0, stamp=m.header.stamp, frame_id="")
                m1 = T[JS](header=hdr, name=m.name, position=m.position,
                           velocity=m.velocity, effort=m.effort)  # fmt: skip
                w.write(conns[tp], ns, ts1.serialize_ros1(m1, JS))
    a = bags.read_bag(path)
    b = bags.read_bag(write_bag(tmp_path / "ros2", good_topics()))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.u, b.u) and np.array_equal(a.t, b.t)


def test_bag_section_on_a_csv_is_refused(tmp_path):
    csv = tmp_path / "a.csv"
    csv.write_text("t,q1,q2,q1_ref,q2_ref,u1,u2\n0,0,0,0,0,0,0\n")
    with pytest.raises(logs.LogError, match="has a bag: section but this is not a ROS bag"):
        logs.read_log(csv, bag=BagMapping())


def test_reference_from_the_trajectory_with_an_offset(sim_run, tmp_path):
    """A bag without /reference: q_ref from the trial's trajectory, started 0.5 s in."""
    from scararepro.config import JointLissajous
    from scararepro.core.trajectories import reference

    r = CliRunner().invoke(app, ["export", str(sim_run), "-f", "mcap", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    trj = JointLissajous()
    full = bags.read_bag(tmp_path / "grnn.mcap")
    m = BagMapping(reference={"trajectory": trj.model_dump(), "offset": 0.0})
    d = bags.read_bag(tmp_path / "grnn.mcap", m)
    q_ref, dq_ref, _ = reference(trj, full.t)
    assert np.allclose(d.q_ref, full.q_ref, atol=1e-12) and np.array_equal(d.q_ref, q_ref)
    late = bags.read_bag(
        tmp_path / "grnn.mcap",
        m.model_copy(update={"reference": m.reference.model_copy(update={"offset": 0.5})}),
    )
    assert len(late.t) == 501 and "before bag.reference.offset" in late.warnings[0]
    assert np.array_equal(late.q_ref, reference(trj, late.t)[0])
    assert np.array_equal(late.u, full.u[500:]) and np.array_equal(late.q, full.q[500:])
    with pytest.raises(ValueError, match="either reference"):
        BagMapping(
            reference={"trajectory": trj.model_dump()}, q_ref={"topic": "/r", "field": "position"}
        )
