"""The registries' contracts: what every entry must do, one check per registry.

The same functions check a built-in entry (the tests run them over every registry) and a
plugin's entry (:mod:`scararepro.plugins` runs them when it loads the plugin, before the
config is validated). Each raises :class:`ContractError`, whose ``str()`` is one line
naming the entry and the clause it broke; each is deterministic (fixed grids and a fixed
seed, no hypothesis) and fast (milliseconds), so it can run at load time.

* :func:`check_saturation`: docs/model.md 2.1's saturation: finite and ``|s| <= 1`` on
  every finite input, odd, non-decreasing, unit slope at 0, ``s(+-inf) = +-1`` and close to
  it at 1e300, the numpy form keeps the shape, and the scalar form equals it to 2 ulp;
* :func:`check_observer`: the :class:`~scararepro.core.controllers.Observer` protocol
  with its shapes, finite values, inputs left alone, and determinism;
* :func:`check_metric`: a finite float of a trial's samples, deterministic, inputs left
  alone;
* :func:`check_effect`: the :class:`~scararepro.core.hardware.Effect` protocol with its
  shapes, finite values, inputs left alone, and determinism;
* :func:`check_trajectory`: ``(q, dq, ddq)`` of shape (N, 2), finite, the derivatives
  consistent, deterministic, ``t`` left alone.

Examples
--------
>>> from scararepro.core.saturation import SATURATIONS
>>> for entry in SATURATIONS.values():
...     check_saturation(entry)
>>> from scararepro.core.saturation import Saturation
>>> half = Saturation("half", lambda x: 0.5 * np.tanh(x), None, "", 0)
>>> check_saturation(half)  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
scararepro.core.contracts.ContractError: saturation 'half': slope at 0 is 0.5, expected 1 ...
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from scararepro.core.controllers import ControllerKind
from scararepro.core.hardware import HardwareEffect
from scararepro.core.metric_registry import Metric
from scararepro.core.saturation import Saturation
from scararepro.core.settings import ControllerSettings
from scararepro.core.trajectory_registry import TrajectoryKind


class ContractError(ValueError):
    """An entry that breaks its registry's contract; ``str()`` is one line."""


#: Step of the slope check: ``|s(h) / h - 1| <= SLOPE_TOL``. A saturation with ``s'(0) = 1``
#: and ``|s''| <= C`` near 0 has ``|s(h)/h - 1| <= C h / 2`` (for a kink in ``s'`` at 0, as
#: ``x / (1 + |x|)``, ``s(h)/h - 1 = -h``); 1e-6 at h = 1e-8 allows ``C`` up to 200, and the
#: roundoff of ``s(h) / h`` is ~1e-16.
SLOPE_H, SLOPE_TOL = 1e-8, 1e-6
#: ``|s(1e300) - 1| <= LIMIT_TOL``: "tends to 1", checked far out (``x / (1 + |x|)`` is 1 -
#: 1e-300 there), not at 1e3 where a slowly saturating function is still at 0.999.
LIMIT_X, LIMIT_TOL = 1e300, 1e-6


def _fail(what: str, msg: str) -> ContractError:
    return ContractError(f"{what}: {msg}")


def _grid() -> np.ndarray:
    """Finite test points: 0, a log grid from 1e-300 to the largest float, a dense [-10, 10]."""
    big = np.logspace(-300, 308, 400)
    pos = np.concatenate([big, [np.finfo(float).max], np.linspace(0.0, 10.0, 2001)[1:]])
    return np.unique(np.concatenate([-pos, [0.0], pos]))


def check_saturation(entry: Saturation) -> None:
    """Raise :class:`ContractError` unless ``entry`` is a saturation (docs/model.md 2.1)."""
    what = f"saturation {entry.name!r}"
    x = _grid()
    x_in = x.copy()
    try:
        y = np.asarray(entry.fn(x), dtype=float)
        y_inf = np.asarray(entry.fn(np.array([-np.inf, np.inf])), dtype=float)
        shaped = np.asarray(entry.fn(np.linspace(-3.0, 3.0, 12).reshape(3, 2, 2)))
    except Exception as exc:
        raise _fail(what, f"the numpy form raised {type(exc).__name__}: {exc}") from None
    if not np.array_equal(x, x_in):
        raise _fail(what, "the numpy form changed its argument")
    if y.shape != x.shape or shaped.shape != (3, 2, 2):
        raise _fail(what, f"the numpy form changed the shape ({x.shape} -> {y.shape})")
    bad = ~np.isfinite(y)
    if bad.any():
        i = int(np.argmax(bad))
        raise _fail(what, f"s({x[i]:.6g}) = {y[i]} is not finite")
    over = np.abs(y) > 1.0
    if over.any():
        i = int(np.argmax(over))
        raise _fail(what, f"not bounded by 1: |s({x[i]:.6g})| = {abs(y[i]):.17g}")
    y_neg = np.asarray(entry.fn(-x), dtype=float)
    odd = y_neg != -y
    if odd.any():
        i = int(np.argmax(odd))
        raise _fail(what, f"not odd: s({-x[i]:.6g}) = {y_neg[i]!r}, -s({x[i]:.6g}) = {-y[i]!r}")
    drop = np.diff(y) < 0.0
    if drop.any():
        i = int(np.argmax(drop))
        a, b = f"s({x[i]:.6g}) = {y[i]!r}", f"s({x[i + 1]:.6g}) = {y[i + 1]!r}"
        raise _fail(what, f"decreasing: {a} > {b}")
    h = np.array([SLOPE_H, -SLOPE_H])
    slope = np.asarray(entry.fn(h), dtype=float) / h
    if np.any(np.abs(slope - 1.0) > SLOPE_TOL):
        raise _fail(what, f"slope at 0 is {slope[0]:.6g}, expected 1 (s(h) / h at h = {SLOPE_H:g})")
    if not np.array_equal(y_inf, [-1.0, 1.0]):
        raise _fail(what, f"s(-inf), s(inf) = {y_inf[0]}, {y_inf[1]}; expected -1, 1")
    far = float(np.asarray(entry.fn(np.array(LIMIT_X))))
    if abs(far - 1.0) > LIMIT_TOL:
        raise _fail(what, f"does not tend to 1: s({LIMIT_X:g}) = {far!r}")
    if entry.scalar is not None:
        _check_scalar(what, entry, np.concatenate([x, [-np.inf, np.inf]]))


def _check_scalar(what: str, entry: Saturation, x: np.ndarray) -> None:
    """The scalar form (the compiled engine's) equals the numpy form (the reference's)
    to 2 ulp: numpy's SIMD ``tanh`` and libm's differ in the last place for some x."""
    scalar = entry.scalar
    assert scalar is not None
    want = np.asarray(entry.fn(x), dtype=float)
    for xi, wi in zip(x, want, strict=True):
        try:
            got = float(scalar(float(xi)))
        except Exception as exc:
            raise _fail(what, f"scalar({xi:.6g}) raised {type(exc).__name__}: {exc}") from None
        if not abs(got - wi) <= 2 * np.spacing(abs(wi)):
            raise _fail(what, f"scalar({xi:.6g}) = {got!r} but the numpy form gives {wi!r}")


#: The inputs every contract feeds: 2 joints, 60 samples of 1 ms, a fixed seed.
N_JOINTS, K_SAMPLES, DT, SEED = 2, 60, 1e-3, 20251218


def _inputs(n: int = N_JOINTS) -> tuple[np.ndarray, ...]:
    """Bounded sequences: ``|q| <= 1.2`` [rad], ``|dq| <= 2.4`` [rad/s], ``|s| <= 1``,
    ``|u| <= 5`` (over the observer's input range ``lo = (-1, -2), hi = (1, 2)``)."""
    rng = np.random.default_rng(SEED)
    q = rng.uniform(-1.2, 1.2, (K_SAMPLES, n))
    dq = rng.uniform(-2.4, 2.4, (K_SAMPLES, n))
    s = rng.uniform(-1.0, 1.0, (K_SAMPLES, n))
    u = rng.uniform(-5.0, 5.0, (K_SAMPLES, n))
    return q, dq, s, u


def _finite_shaped(what: str, name: str, x: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _fail(what, f"{name} is not an array of floats ({exc})") from None
    if a.shape != shape:
        raise _fail(what, f"{name} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise _fail(what, f"{name} is not finite: {a}")
    return a


def _methods(what: str, obj: Any, names: tuple[str, ...]) -> None:
    missing = [m for m in names if not callable(getattr(obj, m, None))]
    if missing:
        raise _fail(what, f"{type(obj).__name__} lacks the method(s) {', '.join(missing)}")


def _observer_run(what: str, entry: ControllerKind, cfg: ControllerSettings) -> list[Any]:
    n = N_JOINTS
    lo, hi = np.array([-1.0] * n + [-2.0] * n), np.array([1.0] * n + [2.0] * n)
    try:
        obs = entry.factory(cfg, lo.copy(), hi.copy())
    except Exception as exc:
        raise _fail(what, f"the factory raised {type(exc).__name__}: {exc}") from None
    _methods(what, obs, ("terms", "update", "weight_norms"))
    out: list[Any] = []
    for q, dq, s, u in zip(*_inputs(), strict=True):
        qbar = np.concatenate([q, dq])
        args = (s.copy(), qbar.copy(), u.copy())
        try:
            a, b = obs.terms(qbar)
            a = _finite_shaped(what, "terms(qbar)[0] (a)", a, (n,))
            b = _finite_shaped(what, "terms(qbar)[1] (B)", b, (n, n))
            obs.update(s, qbar, u, DT)
            w = _finite_shaped(what, "weight_norms()", obs.weight_norms(), (2,))
        except ContractError:
            raise
        except Exception as exc:
            raise _fail(what, f"raised {type(exc).__name__}: {exc}") from None
        if not all(np.array_equal(x, y) for x, y in zip(args, (s, qbar, u), strict=True)):
            raise _fail(what, "changed its arguments (s, qbar or u)")
        if np.any(w < 0.0):
            raise _fail(what, f"weight_norms() = {w} is negative")
        out.append((a.copy(), b.copy(), w))
    return out


def check_observer(entry: ControllerKind, cfg: ControllerSettings) -> None:
    """Raise :class:`ContractError` unless ``entry`` builds an
    :class:`~scararepro.core.controllers.Observer`: ``terms(qbar) -> (a (n,), B (n, n))``
    finite, ``update(s, qbar, u, dt)`` leaving its arguments alone, ``weight_norms()`` two
    finite non-negative floats, and two observers built alike giving bit-identical outputs
    on the same inputs. ``cfg`` is a controller section with ``kind = entry.name`` (the
    schema's defaults; a plugin's ``options`` at their defaults)."""
    what = f"controller kind {entry.name!r}"
    first = _observer_run(what, entry, cfg)
    again = _observer_run(what, entry, cfg)
    for k, (x, y) in enumerate(zip(first, again, strict=True)):
        if not all(np.array_equal(p, r) for p, r in zip(x, y, strict=True)):
            raise _fail(what, f"not deterministic: two observers built alike differ at sample {k}")


def _metric_signal(n: int = N_JOINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2 s at 1 ms: a decaying oscillating error and a command with a switching part."""
    t = np.linspace(0.0, 2.0, 2001)
    j = np.arange(1, n + 1)
    e = 0.05 * np.exp(-t)[:, None] * np.cos(3.0 * j * t[:, None])
    u = np.sin(t[:, None] * j) + 0.1 * np.sign(np.sin(200.0 * t))[:, None]
    return t, e, u


def check_metric(entry: Metric) -> None:
    """Raise :class:`ContractError` unless ``entry.fn(t, e, u)`` is a finite float of a
    typical trial's samples, the same twice, leaving its arguments alone."""
    what = f"metric {entry.name!r}"
    t, e, u = _metric_signal()
    args = (t.copy(), e.copy(), u.copy())
    values = []
    for _ in range(2):
        try:
            v = entry.fn(t, e, u)
        except Exception as exc:
            raise _fail(what, f"raised {type(exc).__name__}: {exc}") from None
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise _fail(what, f"returned {type(v).__name__}, expected a float")
        if not np.isfinite(float(v)):
            raise _fail(what, f"returned {v} on a finite trial")
        values.append(float(v))
    if not all(np.array_equal(x, y) for x, y in zip(args, (t, e, u), strict=True)):
        raise _fail(what, "changed its arguments (t, e or u)")
    if values[0] != values[1]:
        raise _fail(what, f"not deterministic: {values[0]!r} then {values[1]!r}")


def _effect_run(what: str, entry: HardwareEffect) -> list[Any]:
    n = N_JOINTS
    try:
        eff = entry.factory(dict(entry.options), DT, n)
    except Exception as exc:
        raise _fail(what, f"the factory raised {type(exc).__name__}: {exc}") from None
    _methods(what, eff, ("measure", "command"))
    out: list[Any] = []
    for k, (q, dq, _, u) in enumerate(zip(*_inputs(), strict=True)):
        args = (q.copy(), dq.copy(), u.copy())
        try:
            got = eff.measure(q, dq, k * DT)
            if not isinstance(got, tuple) or len(got) != 2:
                raise _fail(what, "measure(q, dq, t) must return the pair (q, dq)")
            qm = _finite_shaped(what, "measure(...)[0] (q)", got[0], (n,))
            dqm = _finite_shaped(what, "measure(...)[1] (dq)", got[1], (n,))
            ua = _finite_shaped(what, "command(u, t)", eff.command(u, k * DT), (n,))
        except ContractError:
            raise
        except Exception as exc:
            raise _fail(what, f"raised {type(exc).__name__}: {exc}") from None
        if not all(np.array_equal(x, y) for x, y in zip(args, (q, dq, u), strict=True)):
            raise _fail(what, "changed its arguments (q, dq or u)")
        out.append((qm.copy(), dqm.copy(), ua.copy()))
    return out


def check_effect(entry: HardwareEffect) -> None:
    """Raise :class:`ContractError` unless ``entry`` builds a
    :class:`~scararepro.core.hardware.Effect` (at its default options): ``measure`` and
    ``command`` return finite arrays of their inputs' shapes and leave them alone, and two
    effects built alike give bit-identical outputs on the same inputs."""
    what = f"hardware effect {entry.name!r}"
    for key, v in entry.options.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise _fail(what, f"option name {key!r} is not an identifier")
        if isinstance(v, bool) or not isinstance(v, int | float | tuple | list):
            raise _fail(what, f"option {key!r} default {v!r}: expected a number or a list of them")
    first, again = _effect_run(what, entry), _effect_run(what, entry)
    for k, (x, y) in enumerate(zip(first, again, strict=True)):
        if not all(np.array_equal(p, r) for p, r in zip(x, y, strict=True)):
            raise _fail(what, f"not deterministic: two effects built alike differ at sample {k}")


#: The trajectory contract's grid: 0 .. 6 s at 1 ms.
TRJ_T, TRJ_H = 6.0, 1e-3
#: ``|central difference - derivative| <= TRJ_RTOL (1 + max|derivative|)``: the central
#: difference of step h is off by ``h^2 / 6 max|x'''|``; for a reference of frequency w that
#: is ``(h w)^2 / 6`` relative, 1.7e-3 at w = 100 rad/s (16 Hz, beyond what the arm tracks).
#: A wrong derivative (a missing factor, a sign) is off by O(1).
TRJ_RTOL = 2e-3


def check_trajectory(entry: TrajectoryKind) -> None:
    """Raise :class:`ContractError` unless ``entry.fn(t, options)`` (at its default options)
    returns ``(q, dq, ddq)`` of shape (N, 2), finite, with ``dq`` and ``ddq`` the time
    derivatives of ``q`` and ``dq`` (central differences, :data:`TRJ_RTOL`), the same twice,
    leaving ``t`` alone; and works on one sample (``t`` of shape (1,))."""
    what = f"trajectory {entry.name!r}"
    t = np.arange(int(round(TRJ_T / TRJ_H)) + 1) * TRJ_H
    t_in = t.copy()
    outs = []
    for tt in (t, t, t[:1]):
        try:
            got = entry.fn(tt, dict(entry.options))
        except Exception as exc:
            raise _fail(what, f"raised {type(exc).__name__}: {exc}") from None
        if not isinstance(got, tuple) or len(got) != 3:
            raise _fail(what, "must return the triple (q, dq, ddq)")
        shape = (len(tt), N_JOINTS)
        names = ("q", "dq", "ddq")
        outs.append([_finite_shaped(what, n, x, shape) for n, x in zip(names, got, strict=True)])
    if not np.array_equal(t, t_in):
        raise _fail(what, "changed its argument t")
    if not all(np.array_equal(a, b) for a, b in zip(outs[0], outs[1], strict=True)):
        raise _fail(what, "not deterministic: two calls on the same t differ")
    q, dq, ddq = outs[0]
    for name, x, dx in (("dq", q, dq), ("ddq", dq, ddq)):
        fd = (x[2:] - x[:-2]) / (2 * TRJ_H)
        err = float(np.abs(fd - dx[1:-1]).max())
        tol = TRJ_RTOL * (1.0 + float(np.abs(dx).max()))
        if err > tol:
            raise _fail(
                what,
                f"{name} is not the derivative: off by {err:.3g} (tolerance {tol:.3g}) "
                "against the central difference",
            )


def check(registry: str, entry: Any, controller_for: Callable[[str], ControllerSettings]) -> None:
    """The contract of ``registry`` (:data:`CHECKED`) applied to ``entry``.

    ``controller_for(kind)`` gives the controller section an observer is built from (the
    schema's defaults with ``kind``); only the ``controller`` contract calls it.
    """
    # the contract reports a nan or inf itself: numpy's warnings about it are noise here
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        if registry == "controller":
            check_observer(entry, controller_for(entry.name))
        else:
            CHECKED[registry](entry)


#: The contract of each registry a plugin may add to (``controller`` takes a settings
#: object as well: :func:`check`).
CHECKED: dict[str, Callable[[Any], None]] = {
    "saturation": check_saturation,
    "metric": check_metric,
    "effect": check_effect,
    "trajectory": check_trajectory,
}
