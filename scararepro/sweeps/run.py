"""Sweeps: a spec (grid / zip / random, replicates) expanded into validated trials, then run.

A sweep spec lives either in an experiment file under the top-level key ``sweep:``, or in
its own file with ``base: path/to/experiment.yaml`` (relative to the spec file) and an
optional ``defaults:`` block deep-merged on top of every base trial::

    sweep:
      name: sat-vs-b2            # default: <experiment>-sweep, or the spec file's stem
      variants: [grnn]           # subset of the base trials (default: all of them)
      grid:                      # Cartesian product
        saturation.kind: [sat, tanh, sin_atan]
        controller.gains.b2: [2, 5, 10]
      zip:                       # paired lists, one axis (equal lengths)
        controller.gains.b3: [10, 50]
        controller.gains.b4: [0.1, 0.5]
      random:                    # n seeded draws, one axis
        n: 8
        seed: 1
        params:
          plant.payload.mass: {dist: uniform, low: 0.0, high: 2.0}
          controller.gains.b1: {dist: loguniform, low: 5, high: 50}
      replicates: 30             # seeds base_seed + i on every key of seed_keys
      base_seed: 0               # default: the trial's own timing.seed
      seed_keys: [timing.seed]   # e.g. add controller.mlp.seed
      store_series: false        # also keep each trial's series.parquet
      save_every: 20             # checkpoint every N finished trials (at most every 5 s)

The trials are the product ``variants x grid x zip x random x replicates`` (absent parts
count as one point). Every expanded trial is validated like ``scararepro run``; a bad
swept value is reported as one line naming the file, the spec key, its line and the value.

Results (``runs/<name>/``): ``sweep.parquet``, one tidy row per trial (swept keys as
columns named by their dotted path, metrics as columns, ``status``, ``config_hash``,
``seed``), and ``manifest.json`` (the runner's schema with ``kind: sweep``; its
``trials`` lists only the trials stored in the runner's layout, i.e. with
``store_series: true`` a folder ``<trial dir>/`` holding ``series.parquet`` and
``metrics.json``; error trials have no folder). A rerun skips
trials whose config hash is stored with status ``ok`` or ``diverged``; ``error`` trials are
retried.

Examples
--------
>>> spec = SweepSpec.model_validate({"grid": {"a.b": [1, 2]}, "zip": {"c": [3, 4]}})
>>> [sorted(p.items()) for p in sweep_points(spec)]
[[('a.b', 1), ('c', 3)], [('a.b', 1), ('c', 4)], [('a.b', 2), ('c', 3)], [('a.b', 2), ('c', 4)]]
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from scararepro.config import (
    ConfigError,
    Experiment,
    TrialConfig,
    _at,
    _clean_loc,
    _deep_merge,
    _describe,
    _fmt_path,
    line_of,
    load_experiment,
    load_yaml,
    parse_overrides,
    set_path,
    validate_trial,
)

#: File name of the tidy table under ``runs/<sweep name>/``.
SWEEP_TABLE = "sweep.parquet"
#: Least time between two checkpoints of the table [s] (a 1000-trial manifest is ~3 MB).
CHECKPOINT_MIN_S = 5.0
#: Statuses of a stored trial that a rerun does not repeat.
DONE_STATUSES = ("ok", "diverged")
#: Longest trial name (config.TrialConfig.name allows 200 characters).
_MAX_NAME = 200

_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_OWN_FILE_KEYS = {"base", "experiment", "description", "defaults", "sweep"}


# --------------------------------------------------------------------------- spec model
class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Dist(_Spec):
    """One random parameter: ``uniform`` / ``loguniform`` on ``[low, high)``, ``normal``
    with ``mean`` and ``std``, or ``choice`` among ``values`` (equal probability)."""

    dist: Literal["uniform", "loguniform", "normal", "choice"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    values: list[Any] | None = None

    @model_validator(mode="after")
    def _fields(self) -> Dist:
        need = {
            "uniform": ("low", "high"),
            "loguniform": ("low", "high"),
            "normal": ("mean", "std"),
            "choice": ("values",),
        }[self.dist]
        for k in ("low", "high", "mean", "std", "values"):
            given = getattr(self, k) is not None
            if k in need and not given:
                raise ValueError(f"dist {self.dist} needs {', '.join(need)}")
            if k not in need and given:
                raise ValueError(f"dist {self.dist} takes only {', '.join(need)}, not {k}")
        if self.dist in ("uniform", "loguniform"):
            assert self.low is not None and self.high is not None
            if not self.low < self.high:
                raise ValueError("expected low < high")
            if self.dist == "loguniform" and self.low <= 0:
                raise ValueError("loguniform needs low > 0")
        if self.dist == "normal" and not (self.std is not None and self.std > 0):
            raise ValueError("normal needs std > 0")
        if self.dist == "choice" and not self.values:
            raise ValueError("choice needs a non-empty list of values")
        return self

    def draw(self, rng: np.random.Generator, n: int) -> list[Any]:
        """``n`` draws as plain Python values."""
        if self.dist == "uniform":
            assert self.low is not None and self.high is not None
            return [float(v) for v in rng.uniform(self.low, self.high, n)]
        if self.dist == "loguniform":
            assert self.low is not None and self.high is not None
            lo, hi = math.log(self.low), math.log(self.high)
            return [float(v) for v in np.exp(rng.uniform(lo, hi, n))]
        if self.dist == "normal":
            assert self.mean is not None and self.std is not None
            return [float(v) for v in rng.normal(self.mean, self.std, n)]
        assert self.values is not None
        idx = rng.integers(0, len(self.values), n)
        return [self.values[int(i)] for i in idx]


class RandomSpec(_Spec):
    """``n`` seeded draws of every parameter in ``params`` (drawn in the listed order)."""

    n: Annotated[int, Field(ge=1, le=1_000_000)]
    seed: int = 0
    params: dict[str, Dist]


class SweepSpec(_Spec):
    """The ``sweep:`` block; see the module docstring."""

    name: str | None = Field(default=None, min_length=1, pattern=r"^[^/\x00-\x1f]+$")
    variants: list[str] | None = None
    grid: dict[str, list[Any]] = {}
    zip: dict[str, list[Any]] = {}
    random: RandomSpec | None = None
    replicates: Annotated[int, Field(ge=1, le=100_000)] = 1
    base_seed: int | None = None
    seed_keys: list[str] = ["timing.seed"]
    store_series: bool = False
    save_every: Annotated[int, Field(ge=1)] = 20

    @model_validator(mode="after")
    def _consistent(self) -> SweepSpec:
        seen: dict[str, str] = {}
        parts: list[tuple[str, Mapping[str, Any]]] = [("grid", self.grid), ("zip", self.zip)]
        if self.random is not None:
            parts.append(("random.params", self.random.params))
        for part, keys in parts:
            for k in keys:
                if not _KEY_RE.match(k):
                    raise ValueError(f"{part}: key {k!r} is not a dotted config path")
                if k == "name" or k.startswith("name."):
                    raise ValueError(f"{part}: the trial name cannot be swept")
                if k in seen:
                    raise ValueError(f"key {k!r} is swept twice ({seen[k]} and {part})")
                seen[k] = part
        for k, vals in self.grid.items():
            if not vals:
                raise ValueError(f"grid: {k!r} needs a non-empty list")
        lens = {k: len(v) for k, v in self.zip.items()}
        if len(set(lens.values())) > 1:
            raise ValueError(f"zip: lists must have equal lengths, got {lens}")
        if any(n == 0 for n in lens.values()):
            raise ValueError("zip: lists must be non-empty")
        for k in self.seed_keys:
            if not _KEY_RE.match(k):
                raise ValueError(f"seed_keys: {k!r} is not a dotted config path")
            if k in seen:
                raise ValueError(f"seed_keys: {k!r} is also swept in {seen[k]}")
        return self

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """Swept dotted keys in spec order (grid, zip, random)."""
        rnd = tuple(self.random.params) if self.random is not None else ()
        return (*self.grid, *self.zip, *rnd)


def sweep_points(spec: SweepSpec) -> list[dict[str, Any]]:
    """All points ``{dotted key: value}`` of ``grid x zip x random`` (deterministic order)."""
    grid = [dict(zip(spec.grid, vals, strict=True)) for vals in product(*spec.grid.values())]
    if spec.zip:
        n = len(next(iter(spec.zip.values())))
        zipped = [{k: v[i] for k, v in spec.zip.items()} for i in range(n)]
    else:
        zipped = [{}]
    if spec.random is not None:
        rng = np.random.default_rng(spec.random.seed)
        draws = {k: d.draw(rng, spec.random.n) for k, d in spec.random.params.items()}
        rand = [{k: v[i] for k, v in draws.items()} for i in range(spec.random.n)]
    else:
        rand = [{}]
    return [{**g, **z, **r} for g, z, r in product(grid, zipped, rand)]


# --------------------------------------------------------------------------- expansion
@dataclass(frozen=True)
class SweepTrial:
    """One expanded trial: which base trial, which point, which replicate."""

    index: int
    variant: str
    point: Mapping[str, Any]
    replicate: int
    config: TrialConfig

    @property
    def config_hash(self) -> str:
        return self.config.config_hash()


@dataclass(frozen=True)
class Sweep:
    """A loaded, expanded and validated sweep."""

    name: str
    description: str
    source_path: str
    spec: SweepSpec
    spec_raw: dict
    trials: tuple[SweepTrial, ...]

    @property
    def swept_keys(self) -> tuple[str, ...]:
        return self.spec.swept_keys

    def experiment(self) -> Experiment:
        """The expanded trials as an :class:`Experiment` (for the runner's manifest)."""
        return Experiment(
            name=self.name,
            description=self.description,
            source_path=self.source_path,
            trials=tuple(t.config for t in self.trials),
            raw={"sweep": self.spec_raw},
        )


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, str | int | bool) or v is None:
        return str(v)
    return json.dumps(v, sort_keys=True, separators=(",", ":"))


def _short_keys(keys: tuple[str, ...]) -> dict[str, str]:
    """Last path segment of each key, or the full key where the last segment is ambiguous."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(keys, last, strict=True)}


def trial_name(variant: str, point: Mapping[str, Any], replicate: int | None, short=None) -> str:
    """A readable, deterministic trial name, e.g. ``grnn b2=5 kind=tanh #3``.

    >>> trial_name("grnn", {"controller.gains.b2": 5.0}, 3)
    'grnn b2=5 #3'
    """
    short = short or _short_keys(tuple(point))
    parts = [variant, *(f"{short[k]}={_fmt_value(v)}" for k, v in point.items())]
    if replicate is not None:
        parts.append(f"#{replicate}")
    name = " ".join(parts)
    name = re.sub(r"[\x00-\x1f]", "?", name)
    if len(name) > _MAX_NAME:
        digest = hashlib.sha256(name.encode()).hexdigest()[:12]
        name = f"{variant[: _MAX_NAME - 30]} {digest}" + (
            f" #{replicate}" if replicate is not None else ""
        )
    return name


def _validate_expanded(
    merged: dict, *, file: str, lines: Mapping[tuple, int], where: Mapping[str, tuple], desc: str
) -> TrialConfig:
    """Validate one expanded trial; blame a swept key (with its spec line) when it is at fault."""
    try:
        return TrialConfig.model_validate(merged)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in _clean_loc(tuple(err["loc"])))
        for key, path in where.items():
            if loc == key or loc.startswith(key + ".") or key.startswith(loc + "."):
                line = lines.get(path)
                at = f" (line {line})" if line else ""
                raise ConfigError(
                    f"{file}: {_fmt_path(path)}{at}: {desc}: {loc}: {_describe(err)}"
                ) from None
        validate_trial(merged, file=file, lines=lines, override_keys={})
        raise  # pragma: no cover - validate_trial raised already


def _spec_error(file: str, lines: Mapping[tuple, int], exc: ValidationError) -> ConfigError:
    err = exc.errors()[0]
    loc = tuple(err["loc"])
    msg = err.get("msg", "invalid").removeprefix("Value error, ")
    part = re.match(r"^(grid|zip|random\.params|seed_keys): (.*)$", msg)
    if not loc and part:  # a whole-spec check that names its part
        loc, msg = tuple(part.group(1).split(".")), part.group(2)
    path = ("sweep", *loc)
    line = line_of(lines, path)
    at = f" (line {line})" if line else ""
    if err.get("type") == "extra_forbidden":
        fields = sorted(SweepSpec.model_fields) if len(loc) == 1 else None
        msg = "unknown key" + (f"; expected one of {fields}" if fields else "")
    elif err.get("type") not in ("value_error", "assertion_error"):
        msg = _describe(err)
    return ConfigError(f"{file}: {_fmt_path(path)}{at}: {msg}")


def load_sweep(path: Path, overrides: list[str] | None = None) -> Sweep:
    """Load a sweep spec (embedded ``sweep:`` or own file with ``base:``), expand, validate.

    Raises :class:`scararepro.config.ConfigError` with a one-line message.
    """
    path = Path(path)
    file = str(path)
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: expected a mapping with a 'sweep' key at top level")
    extra_defaults: dict = {}
    if "base" in data:
        for k in data:
            if k not in _OWN_FILE_KEYS:
                raise ConfigError(
                    f"{file}: {k}{_at(lines, (k,))}: unknown key; "
                    f"expected one of {sorted(_OWN_FILE_KEYS)}"
                )
        base = data["base"]
        if not isinstance(base, str) or not base:
            raise ConfigError(f"{file}: base{_at(lines, ('base',))}: expected a file path")
        exp = load_experiment(path.parent / base)
        extra_defaults = data.get("defaults") or {}
        if not isinstance(extra_defaults, dict):
            raise ConfigError(f"{file}: defaults{_at(lines, ('defaults',))}: expected a mapping")
        default_name = data.get("experiment") or path.stem
        description = str(data.get("description", exp.description))
    else:
        if "sweep" not in data:
            raise ConfigError(
                f"{file}: no 'sweep:' block (nor 'base:'): this is an experiment; run it with "
                f"`scararepro run {file}`, or add a sweep: block (docs/sweeps.md)"
            )
        exp = load_experiment(path)
        default_name = f"{exp.name}-sweep"
        description = exp.description
    raw = data.get("sweep")
    if not isinstance(raw, dict):
        raise ConfigError(
            f"{file}: sweep{_at(lines, ('sweep',))}: expected a mapping "
            "with grid, zip, random or replicates"
        )
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        raise _spec_error(file, lines, exc) from None
    name = spec.name or str(default_name)
    if not isinstance(name, str) or "/" in name or not name.strip():
        raise ConfigError(f"{file}: sweep name {name!r}: expected a non-empty name without '/'")

    base_trials = list(exp.trials)
    if spec.variants is not None:
        known = [t.name for t in base_trials]
        for i, v in enumerate(spec.variants):
            if v not in known:
                raise ConfigError(
                    f"{file}: sweep.variants[{i}]{_at(lines, ('sweep', 'variants', i))}: "
                    f"no trial named {v!r}; expected one of {known}"
                )
        base_trials = [t for t in base_trials if t.name in spec.variants]

    where: dict[str, tuple] = {k: ("sweep", "grid", k) for k in spec.grid}
    where.update({k: ("sweep", "zip", k) for k in spec.zip})
    if spec.random is not None:
        where.update({k: ("sweep", "random", "params", k) for k in spec.random.params})
    seed_where = {k: ("sweep", "seed_keys") for k in spec.seed_keys}
    short = _short_keys(spec.swept_keys)
    points = sweep_points(spec)
    reps = spec.replicates
    set_seeds = reps > 1 or spec.base_seed is not None
    sets = parse_overrides(overrides or [])
    varied = {**where, **(seed_where if set_seeds else {})}
    for k, _ in sets:
        for key, at in varied.items():
            if k == key or key.startswith(k + ".") or k.startswith(key + "."):
                raise ConfigError(
                    f"{file}: --set {k}: the sweep varies {key} ({_fmt_path(at)}"
                    f"{_at(lines, at)}); a --set on it would be overridden, so it is refused: "
                    "change the sweep spec instead"
                )

    trials: list[SweepTrial] = []
    names: set[str] = set()
    for base_cfg in base_trials:
        start = base_cfg.model_dump(mode="json")
        if extra_defaults:
            start = _deep_merge(start, extra_defaults)
            try:
                TrialConfig.model_validate({**start, "name": base_cfg.name})
            except ValidationError:
                origin = {k: ("defaults",) for k in extra_defaults}
                validate_trial(start, file=file, lines=lines, override_keys=origin)
        if sets:  # --set is applied last of all sources (docs/cli.md)
            for k, v in sets:
                set_path(start, k, v)
            origins = {"": ("trials",), **{k: ("--set", k) for k, _ in sets}}
            validate_trial(start, file=file, lines=lines, override_keys={}, key_origins=origins)
        seed0 = spec.base_seed if spec.base_seed is not None else start["timing"]["seed"]
        for point in points:
            for rep in range(reps):
                d = json.loads(json.dumps(start))
                for k, v in point.items():
                    set_path(d, k, v)
                if set_seeds:
                    for k in spec.seed_keys:
                        set_path(d, k, seed0 + rep)
                d["name"] = trial_name(base_cfg.name, point, rep if reps > 1 else None, short)
                desc = ", ".join(f"{k}={_fmt_value(v)}" for k, v in point.items())
                cfg = _validate_expanded(
                    d, file=file, lines=lines, where={**where, **seed_where},
                    desc=f"trial {base_cfg.name!r} with {desc or 'no swept keys'}",
                )  # fmt: skip
                if cfg.name in names:
                    raise ConfigError(
                        f"{file}: sweep: two expanded trials share the name {cfg.name!r} "
                        "(repeated values in grid/zip/random?)"
                    )
                names.add(cfg.name)
                trials.append(SweepTrial(len(trials), base_cfg.name, point, rep, cfg))
    return Sweep(name, description, file, spec, raw, tuple(trials))


def replicates_are_identical(sw: Sweep) -> bool:
    """True if replicates differ only in seeds that nothing random uses (no noise set).

    Only plant noise and the MLP initialisation consume seeds; quantisation is deterministic.
    """
    if sw.spec.replicates < 2:
        return False
    keys = set(sw.spec.seed_keys)
    for t in sw.trials:
        nz = t.config.plant.noise
        if "timing.seed" in keys and (nz.q_std > 0 or nz.dq_std > 0):
            return False
        if "controller.mlp.seed" in keys and t.config.controller.kind == "mlp":
            return False
    return True


# --------------------------------------------------------------------------- the table
_ID_COLUMNS = ("trial_index", "trial", "variant", "replicate", "seed")
_STATUS_COLUMNS = (
    "status", "reason", "diverged_at", "config_hash", "controller", "saturation", "law_form",
    "units", "T", "Ts", "engine",
)  # fmt: skip
_DROP_FROM_METRICS = {"schema_version", "source", "complete", *_ID_COLUMNS}


def _cell(v: Any) -> Any:
    if v is None or isinstance(v, str | bool | int | float):
        return v
    return json.dumps(v, sort_keys=True, separators=(",", ":"))


def table_row(st: SweepTrial, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """One tidy row: identity, swept values, status, then every metric."""
    row: dict[str, Any] = {
        "trial_index": st.index,
        "trial": st.config.name,
        "variant": st.variant,
        "replicate": st.replicate,
        "seed": st.config.timing.seed,
    }
    for k, v in st.point.items():
        row[k] = _cell(v)
    for k in _STATUS_COLUMNS:
        row[k] = metrics.get(k)
    row["config_hash"] = st.config_hash
    for k, v in metrics.items():
        # dotted keys are swept columns of an older spec, not metrics
        if k not in row and k not in _DROP_FROM_METRICS and "." not in k:
            row[k] = _cell(v)
    return row


def build_table(sw: Sweep, rows: Mapping[int, Mapping[str, Any]]):
    """The tidy DataFrame of ``rows`` (by trial index), columns in a fixed order."""
    import pandas as pd

    ordered = [rows[i] for i in sorted(rows)]
    lead = [*_ID_COLUMNS, *sw.swept_keys, *_STATUS_COLUMNS]
    rest = sorted({k for r in ordered for k in r} - set(lead))
    metric_first = [c for c in ("IAE", "ITAE") if c in rest]
    cols = lead + metric_first + [c for c in rest if c not in metric_first]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in ordered], columns=cols)
    for c in df.columns:
        if df[c].dtype == object:
            vals = [v for v in df[c] if v is not None]
            if vals and not all(isinstance(v, str) for v in vals):
                if all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
                    df[c] = df[c].astype(float)
                elif not all(isinstance(v, bool) for v in vals):
                    df[c] = df[c].map(lambda v: None if v is None else str(v))
    return df


# --------------------------------------------------------------------------- running
@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""

    out_dir: Path
    total: int
    ran: int
    skipped: int
    counts: dict[str, int]
    wall_s: float
    complete: bool
    dropped_stale: int = 0

    def as_json(self) -> dict[str, Any]:
        """The ``sweep --json`` document: where the table is, and what ran."""
        return {
            "sweep": self.out_dir.name,
            "results": str(self.out_dir),
            "table": str(self.out_dir / SWEEP_TABLE),
            "total": self.total,
            "ran": self.ran,
            "stored": self.skipped,
            "counts": dict(self.counts),
            "complete": self.complete,
            "wall_s": round(self.wall_s, 3),
            "dropped_stale": self.dropped_stale,
        }


def _stored_rows(table_path: Path) -> dict[str, dict]:
    """Stored rows by config hash (only those a rerun may skip)."""
    import pandas as pd

    from scararepro.results.storage import ResultsError

    if not table_path.is_file():
        return {}
    try:
        df = pd.read_parquet(table_path)
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise ResultsError(f"{table_path}: damaged Parquet ({type(exc).__name__})") from None
    if "config_hash" not in df.columns or "status" not in df.columns:
        raise ResultsError(f"{table_path}: missing column 'config_hash' or 'status'")
    out = {}
    for rec in df.to_dict(orient="records"):
        if rec["status"] in DONE_STATUSES:
            out[str(rec["config_hash"])] = {
                k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in rec.items()
            }
    return out


def _sweep_plan(
    sw: Sweep, sdir: Path, stored: Mapping[str, dict]
) -> tuple[dict[int, dict], list[SweepTrial], list[str]]:
    """``(reused rows by index, trials to run, notes)`` of a resumed sweep.

    A trial is reused when the table holds its config hash with status ok/diverged and,
    with ``store_series``, its folder is whole and of that config; a folder that is not is
    rerun with a note. A stored trial of the same name but another config (in the table,
    or a whole folder the table does not list) raises
    :class:`scararepro.results.storage.StoredConfigDiffers` before anything is written.
    """
    from scararepro.results.runner import differs_message, read_old_manifest, trial_dirname
    from scararepro.results.storage import NO_SERIES_HASH, StoredConfigDiffers, inspect_trial

    by_name = {str(r.get("trial")): r for r in stored.values()}
    rows: dict[int, dict] = {}
    todo: list[SweepTrial] = []
    notes: list[str] = []
    differ: list[tuple[SweepTrial, str | None]] = []
    for st in sw.trials:
        old = stored.get(st.config_hash)
        named = by_name.get(st.config.name)
        if old is None and named is not None:
            differ.append((st, str(named.get("config_hash"))))
            continue
        if sw.spec.store_series:
            f = inspect_trial(sdir / trial_dirname(st.config.name))
            if old is None:
                if f.exists and f.config_hash != st.config_hash and f.problem in (
                    None, NO_SERIES_HASH,
                ):  # fmt: skip
                    differ.append((st, f.config_hash))
                    continue
            elif not f.whole or f.config_hash != st.config_hash:
                if not f.exists:
                    why = "trial folder missing"
                else:
                    why = f.problem or f"its folder holds config {f.config_hash}"
                notes.append(f"{st.config.name}: stored trial not reused: {why}; rerun")
                old = None
        if old is not None:
            rows[st.index] = table_row(st, old)
        else:
            todo.append(st)
    if differ:
        st, h = differ[0]
        msg = differs_message(sdir, st.config, h, read_old_manifest(sdir), len(differ) - 1)
        raise StoredConfigDiffers(msg)
    return rows, todo, notes


def run_sweep(
    sw: Sweep,
    out_dir: Path,
    *,
    executor=None,
    resume: bool = True,
    engine: str = "auto",
    on_result: Callable[[SweepTrial, dict, bool], None] | None = None,
    on_plan: Callable[[int, int], None] | None = None,
    on_note: Callable[[str], None] | None = None,
) -> SweepSummary:
    """Run ``sw`` under ``out_dir/<name>/``; store the table and the manifest.

    Parameters
    ----------
    executor : a :class:`scararepro.sweeps.executors.Executor` (default: local processes).
    resume : skip trials stored whole with status ok/diverged and the same config hash
        (see :func:`_sweep_plan`; a stored trial of another config raises
        :class:`scararepro.results.storage.StoredConfigDiffers`). ``False`` (``--fresh``) reruns
        and replaces every trial.
    engine : ``auto`` (compiled loop where supported), ``reference`` (sim.py) or ``numba``.
    on_result : called as ``on_result(trial, row, skipped)`` after each trial.
    on_plan : called once as ``on_plan(total, to_run)`` before running.
    on_note : called with one line for each stored trial that is rerun, and why.

    The folder is locked while the sweep runs (another writer raises
    :class:`scararepro.results.storage.ResultsBusy`) and what a killed run left is cleaned
    first. With ``store_series`` each trial folder is written as one unit. On
    KeyboardInterrupt the executor is stopped, finished trials are written (``complete:
    false`` in the manifest) and the interrupt is re-raised.
    """
    from scararepro.results.storage import clean_stale, results_lock

    sdir = Path(out_dir) / sw.name
    with results_lock(sdir):
        clean_stale(sdir)
        return _run_sweep_locked(sw, sdir, executor, resume, engine, on_result, on_plan, on_note)


def _run_sweep_locked(
    sw: Sweep,
    sdir: Path,
    executor: Any,
    resume: bool,
    engine: str,
    on_result: Callable[[SweepTrial, dict, bool], None] | None,
    on_plan: Callable[[int, int], None] | None,
    on_note: Callable[[str], None] | None,
) -> SweepSummary:
    """The body of :func:`run_sweep`, run holding the folder's lock."""
    from scararepro.results import records
    from scararepro.results.runner import TrialOutcome, manifest, trial_dirname
    from scararepro.results.storage import MANIFEST, METRICS, write_json, write_parquet, write_trial
    from scararepro.sweeps.executors import LocalExecutor, TrialResult, TrialTask, run_task

    table_path = sdir / SWEEP_TABLE
    t0 = time.perf_counter()
    stored = _stored_rows(table_path) if resume else {}
    current = {t.config_hash for t in sw.trials}
    dropped = sum(1 for h in stored if h not in current)

    rows, todo, notes = _sweep_plan(sw, sdir, stored)
    skipped = len(rows)
    for note in notes:
        if on_note:
            on_note(note)
    if on_plan:
        on_plan(len(sw.trials), len(todo))
    for st in sw.trials:
        if st.index in rows and on_result:
            on_result(st, rows[st.index], True)

    # the runner's manifest (resolved configs, versions, git commit) is built once; each
    # checkpoint only updates the trial list, counts and wall time
    base_man = manifest(sw.experiment(), [], 0.0, False)
    last_save = [time.perf_counter()]

    def checkpoint(complete: bool) -> None:
        last_save[0] = time.perf_counter()
        write_parquet(table_path, build_table(sw, rows))
        # the manifest lists the trials stored in the runner's layout (store_series), so
        # a reader of experiments sees only folders that exist; the table has them all
        outcomes = []
        for i in sorted(rows):
            st, r = sw.trials[i], rows[i]
            d = trial_dirname(st.config.name)
            if not (sw.spec.store_series and (sdir / d / METRICS).is_file()):
                continue
            m = {"config_hash": r["config_hash"], "seed": r["seed"], "status": r["status"],
                 "source": "sim"}  # fmt: skip
            outcomes.append(TrialOutcome(st.config.name, d, m, False))
        trials = manifest(
            Experiment(name=sw.name, description="", source_path="", trials=(), raw={}),
            outcomes, 0.0, complete,
        )["trials"]  # fmt: skip
        man = {
            **base_man, "trials": trials, "complete": complete,
            "wall_time_s": round(time.perf_counter() - t0, 3),
        }  # fmt: skip
        counts: dict[str, int] = {}
        for r in rows.values():
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        man.update(
            kind="sweep",
            table=SWEEP_TABLE,
            sweep={
                "spec": sw.spec.model_dump(mode="json"),
                "swept_keys": list(sw.swept_keys),
                "variants": sorted({t.variant for t in sw.trials}),
                "n_trials": len(sw.trials),
                "counts": counts,
                "dropped_stale": dropped,
            },
        )
        write_json(sdir / MANIFEST, man)

    ex = executor if executor is not None else LocalExecutor()
    by_hash = {st.config_hash: st for st in todo}
    by_name = {st.config.name: st for st in todo}

    def by_hash_cfg(c: dict) -> TrialConfig:
        return by_name[c["name"]].config

    tasks = [
        TrialTask([st.config.model_dump(mode="json")], sw.spec.store_series, engine) for st in todo
    ]
    complete = False
    since = 0
    try:
        if tasks:
            for done in ex.run(run_task, tasks):
                if done.error is not None:
                    items = [
                        TrialResult(records.error_record(by_hash_cfg(c), done.error))
                        for c in done.task.configs
                    ]
                else:
                    items = done.value
                for item in items:
                    st = by_hash[item.metrics["config_hash"]]
                    if item.series is not None:
                        write_trial(sdir / trial_dirname(st.config.name), item.series, item.metrics)
                    rows[st.index] = table_row(st, item.metrics)
                    since += 1
                    if on_result:
                        on_result(st, rows[st.index], False)
                if (
                    since >= sw.spec.save_every
                    and time.perf_counter() - last_save[0] >= CHECKPOINT_MIN_S
                ):
                    checkpoint(False)
                    since = 0
        complete = len(rows) == len(sw.trials)
    except BaseException:
        ex.close(cancel=True)
        checkpoint(False)
        raise
    ex.close(cancel=False)
    checkpoint(complete)
    counts: dict[str, int] = {}
    for r in rows.values():
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return SweepSummary(
        sdir, len(sw.trials), len(rows) - skipped, skipped, counts,
        time.perf_counter() - t0, complete, dropped,
    )  # fmt: skip


def iter_table(sw: Sweep, out_dir: Path) -> Iterator[dict]:
    """Rows of a stored sweep table as dicts (helper for tests and notebooks)."""
    import pandas as pd

    yield from pd.read_parquet(Path(out_dir) / sw.name / SWEEP_TABLE).to_dict(orient="records")


# --------------------------------------------------------------------------- terminal
def run_with_progress(
    sw: Sweep,
    out_dir: Path,
    *,
    executor=None,
    resume: bool = True,
    engine: str = "auto",
    show: bool = True,
    quiet: bool = False,
    verbose: bool = False,
) -> tuple[SweepSummary | None, int]:
    """Run ``sw`` with a rich progress bar on stderr and a summary on stdout.

    ``quiet`` prints only warnings and errors (no table, no summary line); ``verbose`` adds
    one line per finished trial. In a pipe, the summary table is plain text.

    Returns ``(summary, exit code)``: 0 if every trial is ok or diverged, 1 if some trial
    raised (status ``error``; it is retried on rerun), 130 on Ctrl-C (summary ``None``).
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    err = Console(stderr=True)
    if replicates_are_identical(sw):
        err.print(
            f"warning: {sw.name}: the {sw.spec.replicates} replicates differ only in seeds "
            "that nothing uses (no plant.noise, no MLP seed key): they will be identical",
            markup=False, highlight=False,
        )  # fmt: skip
    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TaskProgressColumn(), TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
        TextColumn("ETA"), TimeRemainingColumn(),
        TextColumn("diverged {task.fields[diverged]}  error {task.fields[errors]}"),
        console=err, disable=not show, transient=False,
    )  # fmt: skip
    state = {"diverged": 0, "errors": 0, "ran": 0, "t0": time.perf_counter()}
    task = progress.add_task(sw.name, total=len(sw.trials), rate="", diverged=0, errors=0)

    notes: list[str] = []

    def on_plan(total: int, to_run: int) -> None:
        for note in notes[:5]:
            err.print(f"note: {note}", markup=False, highlight=False)
        if len(notes) > 5:
            err.print(f"note: and {len(notes) - 5} more stored trials are rerun", markup=False)
        if total > to_run and not quiet:
            err.print(f"{sw.name}: {total - to_run} of {total} trials already stored (skipped)")
        progress.start()

    def on_result(st: SweepTrial, row: dict, skipped: bool) -> None:
        s = row.get("status")
        if verbose and not skipped:
            err.print(
                f"{st.config.name}: {s}, IAE {row.get('IAE')}, engine {row.get('engine')}",
                markup=False, highlight=False,
            )  # fmt: skip
        state["diverged"] += s == "diverged"
        state["errors"] += s == "error"
        if not skipped:
            state["ran"] += 1
        dt = time.perf_counter() - state["t0"]
        rate = f"{state['ran'] / dt:.2f} trials/s" if state["ran"] and dt > 0 else ""
        progress.update(
            task, advance=1, rate=rate, diverged=state["diverged"], errors=state["errors"]
        )

    try:
        try:  # the bar starts once the plan is made (a refused sweep prints only its error)
            summary = run_sweep(
                sw, out_dir, executor=executor, resume=resume, engine=engine,
                on_result=on_result, on_plan=on_plan, on_note=notes.append,
            )  # fmt: skip
        finally:
            progress.stop()
    except KeyboardInterrupt:
        err.print("interrupted: finished trials are kept in sweep.parquet; run again to resume")
        return None, 130
    c = summary.counts
    if quiet:
        return summary, 1 if c.get("error", 0) else 0
    if sys.stdout.isatty():
        Console().print(summary_table(sw, summary.out_dir / SWEEP_TABLE))
    else:  # a pipe: plain lines, never cut
        table = summary_table(sw, summary.out_dir / SWEEP_TABLE)
        table.box = None
        Console(width=10_000, no_color=True).print(table)
    err.print(
        f"{sw.name}: {summary.total} trials ({summary.ran} run, {summary.skipped} stored): "
        f"ok {c.get('ok', 0)}, diverged {c.get('diverged', 0)}, error {c.get('error', 0)}; "
        f"{summary.wall_s:.1f} s -> {summary.out_dir / SWEEP_TABLE}",
        markup=False, highlight=False,
    )  # fmt: skip
    if summary.dropped_stale:
        err.print(
            f"note: {summary.dropped_stale} stored trials are not in this spec and were dropped"
        )
    return summary, 1 if c.get("error", 0) else 0


def summary_table(sw: Sweep, table_path: Path):
    """A rich table: per variant and non-numeric swept value, n, status counts, mean IAE."""
    import pandas as pd
    from rich.table import Table

    from scararepro.core.stats import mean_ci

    df = pd.read_parquet(table_path)
    cats = [
        k for k in sw.swept_keys if k in df.columns and not pd.api.types.is_numeric_dtype(df[k])
    ]
    keys = ["variant", *cats]
    table = Table(title=f"{sw.name}: IAE mean [95% CI] over ok trials")
    for k in (*keys, "n", "ok", "diverged", "error", "IAE"):
        table.add_column(k, justify="left" if k in keys else "right")
    units = df["units"].dropna().iloc[0] if df["units"].notna().any() else ""
    for vals, g in df.groupby(keys, sort=False, dropna=False):
        vals = vals if isinstance(vals, tuple) else (vals,)
        ok = g.loc[g["status"] == "ok", "IAE"].to_numpy(dtype=float) if "IAE" in g else np.zeros(0)
        if len(ok) >= 2:
            ci = mean_ci(ok)
            iae = f"{ci.mean:.4g} [{ci.low:.4g}, {ci.high:.4g}] {units}·s"
        elif len(ok) == 1:
            iae = f"{ok[0]:.4g} {units}·s"
        else:
            iae = "-"
        counts = g["status"].value_counts()
        table.add_row(
            *(str(v) for v in vals), str(len(g)), str(counts.get("ok", 0)),
            str(counts.get("diverged", 0)), str(counts.get("error", 0)), iae,
        )  # fmt: skip
    return table
