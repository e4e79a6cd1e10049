"""A sweep spec (grid / zip / random, replicates) and its expansion into validated trials.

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

Examples
--------
>>> spec = SweepSpec.model_validate({"grid": {"a.b": [1, 2]}, "zip": {"c": [3, 4]}})
>>> [sorted(p.items()) for p in sweep_points(spec)]
[[('a.b', 1), ('c', 3)], [('a.b', 1), ('c', 4)], [('a.b', 2), ('c', 3)], [('a.b', 2), ('c', 4)]]
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from collections.abc import Mapping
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
    at_line,
    deep_merge,
    describe_error,
    key_path,
    line_of,
    load_experiment,
    load_yaml,
    parse_overrides,
    set_path,
    validate_trial,
)
from scararepro.core.exclusion import LOST_FACTOR
from scararepro.sweeps import unknowns as unk
from scararepro.sweeps.unknowns import fill_elements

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
    #: a list of ``size`` independent draws (e.g. both joints' initial error)
    size: Annotated[int, Field(ge=1, le=64)] | None = None
    #: one draw ``u`` given as ``[u * s for s in scale]`` (e.g. a time shift of the
    #: reference as the phases ``omega_i * t0``)
    scale: list[float] | None = None

    @model_validator(mode="after")
    def _fields(self) -> Dist:
        if self.size is not None and self.scale is not None:
            raise ValueError("give size or scale, not both")
        if self.scale is not None and not self.scale:
            raise ValueError("scale needs a non-empty list")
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
        """``n`` draws as plain Python values (lists when ``size`` or ``scale`` is given)."""
        if self.size is not None:
            flat = self._draw(rng, n * self.size)
            return [flat[i * self.size : (i + 1) * self.size] for i in range(n)]
        if self.scale is not None:
            return [[float(u) * s for s in self.scale] for u in self._draw(rng, n)]
        return self._draw(rng, n)

    def _draw(self, rng: np.random.Generator, n: int) -> list[Any]:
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


class ReplicateDesign(_Spec):
    """What differs between replicates besides the seeds: seeded draws of config keys.

    Replicate ``i`` gets draw ``i`` of every key in ``draws`` (drawn in the listed order
    from ``default_rng(seed)``), the same for every variant and every point, so that the
    levels compared at a point are still paired on the replicate.
    """

    seed: int = 0
    draws: dict[str, Dist]


class ExclusionSpec(_Spec):
    """The study's statement of the tracking-lost rule (scararepro.core.exclusion).

    ``reference`` names the reference point (swept key -> value, e.g. the ideal plant, or
    the paper scenario's gains); without one, only divergence and a non-finite IAE count.
    """

    reference: dict[str, Any] = {}
    factor: Annotated[float, Field(gt=1.0)] = LOST_FACTOR


class RefineSpec(_Spec):
    """The best-point search's local refinement (scararepro.sweeps.refine): Nelder-Mead
    over the ``unknowns`` most influential continuous unknowns, ``evaluations`` at most
    (each runs every variant once)."""

    evaluations: Annotated[int, Field(ge=1, le=10_000)] = 20
    unknowns: Annotated[int, Field(ge=1, le=64)] = 4


class DesignSpec(_Spec):
    """A quasi-random design over declared unknowns (scararepro.sweeps.unknowns).

    ``n`` seeded points of ``method`` (``sobol``: scrambled Sobol', ``n`` a power of two, and
    a longer design of the same seed extends a shorter one, so its trials are reused;
    ``lhs``: a Latin hypercube) in the unit cube of ``only`` (default: every unknown of the
    file, minus ``exclude``), each mapped to its range. ``unknowns`` is ``packaged``
    (``scararepro/data/unknowns.yaml``) or a file relative to the spec.
    """

    method: Literal["sobol", "lhs"] = "sobol"
    n: Annotated[int, Field(ge=2, le=1_048_576)]
    seed: int = 0
    unknowns: str = Field(default="packaged", min_length=1)
    only: list[str] | None = None
    exclude: list[str] = []
    #: after the design, a local search for the point closest to the paper's ratios
    refine: RefineSpec | None = None

    @model_validator(mode="after")
    def _sizes(self) -> DesignSpec:
        if self.method == "sobol" and self.n & (self.n - 1):
            raise ValueError(f"sobol needs n a power of two (its balance), got {self.n}")
        return self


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
    replicate_design: ReplicateDesign | None = None
    #: a quasi-random design over the paper's unknowns (one more axis of points)
    design: DesignSpec | None = None
    exclusion: ExclusionSpec = ExclusionSpec()
    #: unit of analysis of the tests; default: condition
    unit: Literal["condition", "replicate"] | None = None

    @property
    def analysis_unit(self) -> str:
        """The unit the statistics use: ``condition`` unless the spec says ``replicate``."""
        return self.unit or "condition"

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
        drawn = self.replicate_design.draws if self.replicate_design is not None else {}
        for k in drawn:
            if not _KEY_RE.match(k):
                raise ValueError(f"replicate_design: {k!r} is not a dotted config path")
            if k in seen or k in self.seed_keys:
                where = seen.get(k, "seed_keys")
                raise ValueError(f"replicate_design: {k!r} is also varied by {where}")
        if self.unit == "replicate" and not drawn:
            raise ValueError(
                "unit: replicate needs a replicate_design with draws; replicates that differ "
                "only by seeds are not independent repetitions, so the condition is the unit"
            )
        for k in self.exclusion.reference:
            if k not in seen:
                raise ValueError(f"exclusion: reference key {k!r} is not a swept key")
        return self

    @property
    def drawn_keys(self) -> tuple[str, ...]:
        """Keys the replicate design draws, in spec order."""
        d = self.replicate_design
        return tuple(d.draws) if d is not None else ()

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


def replicate_draws(spec: SweepSpec) -> list[dict[str, Any]]:
    """Per replicate index: ``{dotted key: drawn value}`` of the replicate design.

    >>> s = SweepSpec.model_validate({"replicates": 2, "replicate_design": {"draws": {
    ...     "a": {"dist": "uniform", "low": 0, "high": 1, "scale": [1.0, 2.0]}}}})
    >>> [round(v / u, 12) for u, v in [d["a"] for d in replicate_draws(s)]]
    [2.0, 2.0]
    """
    d = spec.replicate_design
    if d is None:
        return [{} for _ in range(spec.replicates)]
    rng = np.random.default_rng(d.seed)
    draws = {k: dist.draw(rng, spec.replicates) for k, dist in d.draws.items()}
    return [{k: v[i] for k, v in draws.items()} for i in range(spec.replicates)]


# --------------------------------------------------------------------------- expansion
@dataclass(frozen=True)
class SweepTrial:
    """One expanded trial: which base trial, which point, which replicate."""

    index: int
    variant: str
    point: Mapping[str, Any]
    replicate: int
    config: TrialConfig
    #: values of the replicate design's drawn keys for this replicate
    drawn: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    #: the design point (``design_point`` and ``unknown:<name>`` columns), if any
    design: Mapping[str, Any] = dataclasses.field(default_factory=dict)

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
    #: The ``--set`` overrides applied to every trial (recorded in the manifest).
    overrides: tuple[str, ...] = ()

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
            overrides=self.overrides,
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
        where_loc, what = describe_error(err, TrialConfig, merged)
        loc = ".".join(str(p) for p in where_loc)
        for key, path in where.items():
            if loc == key or loc.startswith(key + ".") or key.startswith(loc + "."):
                line = lines.get(path)
                at = f" (line {line})" if line else ""
                raise ConfigError(f"{file}: {key_path(path)}{at}: {desc}: {loc}: {what}") from None
        validate_trial(merged, file=file, lines=lines, override_keys={})
        raise  # pragma: no cover - validate_trial raised already


def _spec_error(file: str, lines: Mapping[tuple, int], exc: ValidationError) -> ConfigError:
    err = exc.errors()[0]
    loc = tuple(err["loc"])
    msg = err.get("msg", "invalid").removeprefix("Value error, ")
    part = re.match(
        r"^(grid|zip|random\.params|seed_keys|replicate_design|design|unit|exclusion): (.*)$", msg
    )
    if not loc and part:  # a whole-spec check that names its part
        loc, msg = tuple(part.group(1).split(".")), part.group(2)
    path = ("sweep", *loc)
    line = line_of(lines, path)
    at = f" (line {line})" if line else ""
    if err.get("type") == "extra_forbidden":
        fields = sorted(SweepSpec.model_fields) if len(loc) == 1 else None
        msg = "unknown key" + (f"; expected one of {fields}" if fields else "")
    elif err.get("type") not in ("value_error", "assertion_error"):
        msg = describe_error(err)[1]
    return ConfigError(f"{file}: {key_path(path)}{at}: {msg}")


# --------------------------------------------------------------------------- bases, design
def _load_bases(path: Path, base: Any, file: str, lines: Mapping[tuple, int]) -> Experiment:
    """The base experiment, or several (``base: [a.yaml, b.yaml]``) as one: their trials in
    order (names must differ; e.g. both paper experiments, paired on every design point)."""
    files = base if isinstance(base, list) else [base]
    if not files or not all(isinstance(b, str) and b for b in files):
        raise ConfigError(
            f"{file}: base{at_line(lines, ('base',))}: expected a file path or a list of them"
        )
    exps = [load_experiment(path.parent / b) for b in files]
    if len(exps) == 1:
        return exps[0]
    seen: dict[str, str] = {}
    for b, e in zip(files, exps, strict=True):
        for t in e.trials:
            if t.name in seen:
                raise ConfigError(
                    f"{file}: base{at_line(lines, ('base',))}: trial {t.name!r} is in both "
                    f"{seen[t.name]} and {b}; the bases' trial names must differ"
                )
            seen[t.name] = b
    return Experiment(
        name="+".join(e.name for e in exps),
        description="; ".join(e.description for e in exps),
        source_path=exps[0].source_path,
        trials=tuple(t for e in exps for t in e.trials),
        raw={"bases": [e.raw for e in exps]},
    )


@dataclass(frozen=True)
class DesignPoints:
    """The expanded design: per point its index, config keys and table columns."""

    keys: tuple[str, ...] = ()
    points: tuple[dict[str, Any], ...] = ()
    columns: tuple[dict[str, Any], ...] = ()

    def rows(self) -> list[tuple[int | None, dict[str, Any], dict[str, Any]]]:
        """``(index, {key: value}, {column: value})`` per point; one empty row without one."""
        if not self.points:
            return [(None, {}, {})]
        return [(i, p, c) for i, (p, c) in enumerate(zip(self.points, self.columns, strict=True))]


def get_path(d: Mapping[str, Any], dotted: str) -> Any:
    """The value at ``dotted`` in a nested mapping (None where a level is missing)."""
    cur: Any = d
    for k in dotted.split("."):
        cur = cur.get(k) if isinstance(cur, Mapping) else None
    return cur


def design_points(
    spec: SweepSpec, path: Path, file: str, lines: Mapping[tuple, int]
) -> DesignPoints:
    """The spec's design over the unknowns file (none: one empty point); ConfigError naming
    ``sweep.design`` for an unknown name that the file does not declare."""
    d = spec.design
    if d is None:
        return DesignPoints()
    src = None if d.unknowns == "packaged" else path.parent / d.unknowns
    space = unk.load_unknowns(src)
    for part, names in (("only", d.only or []), ("exclude", d.exclude)):
        for i, n in enumerate(names):
            if n not in space.unknowns:
                where = ("sweep", "design", part, i)
                raise ConfigError(
                    f"{file}: {key_path(where)}{at_line(lines, where)}: no unknown {n!r} in "
                    f"{space.source}; expected one of {list(space.names)}"
                )
    chosen = [n for n in (d.only or space.names) if n not in d.exclude]
    space = space.subset(chosen)
    u = unk.design_matrix(len(space.names), d.n, method=d.method, seed=d.seed)
    points, cols = [], []
    for i, row in enumerate(u):
        vals = unk.to_values(space, row)
        points.append(unk.to_point(space, vals))
        cols.append({"design_point": i, **{f"{unk.COLUMN_PREFIX}{n}": v for n, v in vals.items()}})
    keys = tuple(points[0]) if points else ()
    return DesignPoints(keys, tuple(points), tuple(cols))


def load_sweep(
    path: Path, overrides: list[str] | None = None, design_n: int | None = None
) -> Sweep:
    """Load a sweep spec (embedded ``sweep:`` or own file with ``base:``), expand, validate.

    ``design_n`` replaces the design's ``n`` (``sweep --design-n``: the full design of a
    study whose file holds a reduced one; a Sobol' design of the same seed extends it).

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
                    f"{file}: {k}{at_line(lines, (k,))}: unknown key; "
                    f"expected one of {sorted(_OWN_FILE_KEYS)}"
                )
        exp = _load_bases(path, data["base"], file, lines)
        extra_defaults = data.get("defaults") or {}
        if not isinstance(extra_defaults, dict):
            raise ConfigError(
                f"{file}: defaults{at_line(lines, ('defaults',))}: expected a mapping"
            )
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
            f"{file}: sweep{at_line(lines, ('sweep',))}: expected a mapping "
            "with grid, zip, random or replicates"
        )
    if design_n is not None:
        if not isinstance(raw.get("design"), dict):
            raise ConfigError(f"{file}: --design-n: the sweep has no design: block to size")
        raw = {**raw, "design": {**raw["design"], "n": design_n}}
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        if design_n is not None and any(e["loc"][:1] == ("design",) for e in exc.errors()):
            msg = str(exc.errors()[0].get("msg", "")).removeprefix("Value error, ")
            raise ConfigError(f"{file}: --design-n {design_n}: {msg}") from None
        raise _spec_error(file, lines, exc) from None
    name = spec.name or str(default_name)
    if not isinstance(name, str) or "/" in name or not name.strip():
        raise ConfigError(f"{file}: sweep name {name!r}: expected a non-empty name without '/'")

    base_trials = list(exp.trials)
    design = design_points(spec, path, file, lines)
    if spec.variants is not None:
        known = [t.name for t in base_trials]
        for i, v in enumerate(spec.variants):
            if v not in known:
                raise ConfigError(
                    f"{file}: sweep.variants[{i}]{at_line(lines, ('sweep', 'variants', i))}: "
                    f"no trial named {v!r}; expected one of {known}"
                )
        base_trials = [t for t in base_trials if t.name in spec.variants]

    where: dict[str, tuple] = {k: ("sweep", "grid", k) for k in spec.grid}
    where.update({k: ("sweep", "zip", k) for k in spec.zip})
    if spec.random is not None:
        where.update({k: ("sweep", "random", "params", k) for k in spec.random.params})
    seed_where = {k: ("sweep", "seed_keys") for k in spec.seed_keys}
    draw_where = {k: ("sweep", "replicate_design", "draws", k) for k in spec.drawn_keys}
    for k in design.keys:
        if k in where or k in spec.seed_keys or k in draw_where:
            raise ConfigError(
                f"{file}: sweep.design{at_line(lines, ('sweep', 'design'))}: {k} is set by an "
                "unknown of the design and also varied elsewhere in the spec"
            )
    design_where = {k: ("sweep", "design") for k in design.keys}
    draws = replicate_draws(spec)
    short = _short_keys(spec.swept_keys)
    points = sweep_points(spec)
    reps = spec.replicates
    set_seeds = reps > 1 or spec.base_seed is not None
    sets = parse_overrides(overrides or [])
    varied = {**where, **(seed_where if set_seeds else {}), **draw_where, **design_where}
    for k, _ in sets:
        for key, at in varied.items():
            if k == key or key.startswith(k + ".") or k.startswith(key + "."):
                raise ConfigError(
                    f"{file}: --set {k}: the sweep varies {key} ({key_path(at)}"
                    f"{at_line(lines, at)}); a --set on it would be overridden, so it is refused: "
                    "change the sweep spec instead"
                )

    trials: list[SweepTrial] = []
    names: set[str] = set()
    for base_cfg in base_trials:
        start = base_cfg.model_dump(mode="json")
        if extra_defaults:
            start = deep_merge(start, extra_defaults)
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
        for point, (di, dpoint, dcols) in product(points, design.rows()):
            for rep in range(reps):
                d = json.loads(json.dumps(start))
                for k, v in point.items():
                    set_path(d, k, v)
                for k, v in dpoint.items():
                    set_path(d, k, fill_elements(v, get_path(start, k)))
                if set_seeds:
                    for k in spec.seed_keys:
                        set_path(d, k, seed0 + rep)
                for k, v in draws[rep].items():
                    set_path(d, k, v)
                d["name"] = trial_name(base_cfg.name, point, rep if reps > 1 else None, short)
                if di is not None:
                    d["name"] += f" d{di}"
                desc = ", ".join(f"{k}={_fmt_value(v)}" for k, v in point.items())
                if di is not None:
                    desc = f"{desc}, " * bool(desc) + f"design point {di}"
                cfg = _validate_expanded(
                    d, file=file, lines=lines,
                    where={**where, **seed_where, **draw_where, **design_where},
                    desc=f"trial {base_cfg.name!r} with {desc or 'no swept keys'}",
                )  # fmt: skip
                if cfg.name in names:
                    raise ConfigError(
                        f"{file}: sweep: two expanded trials share the name {cfg.name!r} "
                        "(repeated values in grid/zip/random?)"
                    )
                names.add(cfg.name)
                trials.append(
                    SweepTrial(len(trials), base_cfg.name, point, rep, cfg, draws[rep], dcols)
                )
    return Sweep(name, description, file, spec, raw, tuple(trials), tuple(overrides or ()))


def replicates_are_identical(sw: Sweep) -> bool:
    """True if replicates differ only in seeds that nothing random uses (no noise set).

    Only plant noise and the MLP initialisation consume seeds; quantisation is deterministic.
    """
    if sw.spec.replicates < 2 or sw.spec.drawn_keys:
        return False
    keys = set(sw.spec.seed_keys)
    for t in sw.trials:
        nz = t.config.plant.noise
        if "timing.seed" in keys and (nz.q_std > 0 or nz.dq_std > 0):
            return False
        if "controller.mlp.seed" in keys and t.config.controller.kind == "mlp":
            return False
    return True
