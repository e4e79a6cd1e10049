"""Saturation functions of the SMC law (eq. 12 and Fig. 2): a registry of named entries.

Each entry maps ``x -> s(x)`` with ``s`` odd, bounded by 1, non-decreasing and
``s'(0) = 1``; the control law applies it to ``b2 * r``. An entry carries everything its
consumers need (:class:`Saturation`): the elementwise numpy form (the reference loop
``sim.py``), the scalar form (``scalar(x: float) -> float``, written with ``math`` only,
which the compiled loop ``engine.py`` compiles as it is), and a description (the docs).
Config validation (``saturation.kind``) reads the registry's names.

Adding a variant is one :func:`register` call (here, or in any module imported before the
run): give ``scalar`` alone and the numpy form is derived from it.

Examples
--------
>>> import numpy as np
>>> float(SATURATIONS["sin_atan"](np.array(1.0)))  # 1/sqrt(2)
0.7071067811865475
>>> {"sat", "tanh", "sin_atan"} <= set(SATURATIONS)  # the built-in ones (and any added)
True
>>> SATURATIONS["sat"].scalar(3.0)
1.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

SaturationFn = Callable[[np.ndarray], np.ndarray]
ScalarFn = Callable[[float], float]


@dataclass(frozen=True)
class Saturation:
    """One registered saturation.

    Attributes
    ----------
    name : its ``saturation.kind`` in configs.
    fn : elementwise numpy form, used by the reference loop.
    scalar : the same function on one float, in the subset of Python that numba compiles
        (``math`` functions, arithmetic, comparisons); the compiled engine runs it. None
        if the entry is not meant to be compiled: the engine then falls back to the
        reference loop (``--engine auto``) or refuses (``--engine numba``).
    description : one line for the docs and the report.
    code : position in the registry; the benchmark's C loop names it ``SAT_<NAME>``.
    """

    name: str
    fn: SaturationFn
    scalar: ScalarFn | None
    description: str
    code: int

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.fn(x)


#: ``{name: Saturation}``; an entry is callable like its numpy form.
SATURATIONS: dict[str, Saturation] = {}


class _Descriptions(Mapping[str, str]):
    """Read-only ``{name: description}`` view of :data:`SATURATIONS` (for older callers;
    new code reads ``SATURATIONS[name].description``)."""

    def __getitem__(self, name: str) -> str:
        return getattr(SATURATIONS[name], "description", "")

    def __iter__(self) -> Iterator[str]:
        return iter(SATURATIONS)

    def __len__(self) -> int:
        return len(SATURATIONS)


DESCRIPTIONS: Mapping[str, str] = _Descriptions()


def register(
    name: str,
    fn: SaturationFn | None = None,
    description: str = "",
    *,
    scalar: ScalarFn | None = None,
) -> Saturation:
    """Add a saturation under ``name``; refuses to overwrite an existing entry.

    Parameters
    ----------
    name : the ``saturation.kind`` that selects it.
    fn : elementwise numpy form; if None, ``numpy.vectorize(scalar)``.
    description : one line.
    scalar : float -> float form the compiled engine runs (numba-compilable); see
        :class:`Saturation`.

    Returns
    -------
    Saturation
        The new entry.
    """
    if name in SATURATIONS:
        raise ValueError(f"saturation {name!r} is already registered")
    if fn is None:
        if scalar is None:
            raise ValueError(f"saturation {name!r}: give fn, scalar or both")
        fn = np.vectorize(scalar, otypes=[float])
    entry = Saturation(name, fn, scalar, description, len(SATURATIONS))
    SATURATIONS[name] = entry
    return entry


def sat(x: np.ndarray) -> np.ndarray:
    """Hard saturation ``clip(x, -1, 1)``."""
    return np.clip(x, -1.0, 1.0)


def sat_scalar(x: float) -> float:
    """:func:`sat` of one float (nan stays nan, as ``numpy.clip``)."""
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


def sin_atan(x: np.ndarray) -> np.ndarray:
    """``sin(atan(x)) = x / sqrt(1 + x^2)`` (eq. 12), computed in the algebraic form.

    The denominator is ``hypot(1, x)``: ``1 + x * x`` overflows for ``|x| > ~1.3e154``
    and made the result 0 (and NaN at infinity) instead of +-1.

    >>> float(sin_atan(np.array(1e200))), float(sin_atan(np.array(-np.inf)))
    (1.0, -1.0)
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):  # inf / inf, replaced by sign(x) below
        y = x / np.hypot(1.0, x)
    return np.where(np.isinf(x), np.sign(x), y)


def sin_atan_scalar(x: float) -> float:
    """:func:`sin_atan` of one float."""
    if math.isinf(x):
        return 1.0 if x > 0.0 else -1.0
    return x / math.hypot(1.0, x)


def tanh_scalar(x: float) -> float:
    """``tanh`` of one float."""
    return math.tanh(x)


register("sat", sat, "sat(x) = clip(x, -1, 1)", scalar=sat_scalar)
register("tanh", np.tanh, "tanh(x)", scalar=tanh_scalar)
register("sin_atan", sin_atan, "sin(atan(x)) = x / sqrt(1 + x^2)  (eq. 12)", scalar=sin_atan_scalar)


def linear(x: np.ndarray) -> np.ndarray:
    """``s(x) = x``: no saturation (unbounded)."""
    return np.asarray(x, dtype=float)


def linear_scalar(x: float) -> float:
    """:func:`linear` of one float."""
    return x


#: The unbounded adaptation signal ``s(b2 r) = b2 r`` (``controller.adaptation_signal:
#: linear``), the control the weight-drift claim needs (docs/model.md 2.2). Not a saturation
#: (it is unbounded), so it is not in :data:`SATURATIONS` and no control law can use it.
LINEAR = Saturation("linear", linear, linear_scalar, "s(x) = x (unbounded; adaptation only)", -1)


def adaptation_saturation(kind: str, signal: str) -> Saturation | None:
    """The function that drives eqs. (29)-(30) for ``controller.adaptation_signal``.

    ``saturation``: the law's own ``kind``; ``linear``: :data:`LINEAR`; otherwise the
    registered saturation named ``signal`` (``sin_atan``). None when unknown.

    >>> [adaptation_saturation("tanh", s).name for s in ("saturation", "linear", "sin_atan")]
    ['tanh', 'linear', 'sin_atan']
    """
    if signal == "saturation":
        return SATURATIONS.get(kind)
    if signal == "linear":
        return LINEAR
    return SATURATIONS.get(signal)
