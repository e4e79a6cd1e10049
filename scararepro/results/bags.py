"""ROS bags as logged trials: read a bag into log columns, and write a stored trial as one.

Reading and writing go through the pure-Python ``rosbags`` library (the optional extra
``scararepro[ros]``): rosbag2 folders (sqlite3 or MCAP storage), bare ``.mcap`` and ``.db3``
files, and ROS 1 ``.bag`` files. Every signal is a field of a ``sensor_msgs/msg/JointState``
topic, joints picked by name (:class:`scararepro.config.BagMapping`, docs/logs.md).

:func:`read_bag` streams the messages of the mapped topics into compact arrays (bounded
memory: :data:`BYTES_PER_MESSAGE`), aligns the topics onto the ``q`` topic's samples and
hands the columns to :func:`scararepro.results.logdata.from_columns`, the validation every CSV
log goes through. Every problem is a one-line :class:`~scararepro.results.logdata.LogError`
naming the bag, the topic or field, and what was expected.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from scararepro.config import BagMapping, BagSignal
from scararepro.digest import path_sha256
from scararepro.results.logdata import (
    MAX_ROWS,
    MIN_ROWS,
    LogData,
    LogError,
    first_not_increasing,
    from_columns,
)

#: The message type of every mapped topic.
JOINT_STATE = "sensor_msgs/msg/JointState"
#: File suffixes read as bags (a folder with ``metadata.yaml`` is a rosbag2 bag too).
BAG_SUFFIXES = (".mcap", ".db3", ".bag")
#: Bytes kept per message of a mapped topic: an int64 time + two float64 per signal
#: (at most 3 signals per topic: 8 + 3 x 16 = 56 B); with :data:`MAX_ROWS` messages per
#: topic at most, a bag's arrays never exceed ``topics x 56 B x MAX_ROWS``.
BYTES_PER_MESSAGE = 56
#: The signals in log-column order: mapping attribute -> (column 1, column 2).
SIGNALS = {
    "q": ("q1", "q2"),
    "dq": ("dq1", "dq2"),
    "u": ("u1", "u2"),
    "q_ref": ("q1_ref", "q2_ref"),
    "dq_ref": ("dq1_ref", "dq2_ref"),
    "delta_hat": ("delta_hat1", "delta_hat2"),
}
#: Topics :func:`write_bag` writes (the defaults of BagMapping, plus delta_hat).
DELTA_HAT = BagSignal(topic="/delta_hat", field="effort")


def is_bag(path: Path) -> bool:
    """Whether ``path`` looks like a bag: a rosbag2 folder or a bag file suffix."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in BAG_SUFFIXES


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _rosbags():
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise LogError(
            "reading or writing ROS bags needs the optional rosbags library: "
            "pip install 'scararepro[ros]'"
        ) from None


@dataclass
class _Topic:
    """What is kept of one topic's messages while streaming."""

    name: str
    fields: list[str]
    t: array = field(default_factory=lambda: array("q"))
    v: dict[str, tuple[array, array]] = field(default_factory=dict)
    idx: dict[tuple, tuple[int, int]] = field(default_factory=dict)
    #: field -> the mapping's signals read from it (for messages)
    signals: dict[str, list[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.v = {f: (array("d"), array("d")) for f in self.fields}


def _joint_index(path: Path, top: _Topic, names, joints, k: int) -> tuple[int, int]:
    key = tuple(names)
    got = top.idx.get(key)
    if got is None:
        for j in joints:
            if j not in key:
                raise LogError(
                    f"{path}: message {k} of topic {top.name!r}: joint {j!r} is not in "
                    f"JointState.name {list(key)!r}; expected the names in bag.joints"
                )
            if key.count(j) > 1:
                raise LogError(
                    f"{path}: message {k} of topic {top.name!r}: joint {j!r} is listed "
                    f"{key.count(j)} times in JointState.name {list(key)!r}; expected each "
                    "joint once"
                )
        got = top.idx[key] = (key.index(joints[0]), key.index(joints[1]))
    return got


def read_bag(
    path: Path,
    mapping: BagMapping | None = None,
    *,
    angle: str = "rad",
    resample: str = "refuse",
    unit_check: str = "warn",
) -> LogData:
    """Read a bag through ``mapping`` and validate it as a log (docs/logs.md).

    Parameters
    ----------
    path : rosbag2 folder, ``.mcap``, ``.db3`` or ROS 1 ``.bag`` file.
    mapping : topics, fields, joint names, time base; None: the layout export writes,
        with its ``/delta_hat`` topic read when the bag has it (``scararepro observe`` then
        compares the replayed estimate with the logged one).
    angle : unit of positions and velocities, ``"rad"`` or ``"deg"`` (per second).
    resample : ``"refuse"`` topics whose stamps differ from the ``q`` topic's and an
        irregular ``q`` topic, or align them ``"linear"``-ly (``u`` by ``command_hold``).
    unit_check : as for :func:`scararepro.results.logs.read_log`.

    Returns
    -------
    LogData, validated by :func:`scararepro.results.logdata.from_columns`.

    Raises
    ------
    LogError
        One line naming the bag, the topic or field, and what was expected.
    """
    _rosbags()
    from rosbags.highlevel import AnyReader

    path = Path(path)
    m = mapping or BagMapping()
    if not path.exists():
        raise LogError(f"{path}: bag does not exist")
    try:
        reader = AnyReader([path], default_typestore=_typestore())
        reader.open()
    except LogError:
        raise
    except Exception as exc:  # rosbags raises several types for damaged bags
        raise LogError(f"{path}: not a readable bag ({_why(exc)})") from None
    if mapping is None and any(  # export's layout: its /delta_hat is read when it is there
        c.topic == DELTA_HAT.topic and c.msgtype == JOINT_STATE for c in reader.connections
    ):
        m = m.model_copy(update={"delta_hat": DELTA_HAT})
    skip = ("q_ref", "dq_ref") if m.reference is not None else ()
    used = {k: getattr(m, k) for k in SIGNALS if getattr(m, k) is not None and k not in skip}
    topics: dict[str, _Topic] = {}
    for key, sig in used.items():
        top = topics.setdefault(sig.topic, _Topic(sig.topic, []))
        if sig.field not in top.fields:
            top.fields.append(sig.field)
            top.v[sig.field] = (array("d"), array("d"))
        top.signals.setdefault(sig.field, []).append(key)
    try:
        conns = _connections(path, reader, topics)
        start = stop = None
        if m.window is not None:
            start = reader.start_time + round(m.window[0] * 1e9)
            stop = reader.start_time + round(m.window[1] * 1e9)
        try:
            _stream(path, reader, conns, topics, m, start, stop)
        except LogError:
            raise
        except Exception as exc:
            raise LogError(f"{path}: not a readable bag ({_why(exc)})") from None
    finally:
        reader.close()
    return _columns(path, m, used, topics, angle, resample, unit_check)


def _why(exc: Exception) -> str:
    text = " ".join(str(exc).split())[:160]
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _connections(path: Path, reader, topics: dict[str, _Topic]) -> list:
    have = {c.topic: c for c in reader.connections}
    for name in topics:
        c = have.get(name)
        if c is None:
            found = ", ".join(sorted(have)) or "none"
            raise LogError(f"{path}: no topic {name!r} in the bag (topics: {found})")
        if c.msgtype != JOINT_STATE:
            raise LogError(
                f"{path}: topic {name!r} has message type {c.msgtype!r}; expected {JOINT_STATE}"
            )
    return [c for c in reader.connections if c.topic in topics]


def _stream(path, reader, conns, topics, m: BagMapping, start, stop) -> None:
    """Append each message's time and joint values to its topic's arrays."""
    for conn, stamp, raw in reader.messages(connections=conns, start=start, stop=stop):
        top = topics[conn.topic]
        k = len(top.t) + 1
        if k > MAX_ROWS:
            raise LogError(
                f"{path}: topic {top.name!r} has more than {MAX_ROWS:,} messages "
                "(set bag.window, or split the bag into several trials)"
            )
        msg = reader.deserialize(raw, conn.msgtype)
        if m.time == "header":
            st = msg.header.stamp
            stamp = int(st.sec) * 1_000_000_000 + int(st.nanosec)
        i, j = _joint_index(path, top, msg.name, m.joints, k)
        for f in top.fields:
            vals = getattr(msg, f)
            if len(vals) != len(msg.name):
                raise LogError(
                    f"{path}: message {k} of topic {top.name!r}: field {f!r} has "
                    f"{len(vals)} values for {len(msg.name)} names; expected one per joint"
                    + (_empty_hint(top.signals[f]) if len(vals) == 0 else "")
                )
            a1, a2 = top.v[f]
            a1.append(float(vals[i]))
            a2.append(float(vals[j]))
        top.t.append(stamp)


#: What to set when a signal's field is empty (ROS allows an empty velocity or effort).
_IF_EMPTY = {
    "dq": "bag.dq: null derives dq from q",
    "dq_ref": "bag.dq_ref: null derives dq_ref from q_ref",
    "delta_hat": "bag.delta_hat: null leaves delta_hat out",
    "q_ref": "bag.reference gives q_ref, dq_ref from the trajectory",
}


def _empty_hint(signals: list[str]) -> str:
    """The hint for an empty field (ROS's "not measured") read as ``signals``: the setting
    that does without it, or "" when the signal is required (q, u)."""
    fixes = [_IF_EMPTY[k] for k in signals if k in _IF_EMPTY]
    if not fixes:
        return ""
    return " (an empty field, which ROS allows when a value is not measured: " + (
        "; ".join(fixes) + ")"
    )


def _span(t_ns: np.ndarray, ns0: int) -> str:
    return f"{(int(t_ns[0]) - ns0) / 1e9:.6g} to {(int(t_ns[-1]) - ns0) / 1e9:.6g} s"


def _no_overlap(path, m: BagMapping, topics, ns0: int, kept: int) -> LogError:
    """The error for topics that share fewer than MIN_ROWS samples under resample: linear,
    with each topic's time span."""
    spans = ", ".join(
        f"{name!r} {_span(np.frombuffer(top.t, dtype=np.int64), ns0)}"
        for name, top in topics.items()
    )
    what = "do not overlap in time" if kept == 0 else f"overlap in only {kept} samples"
    return LogError(
        f"{path}: the topics {what} (spans after the first {m.q.topic!r} message, "
        f"{m.time} stamps: {spans}); expected topics recorded over the same time "
        f"(resample: linear keeps the {m.q.topic!r} samples inside every topic's span, at "
        f"least {MIN_ROWS})"
    )


def _columns(path, m: BagMapping, used, topics, angle, resample, unit_check) -> LogData:
    """Align every topic onto the ``q`` topic's samples; validate as a log."""
    base = topics[m.q.topic]
    for name, top in topics.items():
        if len(top.t) == 0:
            span = f" in bag.window {list(m.window)} s" if m.window is not None else ""
            raise LogError(f"{path}: no messages on topic {name!r}{span}; expected some")
    for name, top in topics.items():  # np.interp and the stamp comparison need this
        hit = first_not_increasing(np.frombuffer(top.t, dtype=np.int64))
        if hit is not None:
            k, how = hit
            raise LogError(
                f"{path}: message {k + 1} of topic {name!r}: {m.time} stamp {how} the one "
                "before; expected strictly increasing stamps"
            )
    t_ns = np.frombuffer(base.t, dtype=np.int64)
    ns0 = int(t_ns[0])
    t = (t_ns - ns0) / 1e9
    keep = np.ones(len(t), dtype=bool)
    warnings: list[str] = []
    aligned: dict[str, np.ndarray] = {}
    for name, top in topics.items():
        if top is base:
            continue
        tt = (np.frombuffer(top.t, dtype=np.int64) - ns0) / 1e9
        if resample != "linear":
            if len(tt) != len(t) or not np.array_equal(tt, t):
                n = min(len(tt), len(t))
                diff = np.flatnonzero(tt[:n] != t[:n])
                k = int(diff[0]) + 1 if diff.size else n + 1
                raise LogError(
                    f"{path}: topic {name!r} ({len(tt):,} messages) is not stamped like "
                    f"{m.q.topic!r} ({len(t):,} messages), from message {k}; expected the same "
                    "stamps, or set resample: linear"
                )
            aligned[name] = np.arange(len(t))
            continue
        keep &= (t >= tt[0]) & (t <= tt[-1])
        aligned[name] = tt
    if keep.sum() < MIN_ROWS <= len(t) and resample == "linear":
        raise _no_overlap(path, m, topics, ns0, int(keep.sum()))
    if m.reference is not None:
        keep &= t >= m.reference.offset
        if keep.sum() < MIN_ROWS <= len(t):
            raise LogError(
                f"{path}: bag.reference.offset = {m.reference.offset:g} s leaves "
                f"{int(keep.sum())} samples of {m.q.topic!r} (which spans "
                f"{_span(t_ns, ns0)} after its first message); expected an offset inside "
                f"the recording, with at least {MIN_ROWS} samples after it"
            )
    if not keep.all():
        dropped = int((~keep).sum())
        span = "the other topics' span" + (" or before bag.reference.offset" if m.reference else "")
        warnings.append(f"{path}: {dropped:,} samples of {m.q.topic!r} outside {span} are left out")
    first = int(np.argmax(keep)) if keep.any() else 0
    cols: dict[str, np.ndarray] = {"t": t[keep]}
    for key, sig in used.items():
        top = topics[sig.topic]
        c1, c2 = SIGNALS[key]
        for col, arr in zip((c1, c2), top.v[sig.field], strict=True):
            v = np.frombuffer(arr, dtype=np.float64)
            if top is base:
                cols[col] = v[keep]
            elif resample != "linear":  # same stamps as the q topic
                cols[col] = v[keep]
            elif key == "u" and m.command_hold == "zoh":
                tt = aligned[sig.topic]
                cols[col] = v[np.searchsorted(tt, t[keep], side="right") - 1]
            else:
                cols[col] = np.interp(t[keep], aligned[sig.topic], v)
    if m.reference is not None:
        from scararepro.core.trajectories import reference

        q_ref, dq_ref, _ = reference(m.reference.trajectory, cols["t"] - m.reference.offset)
        if angle == "deg":  # in the log's unit, converted with the other angles
            q_ref, dq_ref = np.rad2deg(q_ref), np.rad2deg(dq_ref)
        cols |= {"q1_ref": q_ref[:, 0], "q2_ref": q_ref[:, 1]}
        cols |= {"dq1_ref": dq_ref[:, 0], "dq2_ref": dq_ref[:, 1]}
    order = [c for pair in SIGNALS.values() for c in pair if c in cols]
    a = {"t": cols["t"], **{c: cols[c] for c in order}}

    def where(i: int) -> str:
        return f"message {first + i + 1} of topic {m.q.topic!r}"

    data = from_columns(
        path, "bag", a, where=where, angle=angle, time="s", resample=resample,
        unit_check=unit_check, warnings=warnings, sha256=path_sha256(path),
    )  # fmt: skip
    data.t0 = ns0 / 1e9 + data.t0
    return data


# --------------------------------------------------------------------------- writing
def write_bag(df: pd.DataFrame, path: Path, fmt: str, header: list[str]) -> None:
    """Write a log-format frame as a bag: ``fmt`` ``"mcap"`` (one ``.mcap`` file) or
    ``"rosbag2"`` (a folder, sqlite3 storage), with the topics of :class:`BagMapping`'s
    defaults (and ``/delta_hat`` when logged). Stamps (header and receive) are ``t`` in ns.

    The bag is written beside ``path`` and moved into place, so a reader never sees half
    of it; an existing bag at ``path`` is replaced.
    """
    _rosbags()
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    ts = _typestore()
    JointState = ts.types[JOINT_STATE]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    m = BagMapping()
    names = list(m.joints)
    plan: dict[str, dict[str, tuple[str, str]]] = {}
    for key, sig in [(k, getattr(m, k)) for k in SIGNALS] + [("delta_hat", DELTA_HAT)]:
        c1, c2 = SIGNALS[key]
        if sig is not None and c1 in df:
            plan.setdefault(sig.topic, {})[sig.field] = (c1, c2)
    stamps = np.round(df["t"].to_numpy(dtype=np.float64) * 1e9).astype(np.int64)
    values = {c: df[c].to_numpy(dtype=np.float64) for c in df.columns}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        bag = tmp / "bag"
        w = Writer(bag, version=9, storage_plugin=plugin)
        if fmt == "mcap":  # zstd-compressed MCAP chunks, about 1/3 of the size
            w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        with w:
            w.set_custom_data("scararepro", "\n".join(header))
            conns = {tp: w.add_connection(tp, JOINT_STATE, typestore=ts) for tp in plan}
            empty = np.empty(0, dtype=np.float64)
            for k, ns in enumerate(stamps):
                stamp = Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))
                for tp, fields in plan.items():
                    arrs = {
                        f: np.array([values[fields[f][0]][k], values[fields[f][1]][k]])
                        if f in fields
                        else empty
                        for f in ("position", "velocity", "effort")
                    }
                    msg = JointState(header=Header(stamp=stamp, frame_id=""), name=names, **arrs)
                    w.write(conns[tp], int(ns), ts.serialize_cdr(msg, JOINT_STATE))
        src = next(bag.glob("*.mcap")) if fmt == "mcap" else bag
        old = None
        if path.exists():
            old = tmp / "old"
            os.replace(path, old)
        os.replace(src, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
