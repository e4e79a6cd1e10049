"""The saturated SMC of eq. (13) and its observers of the model mismatch (eq. 19).

Control law (``law_form="paper"``, eq. 13 with the observer's compensation)::

    u = N^(q, dq) + M^(q) (ddq_ref - b1 s(b2 r) - xi sign(r) - delta^)

``law_form="textbook"`` also subtracts ``alpha de`` inside the bracket, so that the exact-
model closed loop is ``dr = -b1 s(b2 r) - xi sign(r)`` instead of eq. (14).

Every observer writes its estimate as ``delta^ = a(qbar) + B(q) u`` (eq. 19: the
``phi_MN^T Psi`` term is ``a``; the ``phi_M^T chi u`` term is ``B u``). Because ``delta^``
depends on ``u`` and ``u`` on ``delta^``, the law is solved explicitly:
``(I + M^ B) u = v - M^ a`` (``loop="solve"``), or ``delta^`` uses the previous sample's
``u`` (``loop="previous"``). Weights follow eqs. (29)-(30) by forward Euler at ``Ts``.

Registries (one entry per variant, each with what every consumer needs):

* :data:`CONTROLLERS`: ``controller.kind`` -> :class:`ControllerKind` (observer factory,
  the name of its config section in ``ControllerConfig``, its compiled-engine code);
* :data:`ROBUST_LAWS`: ``controller.robust.kind`` -> :class:`RobustLaw`;
* :data:`LAW_FORMS`, :data:`LOOPS`: ``controller.law_form`` and ``controller.loop``.

The config schema validates those keys against these names, and the compiled engine
(``engine.py``) reads its codes from them; an entry with ``engine_code=None`` runs on the
reference loop only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from itertools import product
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from scararepro.core.model import ArmParams, bias, mass_matrix, nominal_params, with_dynamics
from scararepro.core.saturation import SATURATIONS, SaturationFn, adaptation_saturation

if TYPE_CHECKING:  # the schema validates its kinds against the registries below
    from scararepro.core.settings import (
        ControllerSettings,
        GRNNSettings,
        MLPSettings,
        RobustSettings,
    )

#: Smallest span [rad or rad/s] of an observer input: a coordinate the reference keeps
#: (nearly) constant is scaled as if it spanned this much, not blown up by 1/span.
RANGE_FLOOR = 0.1

#: Below this |det(I + M^ B)| the explicit solve is refused and the previous u is used.
LOOP_DET_MIN = 0.1


class Observer(Protocol):
    """What the SMC needs from an estimator of the mismatch ``delta`` (eq. 15)."""

    def terms(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(a, B)`` with ``delta^ = a + B u``; shapes (2,) and (2, 2)."""
        ...

    def update(self, s: np.ndarray, qbar: np.ndarray, u: np.ndarray, dt: float) -> None:
        """Advance the weights one sample with adaptation signal ``s`` (eqs. 29-30)."""
        ...

    def weight_norms(self) -> tuple[float, float]:
        """Frobenius norms of the ``a``-weights and the ``B``-weights."""
        ...


class NoObserver:
    """Non-adaptive SMC: ``delta^ = 0`` (on ``n`` joints)."""

    def __init__(self, n: int = 2) -> None:
        self.n = n

    def terms(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(self.n), np.zeros((self.n, self.n))

    def update(self, s: np.ndarray, qbar: np.ndarray, u: np.ndarray, dt: float) -> None:
        return None

    def weight_norms(self) -> tuple[float, float]:
        return 0.0, 0.0


def _step_plain(w: np.ndarray, step: np.ndarray, gain: float, dt: float, rb, s) -> None:
    w += step


def _step_sigma(w: np.ndarray, step: np.ndarray, gain: float, dt: float, rb, s) -> None:
    w += step - (dt * gain * rb.sigma) * w


def _step_emod(w: np.ndarray, step: np.ndarray, gain: float, dt: float, rb, s) -> None:
    w += step - (dt * gain * rb.nu * float(np.linalg.norm(s))) * w


def _step_projection(w: np.ndarray, step: np.ndarray, gain: float, dt: float, rb, s) -> None:
    w += step
    n = float(np.linalg.norm(w))
    if n > rb.bound:  # pragma: no mutate
        w *= rb.bound / n


def _deadzone_holds(rb, r: np.ndarray) -> bool:
    return float(np.max(np.abs(r))) < rb.d0


@dataclass(frozen=True)
class RobustLaw:
    """A robust modification of the weight laws (29)-(30) (``controller.robust.kind``).

    Attributes
    ----------
    name : its ``kind``.
    step : ``step(w, dW, gain, dt, robust, s)`` applies the nominal step ``dW`` to ``w``
        in place, modified.
    param : the ``RobustAdaptation`` field that must be > 0 for this kind, or None.
    holds : ``holds(robust, r) -> bool``: True stops every update this sample (dead zone).
    engine_code : the compiled engine's code (``engine.R_*``), None if not compiled.
    description : one line.
    """

    name: str
    step: Callable[..., None]
    param: str | None
    holds: Callable[[Any, np.ndarray], bool] | None
    engine_code: int | None
    description: str = ""


ROBUST_LAWS: dict[str, RobustLaw] = {
    r.name: r
    for r in (
        RobustLaw("none", _step_plain, None, None, 0, "W += dW (the paper's laws)"),
        RobustLaw("sigma", _step_sigma, "sigma", None, 1, "sigma-modification (leakage)"),
        RobustLaw("emod", _step_emod, "nu", None, 2, "e-modification"),
        RobustLaw("deadzone", _step_plain, "d0", _deadzone_holds, 3, "no update in |r| < d0"),
        RobustLaw("projection", _step_projection, "bound", None, 4, "||W||_F <= bound"),
    )
}


def adapt(w: np.ndarray, step: np.ndarray, gain: float, dt: float, rb, s: np.ndarray) -> None:
    """Apply one weight step ``step`` (the nominal ``gain dt regressor s``) to ``w`` in place,
    with the robust modification ``rb`` (:class:`scararepro.config.RobustAdaptation`, or
    None for none) as its :data:`ROBUST_LAWS` entry says.

    ``kind = none`` is exactly ``w += step``. ``deadzone`` is applied by the caller (no
    update at all inside the zone), so here it is the nominal step.
    """
    law = ROBUST_LAWS["none"] if rb is None else ROBUST_LAWS[rb.kind]
    law.step(w, step, gain, dt, rb, s)


@dataclass(frozen=True)
class Choice:
    """A named option of the control law (``law_form``, ``loop``) and its engine code."""

    name: str
    engine_code: int
    description: str = ""


#: ``controller.law_form``: eq. (13) as printed, or also cancelling ``alpha de``.
LAW_FORMS: dict[str, Choice] = {
    "paper": Choice("paper", 0, "eq. (13) as printed (closed loop eq. 14)"),
    "textbook": Choice("textbook", 1, "also subtracts alpha de: dr = -b1 s(b2 r) - xi sign(r)"),
}
#: ``controller.loop``: how the algebraic loop ``u <-> delta^`` is closed.
LOOPS: dict[str, Choice] = {
    "solve": Choice("solve", 0, "exact 2x2 solve of (I + M^ B) u = v - M^ a"),
    "previous": Choice("previous", 1, "delta^ uses the previous sample's u"),
}


def _grid(lo: np.ndarray, hi: np.ndarray, points: tuple[int, ...], margin: float):
    """Centres (in scaled units) and the scale per coordinate of a regular grid."""
    span = np.maximum(hi - lo, RANGE_FLOOR)
    lo = lo - margin * span
    hi = hi + margin * span
    pts = np.asarray(points)
    spacing = np.where(pts > 1, (hi - lo) / np.maximum(pts - 1, 1), hi - lo)
    axes = [np.linspace(0.0, (n - 1), n) if n > 1 else np.array([0.5]) for n in points]
    centres = np.array(list(product(*axes)), dtype=float)
    return centres, lo, spacing


def _along_reference(
    samples: np.ndarray, lo: np.ndarray, hi: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (scaled), origin and scale of ``count`` neurons placed along the reference.

    The centres are ``count`` of the reference's samples, evenly spaced in time. Each
    coordinate is scaled by its span over the reference (at least :data:`RANGE_FLOOR`) and
    then by the mean distance between consecutive centres, so that a ``spread`` of 1 is
    one centre-to-centre step, as it is one grid spacing on a grid.
    """
    span = np.maximum(hi - lo, RANGE_FLOOR)
    idx = np.unique(np.linspace(0, len(samples) - 1, count).round().astype(int))
    x = (samples[idx] - lo) / span
    step = float(np.mean(np.linalg.norm(np.diff(x, axis=0), axis=1))) if len(x) > 1 else 1.0
    step = step if step > 0.0 else 1.0
    scale = span * step
    return (samples[idx] - lo) / scale, lo, scale


def normalised_gaussians(x: np.ndarray, centres: np.ndarray, spread: float) -> np.ndarray:
    """``exp(-||x - z_i||^2 / (2 rho^2)) / sum_j exp(...)`` for scaled ``x`` (eq. 19, Psi).

    The maximum exponent is subtracted first, so the result is finite for any finite x.
    """
    d2 = np.sum((centres - x) ** 2, axis=1)
    z = -d2 / (2.0 * spread * spread)
    w = np.exp(z - z.max())
    return w / w.sum()


@dataclass
class GRNNObserver:
    """GRNN of eq. (19): ``delta^_i = W_MN[:, i] . Psi(qbar) + sum_j W_M[:, i, j] . chi(q) u_j``."""

    cfg: GRNNSettings
    lo: np.ndarray
    hi: np.ndarray
    b3: float
    b4: float
    robust: RobustSettings | None = None
    #: ``qbar`` samples along the reference, shape (K, 2n): needed for ``centres: reference``.
    reference: np.ndarray | None = None
    centres: np.ndarray = field(init=False)
    origin: np.ndarray = field(init=False)
    scale: np.ndarray = field(init=False)
    chi_centres: np.ndarray = field(init=False)
    chi_origin: np.ndarray = field(init=False)
    chi_scale: np.ndarray = field(init=False)
    w_mn: np.ndarray = field(init=False)
    w_m: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = len(self.lo) // 2
        self.n = n
        if self.cfg.centres == "reference":
            if self.reference is None:
                raise ValueError("controller.grnn.centres 'reference' needs the reference")
            k_psi, k_chi = self.cfg.reference_points
            self.centres, self.origin, self.scale = _along_reference(
                self.reference, self.lo, self.hi, k_psi
            )
            self.chi_centres, self.chi_origin, self.chi_scale = _along_reference(
                self.reference[:, :n], self.lo[:n], self.hi[:n], k_chi
            )
        else:
            self.centres, self.origin, self.scale = _grid(
                self.lo, self.hi, self.cfg.points, self.cfg.margin
            )
            self.chi_centres, self.chi_origin, self.chi_scale = _grid(
                self.lo[:n], self.hi[:n], self.cfg.chi_points, self.cfg.margin
            )
        self.w_mn = np.zeros((len(self.centres), n))
        self.w_m = np.zeros((len(self.chi_centres), n, n))
        self._off_diagonal = ~np.eye(n, dtype=bool)
        self._last_psi: tuple[np.ndarray, np.ndarray] | None = None
        self._last_chi: tuple[np.ndarray, np.ndarray] | None = None

    def psi(self, qbar: np.ndarray) -> np.ndarray:
        last = self._last_psi
        if last is not None and np.array_equal(last[0], qbar):  # terms, then update: once
            return last[1]
        out = normalised_gaussians((qbar - self.origin) / self.scale, self.centres, self.cfg.spread)
        self._last_psi = (qbar.copy(), out)
        return out

    def chi(self, q: np.ndarray) -> np.ndarray:
        last = self._last_chi
        if last is not None and np.array_equal(last[0], q):
            return last[1]
        x = (q - self.chi_origin) / self.chi_scale
        out = normalised_gaussians(x, self.chi_centres, self.cfg.spread)
        self._last_chi = (q.copy(), out)
        return out

    def terms(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.w_mn.T @ self.psi(qbar)
        b = np.einsum("k,kij->ij", self.chi(qbar[: self.n]), self.w_m)
        if self.cfg.input_coupling == "diagonal":
            b = np.diag(np.diag(b))
        return a, b

    def update(self, s: np.ndarray, qbar: np.ndarray, u: np.ndarray, dt: float) -> None:
        # eq. (29): d/dt W_MN[:, i] = b3 s_i Psi ; eq. (30): d/dt W_M[:, i, j] = b4 s_i chi u_j
        adapt(self.w_mn, dt * self.b3 * np.outer(self.psi(qbar), s), self.b3, dt, self.robust, s)
        g = dt * self.b4 * np.einsum("k,i,j->kij", self.chi(qbar[: self.n]), s, u)
        if self.cfg.input_coupling == "diagonal":
            g[:, self._off_diagonal] = 0.0
        adapt(self.w_m, g, self.b4, dt, self.robust, s)

    def weight_norms(self) -> tuple[float, float]:
        return float(np.linalg.norm(self.w_mn)), float(np.linalg.norm(self.w_m))


@dataclass
class MLPObserver:
    """One-hidden-layer tanh MLP: ``h = tanh(W1 x + c)``, ``a = Wa^T h``, ``B_ij = WB_ij . h``.

    The output weights follow eqs. (29)-(30) with ``h`` as regressor; the hidden layer
    follows the gradient of ``s^T delta^`` (backpropagation of the same signal) with
    gain ``hidden_gain``. Inputs are scaled to [-1, 1] over the reference's range.
    """

    cfg: MLPSettings
    lo: np.ndarray
    hi: np.ndarray
    b3: float
    b4: float
    robust: RobustSettings | None = None
    w1: np.ndarray = field(init=False)
    c: np.ndarray = field(init=False)
    wa: np.ndarray = field(init=False)
    wb: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.cfg.seed)
        h = self.cfg.hidden
        n = len(self.lo) // 2
        self.mid = 0.5 * (self.lo + self.hi)
        self.half = np.maximum(0.5 * (self.hi - self.lo), 0.5 * RANGE_FLOOR)
        self.w1 = rng.normal(0.0, self.cfg.init_scale / 2.0, size=(h, 2 * n))
        self.c = rng.uniform(-1.0, 1.0, size=h)
        self.wa = np.zeros((h, n))
        self.wb = np.zeros((h, n, n))
        # "sqrt_width": ||h|| <= 1 like the normalised GRNN basis (||Psi|| <= 1), so that the
        # same b3, b4 give both observers the same bound on their adaptation rate.
        self.feature_scale = 1.0 / np.sqrt(h) if self.cfg.feature_scaling == "sqrt_width" else 1.0

    def _hidden(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = (qbar - self.mid) / self.half
        return x, np.tanh(self.w1 @ x + self.c) * self.feature_scale

    def terms(self, qbar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, h = self._hidden(qbar)
        return self.wa.T @ h, np.einsum("k,kij->ij", h, self.wb)

    def update(self, s: np.ndarray, qbar: np.ndarray, u: np.ndarray, dt: float) -> None:
        x, h = self._hidden(qbar)
        # sensitivity of s^T delta^ to h, before the output weights move
        dh = self.wa @ s + np.einsum("kij,i,j->k", self.wb, s, u)
        adapt(self.wa, dt * self.b3 * np.outer(h, s), self.b3, dt, self.robust, s)
        adapt(self.wb, dt * self.b4 * np.einsum("k,i,j->kij", h, s, u), self.b4, dt, self.robust, s)
        if self.cfg.hidden_gain > 0.0:
            th = h / self.feature_scale  # the unscaled tanh activations
            g = dt * self.cfg.hidden_gain * dh * self.feature_scale * (1.0 - th * th)
            self.w1 += np.outer(g, x)
            self.c += g

    def weight_norms(self) -> tuple[float, float]:
        return float(np.linalg.norm(self.wa)), float(np.linalg.norm(self.wb))


#: ``factory(cfg, lo, hi) -> Observer``; the GRNN's also takes ``reference=`` (its centres
#: along the reference, ``grnn.centres: reference``).
ObserverFactory = Callable[..., Observer]


@dataclass(frozen=True)
class ControllerKind:
    """One ``controller.kind``: an observer of the mismatch and where its settings live.

    Attributes
    ----------
    name : its ``controller.kind``.
    factory : ``factory(controller_cfg, lo, hi) -> Observer``; ``lo, hi`` is the range of
        ``[q1, q2, dq1, dq2]`` over the reference.
    section : the ``ControllerConfig`` field holding its settings (``grnn``, ``mlp``), or
        None. A new section is declared with ``config.optional_section`` so that the
        config hashes of other trials do not change.
    engine_code : code of its implementation in the compiled loop (``engine.OBS_*``);
        None runs it on the reference loop only.
    description : one line.
    options : for a kind without a section of ``ControllerConfig`` (a plugin's observer),
        the settings it takes and their defaults: ``controller.options`` may set these
        keys only, and the factory reads the merged values from ``cfg.options``. None:
        it takes no ``controller.options``.
    """

    name: str
    factory: ObserverFactory
    section: str | None
    engine_code: int | None
    description: str = ""
    options: Mapping[str, Any] | None = None


#: ``{kind: ControllerKind}``; add one with :func:`register_controller`.
CONTROLLERS: dict[str, ControllerKind] = {}


def register_controller(
    name: str,
    factory: ObserverFactory,
    section: str | None = None,
    engine_code: int | None = None,
    description: str = "",
    options: Mapping[str, Any] | None = None,
) -> ControllerKind:
    """Add a controller kind (see :class:`ControllerKind`); refuses to overwrite one."""
    if name in CONTROLLERS:
        raise ValueError(f"controller kind {name!r} is already registered")
    opts = None if options is None else dict(options)
    entry = ControllerKind(name, factory, section, engine_code, description, opts)
    CONTROLLERS[name] = entry
    return entry


register_controller(
    "smc", lambda cfg, lo, hi: NoObserver(len(lo) // 2), None, 0, "non-adaptive SMC"
)


def _grnn(cfg: ControllerSettings, lo, hi, reference: np.ndarray | None = None) -> GRNNObserver:
    return GRNNObserver(cfg.grnn, lo, hi, cfg.gains.b3, cfg.gains.b4, cfg.robust, reference)


register_controller(
    "grnn",
    _grnn,
    "grnn",
    1,
    "GRNN observer of eq. (19)",
)
register_controller(
    "mlp",
    lambda cfg, lo, hi: MLPObserver(cfg.mlp, lo, hi, cfg.gains.b3, cfg.gains.b4, cfg.robust),
    "mlp",
    2,
    "one-hidden-layer tanh MLP observer",
)


def sliding_variable(e: np.ndarray, de: np.ndarray, alpha) -> np.ndarray:
    """``r = de + alpha e`` (eq. 6), per joint.

    >>> sliding_variable(np.array([1.0, -1.0]), np.array([0.5, 0.5]), (2.0, 3.0))
    array([ 2.5, -2.5])
    """
    return de + np.asarray(alpha) * e


def loop_singular(m: np.ndarray, b: np.ndarray) -> bool:
    """True when ``I + M^ B`` is too close to singular to solve the algebraic loop.

    ``|det(I + M^ B)| < LOOP_DET_MIN``: the controller then takes ``delta^`` from the
    previous sample's ``u`` instead (counted as a loop fallback).
    """
    n = len(m)
    k = np.eye(n) + m @ b
    if n != 2:
        return bool(abs(np.linalg.det(k)) < LOOP_DET_MIN)
    return bool(abs(k[0, 0] * k[1, 1] - k[0, 1] * k[1, 0]) < LOOP_DET_MIN)


def solve_loop(m: np.ndarray, b: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """``u`` with ``(I + M^ B) u = rhs`` (Cramer's rule on 2 joints, LU on more), or None
    if :func:`loop_singular`."""
    if loop_singular(m, b):
        return None
    n = len(m)
    k = np.eye(n) + m @ b
    if n != 2:
        return np.linalg.solve(k, rhs)
    det = k[0, 0] * k[1, 1] - k[0, 1] * k[1, 0]
    return np.array(
        [(k[1, 1] * rhs[0] - k[0, 1] * rhs[1]) / det, (-k[1, 0] * rhs[0] + k[0, 0] * rhs[1]) / det]
    )


class NominalModel(Protocol):
    """The controller's model of the arm (eqs. 3-4): ``M^(q)`` and ``N^(q, dq)``."""

    @property
    def n(self) -> int: ...

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class AnalyticNominal:
    """The SR-800's nominal model, eq. (4) (:func:`scararepro.core.model.nominal_params`)."""

    params: ArmParams
    n: int = 2

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return mass_matrix(q, self.params)

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return bias(q, dq, self.params)


@dataclass
class ControlOutput:
    u: np.ndarray
    delta_hat: np.ndarray
    loop_fallback: bool


def nominal_model(cfg: ControllerSettings) -> ArmParams:
    """The controller's nominal model: eq. (4) with ``model_coriolis``, and the arm's own
    numbers where ``controller.nominal`` gives them (:func:`~scararepro.core.model.with_dynamics`).
    """
    consistent = cfg.model_coriolis == "consistent"
    return with_dynamics(nominal_params(cfg.model_coriolis), cfg.nominal, consistent)


@dataclass
class SMC:
    """Discrete-time saturated SMC with an observer; holds the observer's state.

    Parameters
    ----------
    cfg : the controller section of a trial config.
    saturation : name in :data:`scararepro.core.saturation.SATURATIONS`.
    lo, hi : range of ``[q1, q2, dq1, dq2]`` over which the observer's inputs are scaled.
    """

    cfg: ControllerSettings
    saturation: str
    lo: np.ndarray
    hi: np.ndarray
    #: The nominal model; None: the SR-800's eq. (4) (``model_coriolis``).
    nominal: NominalModel | None = None
    #: ``qbar`` samples along the reference (for ``grnn.centres: reference``).
    reference: np.ndarray | None = None
    model: ArmParams | None = field(init=False)
    sat: SaturationFn = field(init=False)
    adapt_sat: SaturationFn = field(init=False)
    observer: Observer = field(init=False)
    u_prev: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.model = None
        nominal: NominalModel
        if self.nominal is None:
            self.model = nominal_model(self.cfg)
            nominal = AnalyticNominal(self.model)
        else:
            nominal = self.nominal
        self.nominal = nominal
        n = nominal.n
        self.sat = SATURATIONS[self.saturation]
        asat = adaptation_saturation(self.saturation, self.cfg.adaptation_signal)
        assert asat is not None  # the config validated both names
        self.adapt_sat = asat
        kind = CONTROLLERS[self.cfg.kind]
        if kind.section == "grnn" and self.cfg.grnn.centres == "reference":
            self.observer = kind.factory(self.cfg, self.lo, self.hi, reference=self.reference)
        else:
            self.observer = kind.factory(self.cfg, self.lo, self.hi)
        g = self.cfg.gains
        self.alpha = np.asarray(g.vector("alpha", n))
        self.xi = np.asarray(g.vector("xi", n))
        self.b1 = g.b1 if isinstance(g.b1, int | float) else np.asarray(g.vector("b1", n))
        self.b2 = g.b2 if isinstance(g.b2, int | float) else np.asarray(g.vector("b2", n))
        self.u_prev = np.zeros(n)

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        ddq_ref: np.ndarray,
        e: np.ndarray,
        de: np.ndarray,
        dt: float,
    ) -> ControlOutput:
        """Compute ``u`` from the measured state and errors, then adapt the observer."""
        b1, b2 = self.b1, self.b2
        r = sliding_variable(e, de, self.alpha)
        acc = ddq_ref - b1 * self.sat(b2 * r) - self.xi * np.sign(r)
        if self.cfg.law_form == "textbook":
            acc = acc - self.alpha * de
        nominal = self.nominal
        assert nominal is not None
        m = nominal.mass_matrix(q)
        v = nominal.bias(q, dq) + m @ acc
        qbar = np.concatenate([q, dq])
        a, b = self.observer.terms(qbar)
        solved = solve_loop(m, b, v - m @ a) if self.cfg.loop == "solve" else None
        fallback = self.cfg.loop == "solve" and solved is None
        if solved is not None:
            u, dhat = solved, a + b @ solved
        else:  # loop: previous, or the solve's fallback: delta^ from the previous sample's u
            dhat = a + b @ self.u_prev
            u = v - m @ dhat
        rb = self.cfg.robust
        holds = ROBUST_LAWS[rb.kind].holds
        if holds is None or not holds(rb, r):
            self.observer.update(self.adapt_sat(b2 * r), qbar, u, dt)
        self.u_prev = u
        return ControlOutput(u=u, delta_hat=dhat, loop_fallback=fallback)
