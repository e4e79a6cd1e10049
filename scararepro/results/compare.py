"""Paired comparison of stored runs: ``scararepro compare A B [C ...]``.

Each folder is one stored experiment (``scararepro run``, with or without ``--tag``) or one
sweep (``scararepro sweep``). Every other folder is compared with the first, the baseline.
Units of analysis:

* an experiment: the **trial**, paired by trial name (one value per side, so a difference
  and a ratio without interval);
* a sweep: the **replicate**, paired by point (variant and swept values, :func:`point_key`)
  and replicate number (the same seed on both sides); per point, the mean paired
  difference ``B - A`` and the mean per-pair ratio ``B / A`` with 95 % t-intervals over
  the pairs
  (:func:`scararepro.core.stats.paired_test`).

A pair in which either side did not finish (status not ``ok``) is left out of the metrics
(a truncated integral is not comparable) and named in the row's status. Error metrics
are put in the baseline's unit when a side stored another (deg <-> rad).

The config differences come from the manifests: the resolved config of each paired trial
(every key whose value differs, ``name`` aside), the ``--set`` overrides and the tag of
each side, and the versions of the libraries that computed them. Reads only; the folders
are read under their shared lock (:func:`scararepro.results.storage.results_lock`).

Examples
--------
>>> d = MetricDiff.of("IAE", "deg·s", [2.0], [3.0])
>>> d.diff, d.ratio, d.diff_low
(1.0, 1.5, None)
>>> d = MetricDiff.of("IAE", "deg·s", [1.0, 2.0, 3.0], [2.0, 4.0, 6.0])
>>> d.diff, d.ratio, round(d.diff_low, 4), d.ratio_low
(2.0, 2.0, -0.4841, 2.0)
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scararepro.results.runner import flatten
from scararepro.results.storage import (
    MANIFEST,
    ResultsError,
    read_manifest,
    read_metrics,
    results_lock,
    trial_dirs,
)

#: Metrics compared unless ``--metric`` names others, with their unit (``{u}``: the
#: trial's error unit, deg or rad; see :func:`scararepro.core.metrics.compute`).
DEFAULT_METRICS = (
    "IAE", "ITAE", "e_norm_max", "max_abs_e1", "max_abs_e2", "chatter_pct_u1", "chatter_pct_u2",
)  # fmt: skip
#: Units of the metrics of :func:`scararepro.core.metrics.compute`; ``{u}`` is the error unit.
METRIC_UNITS = {
    "IAE": "{u}·s", "ITAE": "{u}·s²", "IAE_1": "{u}·s", "IAE_2": "{u}·s",
    "e_norm_max": "{u}", "e_norm_mean": "{u}", "max_abs_e1": "{u}", "max_abs_e2": "{u}",
    "rms_e1": "{u}", "rms_e2": "{u}", "chatter_pct_u1": "%", "chatter_pct_u2": "%",
    "ITAE_over_IAE": "s", "duration": "s", "u1_max_abs": "normalised command",
    "u2_max_abs": "normalised command", "tv_u1_per_s": "normalised command/s",
    "tv_u2_per_s": "normalised command/s", "u_sq_integral": "normalised command²·s",
}  # fmt: skip
#: Level of the intervals of a sweep comparison.
LEVEL = 0.95
_TO_RAD = {"rad": 1.0, "deg": math.pi / 180.0}
#: Keys of a resolved config that name a trial rather than configure it.
_NOT_CONFIG = {"name"}


class CompareError(ResultsError):
    """Folders that cannot be compared. ``str()`` is one line naming the folder."""


def metric_unit(metric: str, units: str) -> str:
    """The unit of ``metric`` for errors in ``units``; ``""`` when not known.

    >>> metric_unit("ITAE", "deg"), metric_unit("chatter_pct_u1", "rad"), metric_unit("x", "deg")
    ('deg·s²', '%', '')
    """
    return METRIC_UNITS.get(metric, "").replace("{u}", units)


def _unit_scale(metric: str, stored: str, wanted: str) -> float:
    """Factor taking ``metric`` stored with errors in ``stored`` to ``wanted``."""
    if stored == wanted or "{u}" not in METRIC_UNITS.get(metric, ""):
        return 1.0
    return _TO_RAD[stored] / _TO_RAD[wanted]


# --------------------------------------------------------------------------- reading
@dataclass
class Unit:
    """One trial of a run (a sweep: one replicate), as the comparison reads it."""

    metrics: dict
    config: dict | None = None
    dir: Path | None = None  # the trial folder holding series.parquet, if stored


@dataclass
class RunData:
    """One compared folder: its manifest and its trials, by pairing key and replicate.

    ``units[key][replicate]``; an experiment's trials all have replicate 0.
    """

    path: Path
    kind: str  # "experiment" | "sweep"
    manifest: dict
    units: dict[str, dict[int, Unit]] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The folder's name (``exp2-saturations@delay2ms``)."""
        return self.path.name

    @property
    def tag(self) -> str | None:
        return self.manifest.get("tag")

    def first(self, key: str) -> Unit:
        reps = self.units[key]
        return reps[min(reps)]


def _configs(man: dict) -> dict[str, dict]:
    return {str(c.get("name")): c for c in man.get("resolved_config") or [] if isinstance(c, dict)}


def load_run(path: Path) -> RunData:
    """Read one stored experiment or sweep folder (under its shared lock).

    Raises :class:`CompareError` naming the folder when it is not a stored run.
    """
    path = Path(path)
    if not (path / MANIFEST).is_file():
        if not path.is_dir():
            raise CompareError(f"{path}: no such folder")
        inner = sorted(p.name for p in path.iterdir() if (p / MANIFEST).is_file())
        hint = f"; it holds the runs {', '.join(inner)}: name one" if inner else ""
        raise CompareError(f"{path}: not a stored run (no {MANIFEST}){hint}")
    with results_lock(path, shared=True):
        man = read_manifest(path)
        if man.get("kind") == "sweep":
            return _load_sweep(path, man)
        return _load_experiment(path, man)


def _load_experiment(path: Path, man: dict) -> RunData:
    run = RunData(path, "experiment", man)
    configs = _configs(man)
    for name, tdir in trial_dirs(path, man):
        run.units[name] = {0: Unit(read_metrics(tdir), configs.get(name), tdir)}
    return run


def _load_sweep(path: Path, man: dict) -> RunData:
    import pandas as pd

    table = path / str(man.get("table") or "sweep.parquet")
    try:
        df = pd.read_parquet(table)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise CompareError(f"{table}: cannot be read ({type(exc).__name__})") from None
    for col in ("trial", "variant", "replicate", "status"):
        if col not in df.columns:
            raise CompareError(f"{table}: missing column {col!r}")
    run = RunData(path, "sweep", man)
    configs = _configs(man)
    swept = [k for k in (man.get("sweep") or {}).get("swept_keys") or [] if k in df.columns]
    for row in df.to_dict(orient="records"):
        rec = {k: v for k, v in row.items() if not _missing(v)}
        key = point_key(str(row["variant"]), {k: row[k] for k in swept})
        rep = 0 if _missing(row["replicate"]) else int(row["replicate"])
        run.units.setdefault(key, {})[rep] = Unit(rec, configs.get(row["trial"]))
    return run


def point_key(variant: str, point: dict[str, Any]) -> str:
    """The pairing key of a sweep's point: its variant and swept values.

    >>> point_key("grnn", {"controller.gains.b2": 5.0, "saturation.kind": "sat"})
    'grnn [controller.gains.b2=5, saturation.kind=sat]'
    >>> point_key("grnn", {})
    'grnn'
    """
    if not point:
        return variant
    vals = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items())
    return f"{variant} [{vals}]"


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


# --------------------------------------------------------------------------- comparing
@dataclass(frozen=True)
class MetricDiff:
    """One metric of one paired trial (or variant): ``A``, ``B``, ``B - A`` and ``B / A``.

    With one pair the interval bounds are None; with several they are the 95 %
    t-intervals over the pairs of the mean difference and of the mean per-pair ratio (the
    ratio is None where ``A <= 0`` in any pair). Values are in ``unit``.
    """

    metric: str
    unit: str
    n: int
    a: float
    b: float
    diff: float
    ratio: float | None
    diff_low: float | None = None
    diff_high: float | None = None
    ratio_low: float | None = None
    ratio_high: float | None = None

    @classmethod
    def of(cls, metric: str, unit: str, a: Sequence[float], b: Sequence[float]) -> MetricDiff:
        """From the aligned values of the pairs (same length, at least one)."""
        from scararepro.core.stats import mean_ci

        x, y = np.asarray(a, float), np.asarray(b, float)
        n = int(x.size)
        ratio = y / x if np.all(x > 0) else None
        if n == 1:
            r = None if ratio is None else float(ratio[0])
            return cls(metric, unit, 1, float(x[0]), float(y[0]), float(y[0] - x[0]), r)
        d = mean_ci(y - x, LEVEL)
        rc = mean_ci(ratio, LEVEL) if ratio is not None else None
        return cls(
            metric, unit, n, float(x.mean()), float(y.mean()), d.mean,
            None if rc is None else rc.mean, d.low, d.high,
            None if rc is None else rc.low, None if rc is None else rc.high,
        )  # fmt: skip


@dataclass(frozen=True)
class Change:
    """A config key (or library) whose value differs: ``A`` -> ``B`` (None: absent)."""

    key: str
    a: Any
    b: Any


@dataclass(frozen=True)
class Row:
    """One paired trial (experiment) or variant (sweep) of a comparison."""

    key: str
    status: str  # "ok", or which side did not finish
    n_a: int
    n_b: int
    metrics: list[MetricDiff]
    changes: list[Change]  # config keys that differ for this trial


@dataclass(frozen=True)
class Pairing:
    """Run ``b`` against the baseline ``a``."""

    a: RunData
    b: RunData
    rows: list[Row]
    only_a: list[str]
    only_b: list[str]
    #: Config keys that differ in the same way in every paired trial.
    common: list[Change]
    overrides: tuple[list[str], list[str]]
    versions: list[Change]

    def as_json(self) -> dict[str, Any]:
        def run(r: RunData) -> dict[str, Any]:
            return {"path": str(r.path), "label": r.label, "kind": r.kind,
                    "experiment": r.manifest.get("experiment"), "tag": r.tag}  # fmt: skip

        return {
            "a": run(self.a),
            "b": run(self.b),
            "unit_of_analysis": "replicate" if self.a.kind == "sweep" else "trial",
            "level": LEVEL if self.a.kind == "sweep" else None,
            "config_differences": [asdict(c) for c in self.common],
            "overrides": {"a": self.overrides[0], "b": self.overrides[1]},
            "versions": [asdict(c) for c in self.versions],
            "only_in_a": self.only_a,
            "only_in_b": self.only_b,
            "trials": [
                {
                    "key": r.key,
                    "status": r.status,
                    "pairs": _pairs(r),
                    "n_a": r.n_a,
                    "n_b": r.n_b,
                    "config_differences": [asdict(c) for c in r.changes],
                    "metrics": {m.metric: _metric_json(m) for m in r.metrics},
                }
                for r in self.rows
            ],  # fmt: skip
        }


def _pairs(r: Row) -> int:
    return max((m.n for m in r.metrics), default=0)


def _metric_json(m: MetricDiff) -> dict[str, Any]:
    d = asdict(m)
    d.pop("metric")
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def config_changes(a: dict | None, b: dict | None) -> list[Change]:
    """Every leaf key whose value differs between two resolved configs, in A's key order.

    >>> config_changes({"name": "x", "plant": {"delay": {"command": 0}}},
    ...                {"name": "y", "plant": {"delay": {"command": 2}}})
    [Change(key='plant.delay.command', a=0, b=2)]
    """
    fa, fb = flatten(a or {}), flatten(b or {})
    keys = [*fa, *(k for k in fb if k not in fa)]
    fa.update({k: v for k, v in _defaults(a, [k for k in fb if k not in fa]).items()})
    fb.update({k: v for k, v in _defaults(b, [k for k in fa if k not in fb]).items()})
    return [
        Change(k, fa.get(k), fb.get(k))
        for k in keys
        if k.split(".")[0] not in _NOT_CONFIG and fa.get(k) != fb.get(k)
    ]


def _defaults(cfg: dict | None, keys: Sequence[str]) -> dict[str, Any]:
    """The values of ``keys`` that ``cfg``'s dump leaves out while at their defaults (an
    option that is off is out of the stored config, :func:`scararepro.config.optional_section`).

    >>> _defaults({"name": "x"}, ["plant.delay.command", "no.such.key"])
    {'plant.delay.command': 0}
    """
    if not keys or cfg is None:
        return {}
    from pydantic import ValidationError
    from pydantic_core import to_jsonable_python

    from scararepro.config import LogTrialConfig, TrialConfig

    kind = LogTrialConfig if cfg.get("source") == "log" else TrialConfig
    try:
        full = kind.model_validate(cfg)
    except ValidationError:
        return {}
    out = {}
    for k in keys:
        node: Any = full
        for part in k.split("."):
            node = getattr(node, part, _ABSENT)
            if node is _ABSENT:
                break
        if node is not _ABSENT:
            out[k] = to_jsonable_python(node)
    return out


_ABSENT = object()


def _status(a: dict, b: dict) -> str | None:
    """Why a pair is left out (None: both finished)."""
    bad = [f"{s} {m.get('status')}" for s, m in (("A", a), ("B", b)) if m.get("status") != "ok"]
    return ", ".join(bad) or None


def _row(key: str, a: RunData, b: RunData, metrics: Sequence[str]) -> Row:
    ua, ub = a.units[key], b.units[key]
    reps = sorted(set(ua) & set(ub))
    left: list[str] = []
    pairs = []
    for r in reps:
        why = _status(ua[r].metrics, ub[r].metrics)
        if why:
            left.append(why if len(reps) == 1 else f"replicate {r}: {why}")
        else:
            pairs.append((ua[r].metrics, ub[r].metrics))
    unit = str(a.first(key).metrics.get("units", "deg"))
    diffs = []
    for name in metrics:
        xs, ys = [], []
        for ma, mb in pairs:
            va, vb = ma.get(name), mb.get(name)
            if isinstance(va, int | float) and isinstance(vb, int | float):
                xs.append(float(va) * _unit_scale(name, str(ma.get("units", unit)), unit))
                ys.append(float(vb) * _unit_scale(name, str(mb.get("units", unit)), unit))
        if xs:
            diffs.append(MetricDiff.of(name, metric_unit(name, unit), xs, ys))
    if len(reps) > 1 and left:
        status = f"{len(pairs)} of {len(reps)} pairs ok ({'; '.join(left)})"
    else:
        status = "; ".join(left) or "ok"
    changes = config_changes(a.first(key).config, b.first(key).config)
    return Row(key, status, len(ua), len(ub), diffs, changes)


def pair(a: RunData, b: RunData, metrics: Sequence[str] = DEFAULT_METRICS) -> Pairing:
    """Compare run ``b`` with the baseline ``a``, trial by trial (see the module doc)."""
    if a.kind != b.kind:
        raise CompareError(
            f"{b.path}: a {b.kind} cannot be compared with {a.path}, a {a.kind}; "
            "compare experiments with experiments, sweeps with sweeps"
        )
    keys = [k for k in a.units if k in b.units]
    rows = [_row(k, a, b, metrics) for k in keys]
    common = rows[0].changes if rows else []
    common = [c for c in common if all(c in r.changes for r in rows)]
    rows = [Row(r.key, r.status, r.n_a, r.n_b, r.metrics,
                [c for c in r.changes if c not in common]) for r in rows]  # fmt: skip
    va, vb = a.manifest.get("versions") or {}, b.manifest.get("versions") or {}
    versions = [Change(k, va.get(k), vb.get(k)) for k in sorted({*va, *vb})
                if va.get(k) != vb.get(k)]  # fmt: skip
    ca, cb = (a.manifest.get("scararepro") or {}), (b.manifest.get("scararepro") or {})
    if ca.get("commit") != cb.get("commit"):
        versions.append(Change("scararepro commit", ca.get("commit"), cb.get("commit")))
    return Pairing(
        a, b, rows,
        only_a=[k for k in a.units if k not in b.units],
        only_b=[k for k in b.units if k not in a.units],
        common=common,
        overrides=(list(a.manifest.get("overrides") or []),
                   list(b.manifest.get("overrides") or [])),
        versions=versions,
    )  # fmt: skip


@dataclass(frozen=True)
class Comparison:
    """Every run after the first against the first (the baseline)."""

    runs: list[RunData]
    pairings: list[Pairing]
    metrics: tuple[str, ...]

    def as_json(self) -> dict[str, Any]:
        """The ``compare --json`` document."""
        return {
            "baseline": str(self.runs[0].path),
            "runs": [str(r.path) for r in self.runs],
            "metrics": list(self.metrics),
            "comparisons": [p.as_json() for p in self.pairings],
        }


def compare(paths: Sequence[Path], metrics: Sequence[str] | None = None) -> Comparison:
    """Read the folders and compare each after the first with the first.

    Raises :class:`CompareError` (one line) for fewer than two folders, a folder that is
    not a stored run, runs of different kinds, runs with no trial in common, or a
    ``metrics`` name that no trial stored.
    """
    if len(paths) < 2:
        raise CompareError("compare: give at least two run folders (the first is the baseline)")
    runs = [load_run(p) for p in paths]
    chosen = tuple(metrics or DEFAULT_METRICS)
    pairings = [pair(runs[0], r, chosen) for r in runs[1:]]
    for p in pairings:
        if not p.rows:
            raise CompareError(
                f"{p.b.path}: no trial in common with {p.a.path} (trials "
                f"{', '.join(p.b.units) or 'none'} against {', '.join(p.a.units) or 'none'})"
            )
    if metrics:
        stored = {m for r in runs for reps in r.units.values() for u in reps.values()
                  for m in u.metrics}  # fmt: skip
        for m in metrics:
            if m not in stored:
                near = difflib.get_close_matches(m, sorted(stored), n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise CompareError(f"--metric {m}: no compared trial stored it{hint}")
    return Comparison(runs, pairings, chosen)
