"""The registry of added reference trajectories: ``trajectory.space: <name>`` of a plugin.

The built-in references (``joint`` and ``cartesian`` Lissajous "8"s) are the schema's own
sections, computed by :mod:`scararepro.core.trajectories`; an entry here is any other
reference of the SR-800's two joints, computed by its function on the sample grid. Both
loops read the reference as arrays on that grid (``scenario.reference_arrays``), so the
compiled engine runs an added reference as it runs a built-in one.

It lives below the config (the schema validates ``trajectory.space`` and its ``options``
against it; the plugin loader checks an entry with ``core.contracts.check_trajectory``).

Examples
--------
>>> import numpy as np
>>> def hold(t, options):
...     q = np.tile(options["at"], (len(t), 1))
...     return q, np.zeros_like(q), np.zeros_like(q)
>>> entry = register_trajectory("_doc_hold", hold, {"at": (0.0, 1.2)})
>>> entry.fn(np.array([0.0, 1.0]), entry.options)[0].tolist()
[[0.0, 1.2], [0.0, 1.2]]
>>> del TRAJECTORIES["_doc_hold"]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

#: ``fn(t, options) -> (q, dq, ddq)``: ``t`` [s] shape (N,), ``options`` the entry's defaults
#: updated with the config's; each output shape (N, 2) [rad, rad/s, rad/s^2].
TrajectoryFn = Callable[[np.ndarray, Mapping[str, Any]], tuple[np.ndarray, np.ndarray, np.ndarray]]

#: ``trajectory.space`` values of the schema's own sections (not registrable).
BUILT_IN = ("joint", "cartesian")


@dataclass(frozen=True)
class TrajectoryKind:
    """One added reference.

    Attributes
    ----------
    name : its ``trajectory.space``.
    fn : :data:`TrajectoryFn`; finite, ``dq`` and ``ddq`` the derivatives of ``q`` and
        ``dq``, the same for the same ``t``, leaving ``t`` alone
        (``core.contracts.check_trajectory``).
    options : the options it takes and their defaults (``trajectory.options`` may set these
        keys only).
    description : one line.
    """

    name: str
    fn: TrajectoryFn
    options: Mapping[str, Any]
    description: str = ""


#: ``{space: TrajectoryKind}``; add one with :func:`register_trajectory`.
TRAJECTORIES: dict[str, TrajectoryKind] = {}


def register_trajectory(
    name: str, fn: TrajectoryFn, options: Mapping[str, Any] | None = None, description: str = ""
) -> TrajectoryKind:
    """Add a reference (see :class:`TrajectoryKind`); refuses to overwrite one or a built-in."""
    if name in TRAJECTORIES or name in BUILT_IN:
        raise ValueError(f"trajectory {name!r} is already registered")
    entry = TrajectoryKind(name, fn, dict(options or {}), description)
    TRAJECTORIES[name] = entry
    return entry
