"""Saturation functions of the SMC law (eq. 12 and Fig. 2) as a registry of named entries.

Each entry maps ``x -> s(x)`` elementwise, with ``s`` odd, bounded by 1, non-decreasing and
``s'(0) = 1``. The control law applies it to ``b2 * r``. Add a variant with :func:`register`.

Examples
--------
>>> import numpy as np
>>> float(SATURATIONS["sin_atan"](np.array(1.0)))  # 1/sqrt(2)
0.7071067811865475
>>> sorted(SATURATIONS)
['sat', 'sin_atan', 'tanh']
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

SaturationFn = Callable[[np.ndarray], np.ndarray]

SATURATIONS: dict[str, SaturationFn] = {}
DESCRIPTIONS: dict[str, str] = {}


def register(name: str, fn: SaturationFn, description: str = "") -> SaturationFn:
    """Add a saturation ``fn`` under ``name``; refuses to overwrite an existing entry."""
    if name in SATURATIONS:
        raise ValueError(f"saturation {name!r} is already registered")
    SATURATIONS[name] = fn
    DESCRIPTIONS[name] = description
    return fn


def sat(x: np.ndarray) -> np.ndarray:
    """Hard saturation ``clip(x, -1, 1)``."""
    return np.clip(x, -1.0, 1.0)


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


register("sat", sat, "sat(x) = clip(x, -1, 1)")
register("tanh", np.tanh, "tanh(x)")
register("sin_atan", sin_atan, "sin(atan(x)) = x / sqrt(1 + x^2)  (eq. 12)")
