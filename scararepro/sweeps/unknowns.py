"""The paper's unknowns as a space (``scararepro/data/unknowns.yaml``) and designs over it.

An unknown is one quantity the paper leaves open, with a range, the config key it sets and
the reason for the range (docs/model.md 7). :func:`load_unknowns` reads and checks the file
(one-line errors naming the file, the key and its line); :func:`design_matrix` draws a
seeded quasi-random design in the unit cube (Sobol' or Latin hypercube, scipy.stats.qmc);
:func:`to_values` maps a unit-cube row to each unknown's value and :func:`to_point` to the
config keys a trial gets (``{dotted key: value}``, per-joint keys assembled from the
unknowns that set their elements).

>>> space = load_unknowns()
>>> u = design_matrix(len(space.unknowns), 4, method="sobol", seed=1)
>>> u.shape, bool((u >= 0).all() and (u < 1).all())
((4, 20), True)
>>> vals = to_values(space, u[0])
>>> 1.0 <= vals["alpha_1"] <= 5.0 and vals["Ts"] in (0.0005, 0.001, 0.002)
True
>>> point = to_point(space, vals)
>>> len(point["controller.gains.alpha"]), len(point["controller.grnn.points"])
(2, 4)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from scararepro.config import ConfigError, at_line, describe_error, key_path, load_yaml

#: The packaged copy, relative to the package.
PACKAGED = "data/unknowns.yaml"
#: Table column of an unknown's value at a design point: ``unknown:<name>``.
COLUMN_PREFIX = "unknown:"
_KEY_CHARS = r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$"


def packaged_path() -> Traversable:
    """``scararepro/data/unknowns.yaml`` as shipped in the package."""
    return resources.files("scararepro").joinpath(PACKAGED)


class Unknown(BaseModel):
    """One open quantity of the paper: range, config key, mapping and reason."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    key: str = Field(pattern=_KEY_CHARS)
    index: int | list[int] | None = None
    low: float | None = None
    high: float | None = None
    scale: Literal["linear", "log"] = "linear"
    integer: bool = False
    step: float | None = Field(default=None, gt=0)
    values: list[float] | None = None
    times: list[float] | None = None
    reciprocal: bool = False
    unit: str = Field(min_length=1)
    reason: str = Field(min_length=10)

    @model_validator(mode="after")
    def _range(self) -> Unknown:
        if self.values is not None:
            if self.low is not None or self.high is not None:
                raise ValueError("give values or low/high, not both")
            if not self.values:
                raise ValueError("values needs a non-empty list")
        else:
            if self.low is None or self.high is None:
                raise ValueError("expected low and high (or values)")
            if not self.low < self.high:
                raise ValueError(f"expected low < high, got {self.low} and {self.high}")
            if self.scale == "log" and self.low <= 0:
                raise ValueError("scale log needs low > 0")
        if self.reciprocal and (self.values is None and (self.low or 0) <= 0):
            raise ValueError("reciprocal needs a range above 0")
        if isinstance(self.index, list) and (not self.index or min(self.index) < 0):
            raise ValueError("index needs non-negative element numbers")
        if isinstance(self.index, int) and self.index < 0:
            raise ValueError("index needs a non-negative element number")
        if self.index is not None and self.times is not None:
            raise ValueError("give index or times, not both")
        return self

    @property
    def indices(self) -> tuple[int, ...]:
        """The elements of the key this unknown sets (empty: the whole value)."""
        if self.index is None:
            return ()
        return (self.index,) if isinstance(self.index, int) else tuple(self.index)

    def value(self, u: float) -> float:
        """The unknown's value at ``u`` in [0, 1) (uniform, or uniform in log)."""
        if self.values is not None:
            return float(self.values[min(int(u * len(self.values)), len(self.values) - 1)])
        assert self.low is not None and self.high is not None
        if self.scale == "log":
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        if self.integer:
            # equal probability for each integer of [low, high] (rounding would halve the ends)
            lo, hi = math.ceil(self.low), math.floor(self.high)
            if self.scale == "log":
                edges = np.log(np.arange(lo, hi + 2) - 0.5)
                edges = (edges - edges[0]) / (edges[-1] - edges[0])
                return float(lo + min(int(np.searchsorted(edges, u, side="right")) - 1, hi - lo))
            return float(min(lo + int(u * (hi - lo + 1)), hi))
        if self.step is not None:
            v = min(max(round(v / self.step) * self.step, self.low), self.high)
        return float(v)


class UnknownsFile(BaseModel):
    """The whole file: a version and the unknowns by name."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    version: Literal[1]
    unknowns: dict[str, Unknown] = Field(min_length=1)


@dataclass(frozen=True)
class Space:
    """The loaded unknowns, in file order, and where they came from."""

    unknowns: Mapping[str, Unknown]
    source: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.unknowns)

    def subset(self, names: Sequence[str]) -> Space:
        """The space of ``names`` only (in file order)."""
        return Space({n: u for n, u in self.unknowns.items() if n in set(names)}, self.source)


def load_unknowns(path: Path | str | Traversable | None = None) -> Space:
    """Read and check an unknowns file (the packaged one when ``path`` is None).

    Raises :class:`scararepro.config.ConfigError` with one line naming the file, the key
    path and its line: a missing field, a range with ``low >= high``, or two unknowns setting
    the same element of a key. Elements of a per-joint key that no unknown sets keep the
    trial's own value (:func:`fill_elements`).
    """
    src = packaged_path() if path is None else path
    p = Path(str(src))
    data, lines = load_yaml(p)
    file = str(p)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: expected a mapping with 'version' and 'unknowns'")
    try:
        parsed = UnknownsFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        if err.get("type") == "extra_forbidden":
            msg = "unknown key"
        elif err.get("type") not in ("value_error", "assertion_error"):
            msg = describe_error(err)[1]
        raise ConfigError(f"{file}: {key_path(loc)}{_line(lines, loc)}: {msg}") from None
    owner: dict[tuple[str, int | None], str] = {}
    for name, u in parsed.unknowns.items():
        for i in u.indices or (None,):
            other = owner.get((u.key, i))
            whole = owner.get((u.key, None)) if i is not None else None
            taken = (
                other
                or whole
                or (
                    next((n for (k, j), n in owner.items() if k == u.key), None)
                    if i is None
                    else None
                )
            )
            if taken:
                at = ("unknowns", name, "key")
                raise ConfigError(
                    f"{file}: {key_path(at)}{at_line(lines, at)}: {u.key} is already set by "
                    f"unknown {taken!r}"
                )
            owner[(u.key, i)] = name
    return Space(parsed.unknowns, file)


def _line(lines: Mapping[tuple, int], loc: tuple) -> str:
    for n in range(len(loc), 0, -1):
        if loc[:n] in lines:
            return f" (line {lines[loc[:n]]})"
    return ""


def design_matrix(d: int, n: int, *, method: str, seed: int) -> np.ndarray:
    """``n`` seeded points in ``[0, 1)^d``: scrambled Sobol' (``sobol``) or Latin hypercube.

    Sobol' balance needs ``n`` a power of two (scipy warns otherwise; the caller checks).
    """
    from scipy.stats import qmc

    if method == "sobol":
        eng: qmc.QMCEngine = qmc.Sobol(d, scramble=True, seed=seed)
    elif method == "lhs":
        eng = qmc.LatinHypercube(d, seed=seed)
    else:  # pragma: no cover - the spec's Literal refuses it first
        raise ValueError(f"unknown design method {method!r}")
    return np.asarray(eng.random(n), dtype=float)


def to_values(space: Space, u_row: Sequence[float]) -> dict[str, float]:
    """Each unknown's value at one unit-cube row (columns in ``space.names`` order)."""
    return {n: space.unknowns[n].value(float(u)) for n, u in zip(space.names, u_row, strict=True)}


def to_point(space: Space, values: Mapping[str, float]) -> dict[str, Any]:
    """The config keys a trial gets at ``values`` (``{dotted key: value}``, in file order);
    an element of a per-joint key that no unknown sets is ``None`` (:func:`fill_elements`)."""
    point: dict[str, Any] = {}
    elems: dict[str, dict[int, float]] = {}
    for n, u in space.unknowns.items():
        v = values[n]
        if u.reciprocal:
            v = 1.0 / v
        out: Any = int(v) if u.integer else v
        if u.times is not None:
            out = [v * s for s in u.times]
        if u.indices:
            elems.setdefault(u.key, {}).update({i: out for i in u.indices})
            point.setdefault(u.key, None)
        else:
            point[u.key] = out
    for key, by_i in elems.items():
        point[key] = [by_i.get(i) for i in range(max(by_i) + 1)]
    return point


def fill_elements(value: Any, base: Any) -> Any:
    """``value`` with its ``None`` elements (set by no unknown) taken from ``base``, the
    trial's own value (a scalar per-joint value is the same on every joint).

    >>> fill_elements([None, 3.0], 2.0), fill_elements([1, None, None], [5, 6, 7, 8])
    ([2.0, 3.0], [1, 6, 7, 8])
    """
    if not isinstance(value, list) or None not in value:
        return value
    if isinstance(base, list | tuple):
        out = [b if i >= len(value) or value[i] is None else value[i] for i, b in enumerate(base)]
        return out + [v for v in value[len(base) :]]
    return [base if v is None else v for v in value]
