"""The registry of added metrics: a scalar of a trial's samples under a name of its own.

:func:`scararepro.core.metrics.compute` returns the built-in metrics (eq. 48 and the
figures' quantities) and then one key per entry of :data:`METRICS`, so an added metric
reaches ``metrics.json`` of simulated and logged trials and every sweep table's column with
no other edit. It lives below the config (the plugin loader, :mod:`scararepro.plugins`,
checks what a plugin registers before the config is validated); register through
``scararepro.core.metrics.register_metric``, which is this module's function.

Examples
--------
>>> import numpy as np
>>> entry = register_metric("_doc_peak_u", lambda t, e, u: float(np.abs(u).max()))
>>> entry.fn(np.zeros(2), np.zeros((2, 2)), np.array([[1.0, -3.0], [0.0, 2.0]]))
3.0
>>> del METRICS["_doc_peak_u"]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: ``fn(t, e, u) -> float``: ``t`` [s] shape (N,), ``e`` the tracking error in the
#: configured ``metrics.units`` (rad or deg) shape (N, n), ``u`` the command shape (N, n).
MetricFn = Callable[[np.ndarray, np.ndarray, np.ndarray], float]


@dataclass(frozen=True)
class Metric:
    """One added metric.

    Attributes
    ----------
    name : its key in ``metrics.json`` (must not be a built-in key).
    fn : :data:`MetricFn`; a finite float for a finite trial, the same for the same
        samples, and it does not change its arguments (``core.contracts.check_metric``).
    unit : its unit, for the docs and the CLI (``""`` if none).
    description : one line.
    """

    name: str
    fn: MetricFn
    unit: str = ""
    description: str = ""


#: ``{name: Metric}``, in registration order (the order of the keys in ``metrics.json``).
METRICS: dict[str, Metric] = {}


def register_metric(name: str, fn: MetricFn, unit: str = "", description: str = "") -> Metric:
    """Add a metric (see :class:`Metric`); refuses to overwrite one."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"metric name {name!r}: expected a Python identifier")
    if name in METRICS:
        raise ValueError(f"metric {name!r} is already registered")
    entry = Metric(name, fn, unit, description)
    METRICS[name] = entry
    return entry
