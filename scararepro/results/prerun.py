"""The one check before anything runs: every door (``run``, ``run --dry-run``, ``sweep``,
``reproduce``, ``observe``) calls :func:`check_trials` on the trials it selected, so that a
config refused by one is refused by all, with the same line, before anything is written.

A simulated trial is refused (:class:`PreRunError`, one line naming the file, the trial
and the key) when its true plant cannot be simulated as configured
(:func:`scararepro.core.scenario.plant_problem`: a step too coarse for a joint mode or a
drive's lag, an option MuJoCo cannot represent) or when its Cartesian reference leaves the
arm's reach (:func:`scararepro.core.trajectories.unreachable`). Logged trials are read and
checked by :mod:`scararepro.results.logs` (the log is the input there, not the plant).

A value that the schema accepts but that no arm of this kind has (a 1e-300 Hz drive, a
1e300 Hz filter) runs, with a warning from :func:`plausibility_warnings`: one line per key,
with the range of :data:`PLAUSIBLE` (docs/model.md 2.9).

Examples
--------
>>> from scararepro.config import TrialConfig
>>> cfg = TrialConfig(name="slow", plant={"actuator": {"bandwidth": 1e-300}})
>>> print(*plausibility_warnings("exp.yaml", [cfg]))  # doctest: +NORMALIZE_WHITESPACE
exp.yaml: trial 'slow': plant.actuator.bandwidth = 1e-300 Hz is outside the plausible
range 0.01 .. 1e+05 Hz (docs/model.md 2.9); it runs as given
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from scararepro.core.scenario import plant_problem
from scararepro.core.trajectories import unreachable


class PreRunError(Exception):
    """A selected trial that cannot run; ``str()`` is one line naming file, trial and key."""


def trial_problem(cfg: Any) -> str | None:
    """Why the simulated trial ``cfg`` cannot run (one line naming the key), or None."""
    if getattr(cfg, "source", "sim") != "sim":
        return None
    why = plant_problem(cfg)
    if why:
        return why
    if getattr(cfg, "robot", "sr800") != "sr800":  # a described arm's reach: its IK, above
        return None
    why = unreachable(cfg.trajectory, cfg.timing.T, cfg.timing.Ts)
    return f"trajectory: {why}" if why else None


def _selected(trials: Iterable[Any], only: Sequence[str] | None) -> list[Any]:
    return [c for c in trials if only is None or c.name in only]


def check_trials(
    file: Any, trials: Iterable[Any], only: Sequence[str] | None = None, engine: str = "auto"
) -> None:
    """Raise :class:`PreRunError` for the first selected trial that cannot run.

    ``only`` names the selected trials (``run --trial`` / ``-k``); None selects all. Trials
    with the same plant, timing and reference are checked once. With ``engine="numba"``
    every selected trial must be one the compiled engine runs
    (:func:`scararepro.core.loop.unsupported_reason`: a plugin's observer or hardware
    effect, ... are not), so that none fails half-way through a run.
    """
    seen: set[str] = set()
    for cfg in _selected(trials, only):
        if getattr(cfg, "source", "sim") != "sim":
            continue
        if engine == "numba":
            from scararepro.core.loop import unsupported_reason

            why = unsupported_reason(cfg)
            if why:
                raise PreRunError(
                    f"{file}: trial {cfg.name!r}: --engine numba: {why} "
                    "(--engine auto runs it on the reference loop)"
                )
        key = repr((cfg.plant, cfg.timing.T, cfg.timing.Ts, cfg.timing.substeps, cfg.trajectory))
        if key in seen:
            continue
        seen.add(key)
        why = trial_problem(cfg)
        if why:
            raise PreRunError(f"{file}: trial {cfg.name!r}: {why}")


#: Plausible ranges of physical settings: ``key: (low, high, unit)``. Outside, a trial runs
#: with a warning (docs/model.md 2.9 lists them; a test holds the two to each other). A
#: pair field is checked per joint; zero (the option's "none") is not checked.
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "plant.actuator.bandwidth": (0.01, 1e5, "Hz"),
    "plant.actuator.rate_limit": (1e-3, 1e8, "1/s"),
    "plant.velocity.cutoff": (0.01, 1e6, "Hz"),
    "plant.elasticity.stiffness": (1.0, 1e9, "N m/rad"),
    "plant.elasticity.damping": (1e-6, 1e5, "N m s/rad"),
    "plant.elasticity.motor_inertia": (1e-7, 1e3, "kg m^2"),
    "plant.payload.mass": (1e-6, 1e3, "kg"),
    "plant.inertia_scale": (1e-3, 1e3, ""),
    "plant.friction.viscous_scale": (1e-3, 1e3, ""),
    "plant.friction.coulomb_scale": (1e-3, 1e3, ""),
    "plant.noise.q_std": (1e-12, 1.0, "rad"),
    "plant.noise.dq_std": (1e-12, 100.0, "rad/s"),
    "plant.quantisation.q_step": (1e-12, 1.0, "rad"),
    "plant.quantisation.dq_step": (1e-12, 100.0, "rad/s"),
    "timing.Ts": (1e-6, 1.0, "s"),
    "timing.T": (1e-3, 1e5, "s"),
}


def _value_at(cfg: Any, key: str) -> Any:
    cur = cfg
    for part in key.split("."):
        cur = getattr(cur, part, None)
        if cur is None:
            return None
    return cur


def _outside(v: Any, lo: float, hi: float) -> float | None:
    vals = v if isinstance(v, (tuple, list)) else (v,)
    for x in vals:
        if isinstance(x, (int, float)) and x != 0 and math.isfinite(x) and not lo <= x <= hi:
            return float(x)
    return None


def plausibility_warnings(
    file: Any, trials: Iterable[Any], only: Sequence[str] | None = None
) -> list[str]:
    """One warning line per key of :data:`PLAUSIBLE` that a selected trial sets outside
    its range (the first such trial named, with how many others do too)."""
    hits: dict[str, tuple[str, float, int]] = {}
    for cfg in _selected(trials, only):
        for key, (lo, hi, _unit) in PLAUSIBLE.items():
            if getattr(cfg, "source", "sim") != "sim" and key.startswith("timing."):
                continue
            x = _outside(_value_at(cfg, key), lo, hi)
            if x is None:
                continue
            first = hits.get(key)
            hits[key] = (cfg.name, x, 0) if first is None else (first[0], first[1], first[2] + 1)
    out = []
    for key, (name, x, more) in hits.items():
        lo, hi, unit = PLAUSIBLE[key]
        u = f" {unit}" if unit else ""
        others = f" (and {more} other trial{'s' if more > 1 else ''})" if more else ""
        out.append(
            f"{file}: trial {name!r}{others}: {key} = {x:.3g}{u} is outside the plausible range "
            f"{lo:.3g} .. {hi:.3g}{u} (docs/model.md 2.9); it runs as given"
        )
    return out
