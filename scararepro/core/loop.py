"""Which closed loop simulates a trial: the one place that chooses (run, sweep, Python API).

The reference loop :func:`scararepro.core.sim.simulate` and the compiled engine
:func:`scararepro.core.engine.simulate` are peers over the same scenario
(:mod:`scararepro.core.scenario`); this module stands above both. ``auto`` takes the compiled
loop when :func:`scararepro.core.engine.check_supported` passes, else the reference, and says why
in ``result.extra["engine_fallback"]``; the compiled engine (numba) is imported only when
it may be used. A described arm (``robot:``) has its own compiled loop,
:func:`scararepro.core.njoint_kernel.simulate`, chosen the same way.
"""

from __future__ import annotations

import time

from scararepro.config import TrialConfig
from scararepro.core.scenario import SimResult

#: The loops a user can ask for (``--engine``).
ENGINES = ("auto", "reference", "numba")


def run(
    cfg: TrialConfig, engine: str = "auto", progress=None, delta: bool = True
) -> tuple[SimResult, str]:
    """Simulate ``cfg`` with ``engine``.

    Parameters
    ----------
    cfg : a simulated trial.
    engine : ``auto`` (the compiled loop when it supports ``cfg``, else the reference),
        ``reference`` (:func:`scararepro.core.sim.simulate`) or ``numba`` (the compiled loop, or
        :class:`scararepro.core.engine.EngineUnsupported` with a one-line reason).
    progress : passed to the loop.
    delta : also compute the true mismatch ``delta`` of eq. (15) along the run (a series
        column; no metric reads it). A sweep that keeps no series passes False: it costs
        about half a 50 s trial's compiled loop.

    Returns
    -------
    (SimResult, str)
        The result and the name of the loop used, ``"numba"`` or ``"reference"``.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: expected one of {ENGINES}")
    if cfg.plugins:  # a worker process (spawn, Dask) loads the trial's plugins itself
        from scararepro.config import ensure_plugins

        ensure_plugins(cfg)
    if cfg.robot != "sr800":
        return _run_robot(cfg, engine, progress)
    reason = None
    if engine != "reference":
        from scararepro.core import engine as eng

        reason = eng.unsupported_reason(cfg)
        if reason is None:
            res = eng.simulate(cfg, progress=progress)
            return (_with_delta(cfg, res) if delta else res), "numba"
        if engine == "numba":
            raise eng.EngineUnsupported(reason)
    from scararepro.core.sim import simulate

    res = simulate(cfg, progress=progress)
    if reason is not None:
        res.extra["engine_fallback"] = reason
    return (_with_delta(cfg, res) if delta else res), "reference"


def unsupported_reason(cfg: TrialConfig) -> str | None:
    """Why no compiled loop runs ``cfg`` (one line), or None: the SR-800's kernel
    (:func:`scararepro.core.engine.unsupported_reason`) or, for a described arm, the n-joint
    one (:func:`scararepro.core.njoint_kernel.unsupported_reason`), as :func:`run` chooses.
    """
    if cfg.plugins:
        from scararepro.config import ensure_plugins

        ensure_plugins(cfg)
    if cfg.robot != "sr800":
        from scararepro.core import njoint_kernel as nk

        return nk.unsupported_reason(cfg)
    from scararepro.core import engine as eng

    return eng.unsupported_reason(cfg)


def _run_robot(cfg: TrialConfig, engine: str, progress) -> tuple[SimResult, str]:
    """A described arm: the compiled n-joint loop (:mod:`scararepro.core.njoint_kernel`)
    when it supports ``cfg`` and ``engine`` allows it, else the reference loop."""
    reason = None
    if engine != "reference":
        from scararepro.core import njoint_kernel as nk

        reason = nk.unsupported_reason(cfg)
        if reason is None:
            return nk.simulate(cfg, progress=progress), "numba"
        if engine == "numba":
            from scararepro.core.engine import EngineUnsupported

            raise EngineUnsupported(reason)
    from scararepro.core.sim import simulate

    res = simulate(cfg, progress=progress)
    if reason is not None:
        res.extra["engine_fallback"] = reason
    return res, "reference"


def _with_delta(cfg: TrialConfig, res: SimResult) -> SimResult:
    """``res`` with the true mismatch ``delta`` (eq. 15) of every sample, for both loops alike."""
    from scararepro.core.mismatch import delta_along_run

    if cfg.robot != "sr800":  # a described arm: eq. (15)'s delta is the SR-800's; left NaN
        return res
    res.delta = delta_along_run(cfg, res.t, res.q, res.dq, res.u)
    return res


def compile_seconds(cfg: TrialConfig, engine: str) -> float:
    """Compile (or load from cache) the engine if ``engine`` will use it for ``cfg``.

    Returns the seconds it took: the one-off cost of the first compiled trial of a process
    (0 afterwards, and 0 when the reference loop will run).
    """
    if engine == "reference":
        return 0.0
    t0 = time.perf_counter()
    if cfg.robot != "sr800":
        from scararepro.core import njoint_kernel as nk

        if nk.unsupported_reason(cfg) is not None:
            return 0.0
        return nk.warmup(cfg)
    from scararepro.core import engine as eng

    if engine == "auto" and not eng.available(cfg):
        return 0.0
    return time.perf_counter() - t0 + eng.warmup()
