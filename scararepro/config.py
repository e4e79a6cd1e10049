"""Typed schema of the experiment YAML; the one place YAML is read and validated.

An experiment file has ``experiment`` (a name), optional ``description``, ``defaults``
(a partial trial) and ``trials`` (a list of partial trials, each with a ``name``).
Each trial is ``defaults`` deep-merged with the trial's own keys, then validated as a
:class:`TrialConfig`. Errors are raised as :class:`ConfigError`, whose message is one
line naming the file, the key path, the YAML line where known, and what was expected.

Only ``yaml.SafeLoader`` is used; duplicate keys are refused.
"""

from __future__ import annotations

import copy
import difflib
import functools
import hashlib
import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from scararepro.digest import file_sha256, path_sha256

#: Largest number of controller samples one trial may hold (T/Ts). At ~40 float64
#: columns per sample this is ~1.3 GB of series, the most we accept in memory.
MAX_SAMPLES = 4_000_000

NonNeg = Annotated[float, Field(ge=0.0)]
Pos = Annotated[float, Field(gt=0.0)]
PerJoint = float | tuple[float, float]
#: A per-joint value of any arm: a scalar means the same on every joint (``robot:`` arms).
JointVec = float | tuple[float, ...]
NonNegVec = NonNeg | tuple[NonNeg, ...]
PosVec = Pos | tuple[Pos, ...]


class ConfigError(Exception):
    """A config (or command-line override) that does not validate. ``str()`` is one line."""


def _has_bool(v: Any) -> bool:
    return isinstance(v, bool) or (isinstance(v, list | tuple) and any(map(_has_bool, v)))


class _Model(BaseModel):
    # NaN/inf would pass the ``gt``/``ge`` bounds of some fields and poison a whole run.
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool(cls, v: Any) -> Any:
        # No config field is boolean; pydantic's lax mode would read YAML ``yes``/``true``
        # as 1.0 in a number field (``T: true`` ran a 1 s trial).
        if _has_bool(v):
            raise ValueError("got a boolean (YAML true/false/yes/no/on/off); expected a value")
        return v


def _pair(v: float | tuple[float, ...]) -> tuple[float, float]:
    return (float(v), float(v)) if isinstance(v, int | float) else (float(v[0]), float(v[1]))


def joint_vector(v: Any, n: int, key: str) -> tuple[float, ...]:
    """``v`` (a scalar or one value per joint) as ``n`` floats; ValueError naming ``key``.

    >>> joint_vector(2.0, 3, "alpha"), joint_vector((1, 2), 2, "alpha")
    ((2.0, 2.0, 2.0), (1.0, 2.0))
    """
    if isinstance(v, int | float):
        return (float(v),) * n
    if len(v) != n:
        raise ValueError(f"{key}: {len(v)} values for {n} joints; give {n} or one scalar")
    return tuple(float(x) for x in v)


# --------------------------------------------------------------------------- trajectory
def _is_off(section: Any) -> bool:
    """Whether an optional section is off: its ``is_off()``, else equal to its default."""
    off = getattr(section, "is_off", None)
    return bool(off()) if callable(off) else section == type(section)()


def optional_section(default: Any) -> Any:
    """A config section that is left out of the dump (and so of the config hash) while it
    is off (:func:`_is_off`): adding one to the schema keeps every stored config hash.

    The one rule for sections added after the hash was fixed (``controller.robust``, a
    new observer's settings): ``name: Section = optional_section(Section())``.
    """
    return Field(default=default, exclude_if=_is_off)


class SmoothStart(_Model):
    """Blend the reference in from its centre over ``duration`` seconds (quintic ramp)."""

    duration: Pos = 2.0


class JointLissajous(_Model):
    """``q_i = c_i + A_i sin(w_i t + phi_i)`` [rad, rad, rad/s, rad].

    One value per joint; for an arm of a ``robot:`` description a scalar means the same on
    every joint (the SR-800 takes two values, as it always did)."""

    space: Literal["joint"] = "joint"
    centre: JointVec = (0.0, 1.2)
    amplitude: NonNegVec = (0.5, 0.4)
    omega: JointVec = (0.6283185307179586, 1.2566370614359172)
    phase: JointVec = (0.0, 0.0)
    smooth_start: SmoothStart | None = None
    initial_error: JointVec = (0.0, 0.0)
    initial_velocity_error: JointVec = (0.0, 0.0)

    def vectors(self, n: int) -> JointLissajous:
        """This trajectory with every per-joint field as ``n`` values (ValueError naming
        the field when one has another length)."""
        keys = ("centre", "amplitude", "omega", "phase", "initial_error", "initial_velocity_error")
        return self.model_copy(update={k: joint_vector(getattr(self, k), n, k) for k in keys})


class CartesianLissajous(_Model):
    """Tip path ``x = cx + Ax sin(wx t + px)``, ``y = cy + Ay sin(wy t + py)`` [m], via IK.

    On the SR-800, closed-form IK (``elbow``, ``link_lengths``). On a ``robot:`` arm the tip
    point moves in the horizontal plane ``z = height`` [m] and the joints come from
    numerical IK started at ``posture`` [rad, one per joint] (docs/model.md 2.10);
    ``initial_error`` then takes one value per joint (or a scalar)."""

    space: Literal["cartesian"]
    centre: tuple[float, float] = (0.5, 0.0)
    amplitude: tuple[NonNeg, NonNeg] = (0.12, 0.08)
    omega: tuple[float, float] = (0.6283185307179586, 1.2566370614359172)
    phase: tuple[float, float] = (0.0, 0.0)
    elbow: Literal["up", "down"] = "up"
    link_lengths: tuple[Pos, Pos] = (0.445, 0.355)
    smooth_start: SmoothStart | None = None
    initial_error: JointVec = (0.0, 0.0)
    initial_velocity_error: JointVec = (0.0, 0.0)
    height: float | None = Field(default=None, exclude_if=lambda v: v is None)
    posture: tuple[float, ...] | None = Field(default=None, exclude_if=lambda v: v is None)


def _known_options(given: Mapping[str, Any], known: Mapping[str, Any] | None, what: str) -> None:
    """ValueError for a key of ``given`` that ``known`` (an entry's options) lacks."""
    for k in given:
        if known is None or k not in known:
            takes = f"takes {sorted(known)}" if known else "takes no options"
            raise ValueError(f"{what} {takes}; got {k!r}{_did_you_mean(k, known or ())}")


class PluginTrajectory(_Model):
    """A reference of a plugin (``scararepro.core.trajectory_registry.TRAJECTORIES``):
    ``space`` names it, ``options`` sets some of the options it declares (the others keep
    its defaults; the resolved config lists them all). SR-800 only (two joints)."""

    space: str
    options: dict[str, float | tuple[float, ...]] = {}
    initial_error: JointVec = (0.0, 0.0)
    initial_velocity_error: JointVec = (0.0, 0.0)

    @field_validator("space")
    @classmethod
    def _known_space(cls, v: str) -> str:
        from scararepro.core.trajectory_registry import TRAJECTORIES

        if v not in TRAJECTORIES:
            known = ["joint", "cartesian", *sorted(TRAJECTORIES)]
            raise ValueError(
                f"unknown trajectory space {v!r}{_did_you_mean(v, known)}; expected one of "
                f"{known} (a plugin registers others: docs/extending.md)"
            )
        return v

    @model_validator(mode="after")
    def _registered(self) -> PluginTrajectory:
        from scararepro.core.trajectory_registry import TRAJECTORIES

        entry = TRAJECTORIES[self.space]
        _known_options(self.options, entry.options, f"trajectory {self.space!r}")
        if set(entry.options) - set(self.options):
            object.__setattr__(self, "options", {**entry.options, **self.options})
        return self

    def __hash__(self) -> int:  # a key of the reference cache (scenario.reference_arrays)
        return hash(self.model_dump_json())


def _space_tag(v: Any) -> Any:
    """Discriminator of a trajectory; a mapping without ``space`` is a joint trajectory, a
    space other than ``joint`` and ``cartesian`` a plugin's."""
    space = v.get("space", "joint") if isinstance(v, dict) else getattr(v, "space", "joint")
    return space if space in ("joint", "cartesian") else "plugin"


Trajectory = Annotated[
    Annotated[JointLissajous, Tag("joint")]
    | Annotated[CartesianLissajous, Tag("cartesian")]
    | Annotated[PluginTrajectory, Tag("plugin")],
    Discriminator(_space_tag),
]


# --------------------------------------------------------------------------- plant
class PayloadChange(_Model):
    time: NonNeg
    mass: NonNeg


class Payload(_Model):
    """Point mass at the tip of link 2 [kg]; optionally a step change at ``change.time`` [s]."""

    mass: NonNeg = 0.0
    change: PayloadChange | None = None


class Stick(_Model):
    """Dry friction that sticks (docs/model.md 2.3a): static level and Stribeck curve.

    While a joint slips, its dry friction is ``sign(v) (f_c + (f_s - f_c) exp(-(v/v_s)^2))``
    with ``f_s = static_scale * f_c``; a joint whose velocity reaches zero sticks (v = 0
    exactly, located inside the RK4 step) while the torque needed to hold it stays within
    ``f_s``. Replaces the smoothed ``coulomb_width`` term, which is then not used.
    """

    static_scale: Annotated[float, Field(ge=1.0)] = 1.0
    #: Stribeck velocity v_s [rad/s].
    stribeck_velocity: Pos = 0.01


class Friction(_Model):
    """Scale factors on eq. (4)'s viscous (diag of C) and Coulomb (f) coefficients."""

    viscous_scale: NonNeg = 1.0
    coulomb_scale: NonNeg = 1.0
    #: Coulomb smoothing: ``f_c tanh(dq / width)`` [rad/s]; 0 means the discontinuous sign.
    coulomb_width: NonNeg = 0.01
    #: Stick-slip dry friction with a static level (off: the smoothed or sign term above).
    stick: Stick | None = optional_section(None)


class Noise(_Model):
    """Gaussian measurement noise (std devs) [rad, rad/s]; seeded from ``timing.seed``."""

    q_std: NonNeg = 0.0
    dq_std: NonNeg = 0.0


class Quantisation(_Model):
    """Encoder resolution [rad]; 0 disables. Velocities are quantised with ``dq_step``."""

    q_step: NonNeg = 0.0
    dq_step: NonNeg = 0.0


def _pos_pair(v: Any) -> Any:
    return (v, v) if isinstance(v, int | float) and not isinstance(v, bool) else v


PosPair = Annotated[tuple[Pos, Pos], BeforeValidator(_pos_pair)]
NonNegPair = Annotated[tuple[NonNeg, NonNeg], BeforeValidator(_pos_pair)]
Samples = Annotated[int, Field(ge=0, le=1000)]


class Actuator(_Model):
    """What lies between the command ``u`` and the joint torque (docs/model.md 2.3b).

    ``bandwidth`` [Hz] per joint: the torque follows ``u`` through a first-order lag
    ``tau' = 2 pi f_c (u - tau)`` (the drive's current loop), integrated exactly over the
    held sample; ``rate_limit`` [torque units / s] bounds ``|tau'|``. A scalar applies to
    both joints; ``null`` leaves that part out.
    """

    bandwidth: PosPair | None = None
    rate_limit: PosPair | None = None

    def is_off(self) -> bool:
        return self.bandwidth is None and self.rate_limit is None


class Delay(_Model):
    """Transport delay in whole samples (docs/model.md 2.3c): the drive applies the command
    of ``command`` samples ago; the controller sees the measurement of ``measurement``
    samples ago."""

    command: Samples = 0
    measurement: Samples = 0


class VelocityEstimate(_Model):
    """How the controller obtains ``dq`` (docs/model.md 2.3d).

    ``measured``: the true velocity plus ``noise.dq_std`` and ``quantisation.dq_step`` (a
    velocity sensor). ``difference``: the backward difference of the measured (noisy,
    quantised) angle over ``Ts``, through a first-order low-pass of ``cutoff`` [Hz]
    (``null``: unfiltered), as a drive without a tachometer computes it.
    """

    estimate: Literal["measured", "difference"] = "measured"
    cutoff: Pos | None = None


class Elasticity(_Model):
    """A two-mass joint per axis (docs/model.md 2.3e): motor inertia ``J_m`` driven by the
    torque, coupled to the link through stiffness ``K`` and damping ``D``
    (``J_m th'' = tau - K (th - q) - D (th' - q')``; the link sees ``K (th - q) + D (th' - q')``).
    ``measure`` says which side the encoder is on. Off while ``stiffness`` is null."""

    stiffness: PosPair | None = None
    damping: NonNegPair = (0.0, 0.0)
    motor_inertia: PosPair = (0.5, 0.1)
    #: The encoder's side: ``motor`` (an industrial SCARA's, before the gear) or ``link``.
    measure: Literal["link", "motor"] = "motor"

    def is_off(self) -> bool:
        return self.stiffness is None


def default_excluded(default: Any) -> Any:
    """A scalar option left out of the dump (and the config hash) while it has its default
    value: the scalar form of :func:`optional_section`."""
    return Field(default=default, exclude_if=lambda v: v == default)


class Dynamics(_Model):
    """An arm's own dynamic parameters in eq. (4)'s form (docs/model.md 2.3g); each ``null``
    keeps eq. (4)'s value (``scararepro.core.model``), so the section is off by default.

    ``M(q) = [[a + 2 b cos q2, d + b cos q2], [d + b cos q2, d]]`` in the paper's normalised
    units; ``viscous`` is the diagonal of eq. (4)'s ``C`` per joint [torque / (rad/s)],
    ``coulomb`` eq. (4)'s ``f`` per joint [torque]. The Coriolis coefficients follow ``b``
    where the Coriolis form is ``consistent``; ``printed`` keeps eq. (4)'s.
    """

    a: Pos | None = None
    b: NonNeg | None = None
    d: Pos | None = None
    viscous: NonNegPair | None = None
    coulomb: NonNegPair | None = None

    def is_off(self) -> bool:
        return all(v is None for v in (self.a, self.b, self.d, self.viscous, self.coulomb))


class EffectConfig(_Model):
    """One added hardware effect of the true plant (``plant.effects``): ``kind`` names an
    entry of ``scararepro.core.hardware.EFFECTS`` (a plugin's, docs/extending.md), and
    ``options`` sets some of the options it declares (the others keep its defaults)."""

    kind: str
    options: dict[str, float | tuple[float, ...]] = {}

    @model_validator(mode="after")
    def _registered(self) -> EffectConfig:
        from scararepro.core.hardware import EFFECTS

        entry = EFFECTS.get(self.kind)
        if entry is None:
            raise ValueError(
                f"unknown hardware effect {self.kind!r}; expected one of {sorted(EFFECTS)} "
                "(a plugin registers one: docs/extending.md)"
            )
        _known_options(self.options, entry.options, f"hardware effect {self.kind!r}")
        return self


class PlantConfig(_Model):
    """The "true" plant. Inertia and friction start from eq. (4) and are modified here."""

    coriolis: Literal["consistent", "printed"] = "consistent"
    link_lengths: tuple[Pos, Pos] = (0.445, 0.355)
    payload: Payload = Payload()
    inertia_scale: Pos = 1.0
    friction: Friction = Friction()
    noise: Noise = Noise()
    quantisation: Quantisation = Quantisation()
    #: Actuator limit on |u_i| (normalised command units); ``null`` = none.
    u_max: Pos | None = None
    #: Divergence bound on |dq_i| [rad/s] (and on an elastic joint's motor velocity).
    dq_max: Pos = 100.0
    #: Divergence bound on |e_i| and on an elastic joint's twist |th_i - q_i| [rad]: one turn.
    e_max: Pos = default_excluded(6.283185307179586)
    #: Divergence bound on each observer weight norm (``w_norm_a``, ``w_norm_b``).
    w_max: Pos = default_excluded(1e6)
    #: Hardware effects (issue 14), each off by default and out of the config hash while off.
    actuator: Actuator = optional_section(Actuator())
    delay: Delay = optional_section(Delay())
    velocity: VelocityEstimate = optional_section(VelocityEstimate())
    elasticity: Elasticity = optional_section(Elasticity())
    #: Which engine integrates the true plant: our equations, or MuJoCo (docs/mujoco.md).
    engine: Literal["analytic", "mujoco"] = default_excluded("analytic")
    #: The true arm's a, b, d and friction before the scales above (null: eq. (4)'s).
    dynamics: Dynamics = optional_section(Dynamics())
    #: Added hardware effects (plugins' ``hardware.register_effect``), applied in order by
    #: the reference loop; none by default, and out of the config hash while none.
    effects: tuple[EffectConfig, ...] = default_excluded(())

    @model_validator(mode="after")
    def _hardware_consistent(self) -> PlantConfig:
        v = self.velocity
        if v.estimate == "difference" and (self.noise.dq_std > 0 or self.quantisation.dq_step > 0):
            raise ValueError(
                "velocity.estimate 'difference' computes dq from q: noise.dq_std and "
                "quantisation.dq_step would not be used; set them to 0"
            )
        if v.estimate == "measured" and v.cutoff is not None:
            raise ValueError("velocity.cutoff filters the 'difference' estimate only")
        if self.friction.stick is not None and not self.elasticity.is_off():
            raise ValueError(
                "friction.stick with elasticity is not implemented (stick-slip is located "
                "on the rigid arm); use one of them"
            )
        return self


# --------------------------------------------------------------------------- controller
class Gains(_Model):
    """SMC gains of eq. (13) and adaptation gains of eqs. (29)-(30).

    ``alpha``, ``xi`` (and, for a ``robot:`` arm, ``b1``, ``b2``) are per joint: a scalar is
    the same gain on every joint; a list has one value per joint (two on the SR-800)."""

    alpha: JointVec = 2.0
    b1: PosVec = 20.0
    b2: PosVec = 5.0
    xi: JointVec = 0.5
    b3: NonNeg = 50.0
    b4: NonNeg = 0.5

    @field_validator("alpha", "xi")
    @classmethod
    def _nonneg_pair(cls, v: JointVec) -> JointVec:
        a = (v,) if isinstance(v, int | float) else v
        if not a or min(a) < 0:
            raise ValueError("must be >= 0")
        return v

    def vector(self, key: str, n: int) -> tuple[float, ...]:
        """Gain ``key`` as ``n`` per-joint values (ValueError naming the key)."""
        return joint_vector(getattr(self, key), n, f"controller.gains.{key}")

    @property
    def alpha_pair(self) -> tuple[float, float]:
        return _pair(self.alpha)

    @property
    def xi_pair(self) -> tuple[float, float]:
        return _pair(self.xi)


class GRNNConfig(_Model):
    """Normalised-Gaussian GRNN of eq. (19).

    Psi has ``prod(points)`` neurons on a grid over ``qbar = [q1, q2, dq1, dq2]``; chi has
    ``prod(chi_points)`` neurons over ``q``. The grid spans the reference's range widened by
    ``margin`` (fraction of the span); spreads are in units of the grid spacing.
    """

    points: tuple[int, ...] = (3, 3, 2, 2)
    chi_points: tuple[int, ...] = (3, 3)
    spread: Pos = 1.0
    margin: NonNeg = 0.2
    input_coupling: Literal["full", "diagonal"] = "full"
    #: Where the neurons sit: on the ``grid`` above, or ``reference``: at
    #: ``reference_points`` = (Psi count, chi count) samples of the reference, evenly
    #: spaced in time (a grid explodes at 2n dimensions; docs/model.md 2.10).
    centres: Literal["grid", "reference"] = Field(default="grid", exclude_if=lambda v: v == "grid")
    reference_points: tuple[int, int] = Field(default=(50, 25), exclude_if=lambda v: v == (50, 25))

    @field_validator("points", "chi_points", "reference_points")
    @classmethod
    def _positive(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if not v or min(v) < 1:
            raise ValueError("each neuron count must be >= 1")
        return v


class MLPConfig(_Model):
    """One-hidden-layer tanh MLP observer (output layer by eqs. (29)-(30), hidden by backprop)."""

    hidden: Annotated[int, Field(ge=1)] = 20
    #: Scale of the hidden features: ``sqrt_width`` divides them by sqrt(hidden) so that
    #: ||h|| <= 1 as for the normalised GRNN basis; ``none`` keeps raw tanh outputs.
    feature_scaling: Literal["sqrt_width", "none"] = "sqrt_width"
    hidden_gain: NonNeg = 0.5
    init_scale: Pos = 1.0
    seed: int = 0


def _registered(registry: str, what: str, v: str) -> str:
    """``v`` if it names an entry of ``scararepro.core.controllers.<registry>``, else ValueError.

    The registries live with their implementations and are read (a lazy import) when a
    config is validated, never when this module is imported; controllers.py imports this
    module only for type checking, so there is no import cycle.
    """
    from scararepro.core import controllers

    names = getattr(controllers, registry)
    if v not in names:
        raise ValueError(f"unknown {what} {v!r}; expected one of {sorted(names)}")
    return v


class RobustAdaptation(_Model):
    """Robust modification of the weight laws (29)-(30) (Ioannou & Sun, *Robust Adaptive
    Control*, 1996, ch. 8). With ``dW = gain * dt * (regressor x s)`` the nominal step:

    * ``none``: ``W += dW`` (the paper's laws, unchanged);
    * ``sigma`` (sigma-modification): ``W += dW - gain dt sigma W`` (leakage [1/s]);
    * ``emod`` (e-modification): ``W += dW - gain dt nu ||s|| W``;
    * ``deadzone``: no update at all while ``max_i |r_i| < d0`` [rad/s];
    * ``projection``: ``W += dW``, then ``W`` is scaled back onto ``||W||_F <= bound``
      (each weight array separately).

    Applies to the GRNN weights and to the MLP's output weights (its hidden layer keeps
    plain backpropagation, except under ``deadzone``, which stops every update). The kinds
    are the entries of ``scararepro.core.controllers.ROBUST_LAWS``.
    """

    kind: str = "none"
    sigma: NonNeg = 0.0
    nu: NonNeg = 0.0
    d0: NonNeg = 0.0
    bound: Pos | None = None

    @field_validator("kind")
    @classmethod
    def _known(cls, v: str) -> str:
        return _registered("ROBUST_LAWS", "robust kind", v)

    @model_validator(mode="after")
    def _needs(self) -> RobustAdaptation:
        if self.kind == "none":
            return self
        from scararepro.core.controllers import ROBUST_LAWS

        key = ROBUST_LAWS[self.kind].param
        if key is not None and not getattr(self, key):
            raise ValueError(f"robust kind {self.kind!r} needs {key} > 0")
        return self

    def is_off(self) -> bool:
        """Off (left out of the config hash) when ``kind`` is ``none``."""
        return self.kind == "none"


class ControllerConfig(_Model):
    """The SMC and its observer. ``kind``, ``law_form``, ``loop`` and ``robust.kind`` name
    entries of the registries in ``scararepro.core.controllers``."""

    kind: str = "grnn"
    #: ``paper``: eq. (13) as printed (closed loop eq. 14); ``textbook``: also cancels alpha*de.
    law_form: str = "paper"
    gains: Gains = Gains()
    #: Which Coriolis the controller's nominal model uses: eq. (4) as printed, or consistent.
    model_coriolis: Literal["printed", "consistent"] = "printed"
    #: Algebraic loop delta_hat(u) <-> u(delta_hat): exact 2x2 solve, or previous sample's u.
    loop: str = "solve"
    #: Signal that drives eqs. (29)-(30): the law's own saturation, always sin(atan), or the
    #: unbounded ``b2 r`` (``linear``: no saturation, the weight-drift claim's control).
    adaptation_signal: Literal["saturation", "sin_atan", "linear"] = "saturation"
    grnn: GRNNConfig = GRNNConfig()
    mlp: MLPConfig = MLPConfig()
    #: Robust adaptation (issue 6); off (kind none) it is left out of the config hash.
    robust: RobustAdaptation = optional_section(RobustAdaptation())
    #: The nominal model's a, b, d and friction (null: eq. (4)'s), apart from the plant's.
    nominal: Dynamics = optional_section(Dynamics())
    #: A plugin observer's settings (its ``register_controller(options=...)``): the keys it
    #: declares, filled with its defaults; empty for the built-in kinds (out of the hash).
    options: dict[str, float | tuple[float, ...]] = default_excluded({})

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        return _registered("CONTROLLERS", "controller kind", v)

    @model_validator(mode="after")
    def _options(self) -> ControllerConfig:
        from scararepro.core.controllers import CONTROLLERS

        known = CONTROLLERS[self.kind].options
        _known_options(self.options, known, f"controller kind {self.kind!r}")
        if known and set(known) - set(self.options):
            full = {**known, **self.options}  # resolved: every option the observer reads
            object.__setattr__(self, "options", full)
        return self

    @field_validator("law_form")
    @classmethod
    def _law_form(cls, v: str) -> str:
        return _registered("LAW_FORMS", "law form", v)

    @field_validator("loop")
    @classmethod
    def _loop(cls, v: str) -> str:
        return _registered("LOOPS", "loop", v)


class SaturationConfig(_Model):
    """The saturation of the law: an entry of ``scararepro.core.saturation.SATURATIONS``."""

    kind: str = "sin_atan"

    @field_validator("kind")
    @classmethod
    def _registered(cls, v: str) -> str:
        from scararepro.core.saturation import SATURATIONS

        if v not in SATURATIONS:
            raise ValueError(f"unknown saturation {v!r}; expected one of {sorted(SATURATIONS)}")
        return v


class TimingConfig(_Model):
    T: Pos = 50.0
    Ts: Pos = 0.001
    substeps: Annotated[int, Field(ge=1, le=1000)] = 1
    seed: int = 0

    @model_validator(mode="after")
    def _fits(self) -> TimingConfig:
        n = self.T / self.Ts
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(
                f"T = {self.T:g} s is not a whole number of samples Ts = {self.Ts:g} s"
            )
        if n > MAX_SAMPLES:
            raise ValueError(
                f"T/Ts = {n:.3g} samples exceeds the in-memory limit of {MAX_SAMPLES:,}"
            )
        if n < 2:
            raise ValueError("T/Ts must give at least 2 samples")
        return self


class MetricsConfig(_Model):
    #: Units in which the errors are integrated (the paper does not say; see docs/model.md).
    units: Literal["rad", "deg"] = "deg"
    #: Moving-average window [s] that separates chattering from the control signal.
    chatter_window: Pos = 0.02
    #: Initial interval [s] left out of the chattering index (the start-up transient).
    chatter_skip: NonNeg = 1.0


class FaultsConfig(_Model):
    """Communication faults between the robot's control unit and the PC (paper, Sec. 1).

    At each sample a fault starts with probability ``rate`` (when none is active) and lasts
    ``hold_samples`` samples. ``measurement``: the controller sees the last good measurement
    (stale q, dq). ``command``: the plant keeps the last delivered u (stale command).
    Faults are drawn from their own generator, ``seed``, so they do not move the noise.
    """

    rate: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    hold_samples: Annotated[int, Field(ge=1)] = 10
    target: Literal["measurement", "command"] = "measurement"
    seed: int = 12345


# --------------------------------------------------------------------------- robot
class RobotMismatch(_Model):
    """What the true plant of a described arm adds to its description (docs/model.md 2.10):
    per joint (a scalar means every joint) damping [torque / (rad/s)], dry friction as
    MuJoCo ``frictionloss`` [torque] and ``armature`` (rotor inertia on M's diagonal)."""

    damping: NonNegVec = 0.0
    frictionloss: NonNegVec = 0.0
    armature: NonNegVec = 0.0


class RobotDescription(_Model):
    """An arm from a robot description (docs/model.md 2.10): a URDF or MJCF file, or a file
    of an installed package (``package: example-robot-data``, ``model``: its path under the
    package's ``robots/`` folder). The same description gives the true plant (MuJoCo) and
    the controller's nominal model (Pinocchio).

    ``freeze``: joints held at 0 (a gripper's fingers). ``tip``: the body that carries the
    payload (``plant.payload``) at ``tip_offset`` [m] in its frame, and whose point is
    recorded as ``x, y, z``; default the last body. ``gravity``: along -z at 9.81 m/s^2.
    ``plant``: the true plant's mismatch beyond ``plant.inertia_scale`` (every body's mass
    and inertia), ``plant.friction.viscous_scale`` (the description's damping) and
    ``coulomb_scale`` (its friction) and the payload.
    """

    urdf: str | None = None
    mjcf: str | None = None
    package: str | None = None
    model: str | None = None
    freeze: tuple[str, ...] = ()
    tip: str | None = None
    tip_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: Literal["on", "off"] = "on"
    plant: RobotMismatch = RobotMismatch()

    @model_validator(mode="after")
    def _one_source(self) -> RobotDescription:
        given = [k for k in ("urdf", "mjcf", "package") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of urdf, mjcf, package (got {given or 'none'})")
        if (self.package is None) != (self.model is None):
            raise ValueError(
                "package and model go together: model is the file's path "
                "under the package's robots/ folder"
            )
        return self

    @property
    def path(self) -> str:
        """The description file (``urdf`` or ``mjcf``); a package's is resolved by
        :func:`scararepro.core.robot.description_file`."""
        return str(self.urdf or self.mjcf or "")


class PluginRef(_Model):
    """A plugin a trial uses (:class:`scararepro.plugins.Plugin`), filled in by the loader
    from the experiment file's ``plugins:`` and the installed plugins whose entries the
    trial selects; part of the config hash (but for ``path``: a moved file keeps its hash)."""

    source: Literal["entry_point", "module", "file"]
    name: str
    version: str | None = None
    sha256: str | None = None
    path: str | None = None
    distribution: str | None = None


class TrialConfig(_Model):
    name: str = Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f]+$")
    source: Literal["sim"] = "sim"
    notes: str = ""
    #: The arm: ``sr800`` (the analytic model of eq. 4, the default) or a description.
    robot: Literal["sr800"] | RobotDescription = default_excluded("sr800")
    trajectory: Trajectory = JointLissajous()
    plant: PlantConfig = PlantConfig()
    controller: ControllerConfig = ControllerConfig()
    saturation: SaturationConfig = SaturationConfig()
    timing: TimingConfig = TimingConfig()
    metrics: MetricsConfig = MetricsConfig()
    faults: FaultsConfig = FaultsConfig()
    #: The plugins this trial's computation uses (set by :func:`load_experiment`, not in
    #: YAML); none by default, and out of the config hash while none.
    plugins: tuple[PluginRef, ...] = default_excluded(())

    @model_validator(mode="after")
    def _sr800_shapes(self) -> TrialConfig:
        if self.robot != "sr800":
            if isinstance(self.trajectory, PluginTrajectory):
                raise ValueError(
                    f"trajectory.space {self.trajectory.space!r}: a plugin's reference is for "
                    "the SR-800 (two joints), not for robot: descriptions"
                )
            return self
        g = self.controller.gains
        for k in ("alpha", "xi"):
            v = getattr(g, k)
            if not isinstance(v, int | float) and len(v) != 2:
                raise ValueError(f"controller.gains.{k}: the SR-800 has 2 joints; got {len(v)}")
        for k in ("b1", "b2"):
            if not isinstance(getattr(g, k), int | float):
                raise ValueError(
                    f"controller.gains.{k}: one value on the SR-800 (per-joint {k} is for "
                    "robot: descriptions)"
                )
        grnn = self.controller.grnn
        if len(grnn.points) != 4 or len(grnn.chi_points) != 2:
            raise ValueError(
                "controller.grnn.points: 4 counts (q1, q2, dq1, dq2) and chi_points 2 on the SR-800"
            )
        trj = self.trajectory
        keys: tuple[str, ...] = ("initial_error", "initial_velocity_error")
        if isinstance(trj, PluginTrajectory):
            pass
        elif isinstance(trj, JointLissajous):
            keys = ("centre", "amplitude", "omega", "phase", *keys)
        else:
            for k in ("height", "posture"):
                if getattr(trj, k) is not None:
                    raise ValueError(f"trajectory.{k} is for robot: descriptions (the SR-800 "
                                     "has closed-form IK)")  # fmt: skip
        for k in keys:
            v = getattr(trj, k)
            if isinstance(v, int | float) or len(v) != 2:
                raise ValueError(f"trajectory.{k}: expected 2 values (one per SR-800 joint)")
        return self

    def config_hash(self) -> str:
        """SHA-256 of the canonical JSON of the resolved trial config (first 16 hex).

        A ``robot:`` description enters by its file's SHA-256 (an edited description is
        another arm), not its path (a moved one keeps its hash, as a log does)."""
        d = self.model_dump(mode="json")
        if isinstance(self.robot, RobotDescription):
            from scararepro.core.robot import description_file

            d["robot"].pop("urdf", None)  # a moved description keeps its hash (as a log)
            d["robot"].pop("mjcf", None)
            try:
                d["robot_sha256"] = file_sha256(str(description_file(self.robot)))
            except (OSError, ValueError):
                d["robot_sha256"] = "missing"
        for ref in d.get("plugins", ()):  # a plugin enters by its identity, not its place
            ref.pop("path", None)
        blob = json.dumps(d, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


# --------------------------------------------------------------------------- logged trials
class LogUnits(_Model):
    """Units of a log's columns: angles (and angle per time unit for velocities), time."""

    angle: Literal["rad", "deg"] = "rad"
    time: Literal["s", "ms"] = "s"


class LogMetadata(_Model):
    """Free-text provenance of a logged run, copied into its ``metrics.json``."""

    robot: str = ""
    date: str = ""
    controller: str = ""
    notes: str = ""


class BagSignal(_Model):
    """One log column pair from a bag: a ``sensor_msgs/msg/JointState`` topic and its field."""

    topic: str = Field(min_length=1, pattern=r"^/[^\x00-\x1f]*$")
    field: Literal["position", "velocity", "effort"]


class BagReference(_Model):
    """A bag's reference from a trajectory: ``q_ref(t) = trajectory(t - offset)``, ``t`` [s]
    since the first ``q`` sample, ``offset`` [s] when the trajectory started in it."""

    trajectory: Trajectory
    offset: NonNeg = 0.0


class BagMapping(_Model):
    """How a ROS bag (rosbag2 folder, ``.mcap``/``.db3`` file, ROS 1 ``.bag``) maps to a log.

    Every signal is a :class:`BagSignal` of a ``sensor_msgs/msg/JointState`` topic; joints 1
    and 2 are the entries named ``joints`` in each message's ``name`` (never by position).
    ``dq``, ``dq_ref`` and ``delta_hat`` are optional (``null``: derived, or absent). The
    samples are the ``q`` topic's messages; other topics are aligned onto them by
    ``resample`` (``refuse``: their stamps must be the same; ``linear``: interpolated, and
    ``u`` held by ``command_hold``). ``time``: ``header`` stamps or ``receive`` (bag) time.
    ``window``: ``[start, stop]`` [s] from the bag's first message. ``reference``: the
    reference from a trajectory (:class:`BagReference`), not a topic. The defaults are the
    topics ``scararepro export --format mcap|rosbag2`` writes (docs/logs.md).
    """

    joints: tuple[str, str] = ("joint1", "joint2")
    q: BagSignal = BagSignal(topic="/joint_states", field="position")
    dq: BagSignal | None = BagSignal(topic="/joint_states", field="velocity")
    u: BagSignal = BagSignal(topic="/joint_commands", field="effort")
    q_ref: BagSignal = BagSignal(topic="/reference", field="position")
    dq_ref: BagSignal | None = BagSignal(topic="/reference", field="velocity")
    delta_hat: BagSignal | None = None
    #: The reference from a trajectory instead of the q_ref / dq_ref topics.
    reference: BagReference | None = None
    time: Literal["header", "receive"] = "header"
    command_hold: Literal["zoh", "linear"] = "zoh"
    window: tuple[NonNeg, NonNeg] | None = None

    @model_validator(mode="after")
    def _check(self) -> BagMapping:
        if not all(self.joints) or self.joints[0] == self.joints[1]:
            raise ValueError("bag.joints: expected two different, non-empty joint names")
        if self.window is not None and not self.window[0] < self.window[1]:
            raise ValueError("bag.window: expected [start, stop] with start < stop")
        both = {"q_ref", "dq_ref"} & self.model_fields_set
        if self.reference is not None and both:
            raise ValueError(
                f"bag: give either reference (from a trajectory) or {sorted(both)[0]} "
                "(a topic), not both"
            )
        return self

    def is_off(self) -> bool:
        """Never off once given (even ``bag: {}``): unset, the section is None."""
        return False


class LogTrialConfig(_Model):
    """A recorded tracking run (``source: log``); see docs/logs.md for the file format.

    ``path`` is resolved against the experiment file's folder. ``plant.link_lengths`` gives
    x, y by forward kinematics, ``controller.gains.alpha`` gives ``r = de + alpha e``, and
    ``controller`` + ``saturation`` are what ``scararepro observe`` replays. ``timing`` and
    ``trajectory`` inherited from ``defaults`` (or ``--set``) are dropped: the log fixes them.
    """

    name: str = Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f]+$")
    source: Literal["log"]
    path: str = Field(min_length=1)
    format: Literal["auto", "csv", "parquet", "bag"] = "auto"
    #: How a ROS bag maps to the log's columns (docs/logs.md); left out of the hash unset.
    bag: BagMapping | None = optional_section(None)
    units: LogUnits = LogUnits()
    #: Irregular sampling: refuse the log, or interpolate linearly onto a uniform grid.
    resample: Literal["refuse", "linear"] = "refuse"
    #: Angles beyond LOG_ANGLE_LIMIT when ``units.angle: rad``: warn, or refuse the log.
    unit_check: Literal["warn", "error"] = "warn"
    metadata: LogMetadata = LogMetadata()
    notes: str = ""
    plant: PlantConfig = PlantConfig()
    controller: ControllerConfig = ControllerConfig()
    saturation: SaturationConfig = SaturationConfig()
    metrics: MetricsConfig = MetricsConfig()

    @property
    def timing(self) -> TimingConfig:
        """Placeholder for code written for simulated trials; T and Ts come from the log."""
        return TimingConfig.model_construct(T=float("nan"), Ts=float("nan"), substeps=1, seed=0)

    def config_hash(self) -> str:
        """SHA-256 (first 16 hex) of the config without ``path`` plus the log file's SHA-256.

        A moved log keeps its hash; an edited one does not. A missing file hashes as
        ``"missing"`` (reading it then fails with a clear error).
        """
        d = self.model_dump(mode="json")
        d.pop("path")
        try:
            st = os.stat(self.path)
            if os.path.isdir(self.path):  # a rosbag2 folder: its files' digests
                d["log_sha256"] = path_sha256(self.path)
            else:
                d["log_sha256"] = _file_sha256(self.path, st.st_size, st.st_mtime_ns)
        except OSError:
            d["log_sha256"] = "missing"
        blob = json.dumps(d, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


@functools.lru_cache(maxsize=64)
def _file_sha256(path: str, size: int, mtime_ns: int) -> str:
    """:func:`scararepro.digest.file_sha256`, once per (path, size, modification time)."""
    return file_sha256(path)


AnyTrialConfig = TrialConfig | LogTrialConfig


class Experiment(BaseModel):
    model_config = ConfigDict(frozen=True)
    name: str
    description: str
    source_path: str
    trials: tuple[AnyTrialConfig, ...]
    raw: dict[str, Any]
    #: The ``--set KEY=VALUE`` overrides applied to every trial (recorded in the manifest).
    overrides: tuple[str, ...] = ()
    #: ``run --tag``: names this run; its folder is ``<name>@<tag>`` (:attr:`folder`).
    tag: str | None = None

    @property
    def folder(self) -> str:
        """The experiment's folder name under a results folder: ``name`` or ``name@tag``.

        >>> Experiment(name="exp2", description="", source_path="", trials=(), raw={},
        ...            tag="delay2ms").folder
        'exp2@delay2ms'
        """
        return self.name if self.tag is None else f"{self.name}{TAG_SEPARATOR}{self.tag}"


#: Between an experiment's name and its tag in a folder name (``run --tag``).
TAG_SEPARATOR = "@"
#: A tag: ASCII letters, digits, ``.``, ``_``, ``-``; starts with a letter or digit, does not
#: end with ``.``; at most 64 characters. Valid as (part of) a file name on Linux, macOS and
#: Windows (no reserved character, no trailing dot or space, no device name: the folder
#: name starts with the experiment's).
TAG_PATTERN = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9._-]{0,62}[A-Za-z0-9_-])?")


def with_tag(exp: Experiment, tag: str | None) -> Experiment:
    """``exp`` named by ``tag`` (``run --tag``); raises ConfigError for a bad tag.

    >>> e = Experiment(name="exp2", description="", source_path="", trials=(), raw={})
    >>> with_tag(e, "delay-2ms").folder
    'exp2@delay-2ms'
    >>> with_tag(e, "a b")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    scararepro.config.ConfigError: --tag 'a b': expected 1-64 ASCII letters, digits, ...
    """
    if tag is None:
        return exp
    if not TAG_PATTERN.fullmatch(tag):
        raise ConfigError(
            f"--tag {tag!r}: expected 1-64 ASCII letters, digits, '.', '_' or '-', starting "
            "with a letter or digit and not ending with '.'"
        )
    return exp.model_copy(update={"tag": tag})


# --------------------------------------------------------------------------- YAML loading
class _LineLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and records the line of every key path."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if not isinstance(key_node, yaml.ScalarNode):  # `? [a, b]`: unhashable in Python
            raise ConfigError(
                f"line {key_node.start_mark.line + 1}: a {key_node.id} used as a key; "
                "expected a plain key such as a name"
            )
        key = loader.construct_object(key_node, deep=True)  # type: ignore[no-untyped-call]
        if key in seen:
            raise ConfigError(
                f"duplicate key {key!r} at line {key_node.start_mark.line + 1} "
                f"(first at line {seen[key]})"
            )
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=deep)


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
#: YAML 1.2 floats that YAML 1.1 (PyYAML) reads as strings: an exponent without a dot or
#: without a sign (``1e6``, ``2E-3``, ``1.5e6``). Read as numbers in every field, pair or
#: scalar, in a file or a ``--set`` (issue 24); everything YAML 1.1 reads is unchanged.
_LineLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def read_yaml_text(text: str) -> Any:
    """``text`` read by the config's loader (safe, duplicate keys refused, YAML 1.2 floats)."""
    return yaml.load(text, Loader=_LineLoader)  # noqa: S506 - SafeLoader subclass


def _line_map(node: yaml.Node, prefix: tuple = (), out: dict | None = None) -> dict[tuple, int]:
    """``{key_path: line}`` of a composed YAML tree; refuses duplicate keys, naming the path."""
    out = {} if out is None else out
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else repr(k.value)
            path = (*prefix, key)
            if key in seen:
                raise ConfigError(
                    f"{_fmt_path(path)} (line {k.start_mark.line + 1}): duplicate key "
                    f"(first at line {seen[key]})"
                )
            seen[key] = k.start_mark.line + 1
            out[path] = k.start_mark.line + 1
            _line_map(v, path, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            path = (*prefix, i)
            out[path] = v.start_mark.line + 1
            _line_map(v, path, out)
    return out


def _fmt_path(path: tuple) -> str:
    s = ""
    for p in path:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else str(p))
    return s


def _deep_merge(base: Mapping, over: Mapping) -> dict:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def set_path(d: dict, dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    cur = d
    for k in keys[:-1]:
        nxt = cur.get(k)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[k] = nxt
        cur = nxt
    cur[keys[-1]] = value


def parse_overrides(sets: list[str]) -> list[tuple[str, Any]]:
    """Parse ``--set key.path=value`` strings; values are read as YAML scalars/lists."""
    out = []
    for s in sets:
        if "=" not in s:
            raise ConfigError(f"--set {s!r}: expected KEY.PATH=VALUE")
        k, v = s.split("=", 1)
        k = k.strip()
        if not k or any(not p for p in k.split(".")):
            raise ConfigError(f"--set {s!r}: empty key path")
        try:
            val = read_yaml_text(v)
        except (yaml.YAMLError, ConfigError) as exc:
            raise ConfigError(f"--set {k}: value {v!r} is not valid YAML ({exc})") from None
        out.append((k, val))
    return out


def _did_you_mean(key: str, valid: Any) -> str:
    """``'; did you mean 'x'?'`` for the valid key closest to ``key``, or ``''``.

    >>> _did_you_mean("controler", ["controller", "plant"])
    "; did you mean 'controller'?"
    """
    close = difflib.get_close_matches(str(key), [str(v) for v in valid], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """The field names of the (sub)model that holds the last key of ``loc``."""
    for part in loc[:-1]:
        field = model.model_fields.get(str(part))
        if field is None:
            return []
        sub = _submodel(field.annotation)
        if sub is None:
            return []
        model = sub
    return list(model.model_fields)


def _submodel(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model in a field annotation (``X``, ``X | None``, ``Annotated[X | Y]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _submodel(arg)
        if found is not None:
            return found
    origin = getattr(annotation, "__origin__", None)
    return _submodel(origin) if origin is not None and origin is not annotation else None


def _named_values(msg: str, data: Mapping) -> str:
    """``key=value`` of each dotted key that ``msg`` names and ``data`` holds (a cross-field
    refusal shows the fields involved, not the whole section)."""
    out: list[str] = []
    for key in dict.fromkeys(
        re.findall(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)+", msg)
    ):
        cur: Any = data
        for part in key.split("."):
            cur = cur.get(part) if isinstance(cur, Mapping) else None
        if cur is not None and not isinstance(cur, Mapping):
            out.append(f"{key}={cur!r}")
    return ", ".join(out)


def _describe(err: Mapping[str, Any], model: type[BaseModel] | None = None) -> str:
    msg = err.get("msg", "invalid")
    if err.get("type") == "value_error" and isinstance(err.get("input"), Mapping):
        msg = msg.removeprefix("Value error, ")
        named = _named_values(msg, err["input"])
        return f"{msg} (got {named})" if named else msg
    if err.get("type") == "extra_forbidden":
        if model is not None:
            loc = _clean_loc(tuple(err["loc"]))
            if loc:
                return "unknown key" + _did_you_mean(str(loc[-1]), _fields_at(model, loc))
        return "unknown key"
    if err.get("type") == "union_tag_invalid":
        ctx = err.get("ctx", {})
        return f"got {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if err.get("type") == "literal_error":
        ctx = err.get("ctx", {})
        return f"got {err.get('input')!r}; expected {ctx.get('expected', 'a listed value')}"
    return f"{msg} (got {err.get('input')!r})"


def _clean_loc(loc: tuple) -> tuple:
    # pydantic adds union/discriminator tags such as 'joint' / 'cartesian' / 'tuple[...]'
    tags = {
        "joint", "cartesian", "plugin",
        "function-after[_nonneg_pair(), union[float,tuple[float,float]]]",
        "function-after[_nonneg_pair(), union[float,tuple[float,...]]]",
    }  # fmt: skip
    return tuple(
        p for p in loc
        if p not in tags and not str(p).startswith(("tuple[", "float", "constrained-float"))
    )  # fmt: skip


def _first_error(errors: list) -> Any:
    """The error to show: the first, except that for a list given to a ``float | tuple``
    field (a per-joint value) the tuple member's error, not the float member's."""
    e0 = errors[0]
    if isinstance(e0.get("input"), list | tuple) and e0.get("type") in (
        "float_type",
        "float_parsing",
    ):
        base = tuple(e0["loc"][:-1])
        for e in errors[1:]:
            loc = tuple(e["loc"])
            if loc[: len(base)] == base and any(str(p).startswith("tuple[") for p in loc):
                return e
    return e0


def describe_error(
    err: Mapping[str, Any], model: type[BaseModel] | None = None, data: Any = None
) -> tuple[tuple, str]:
    """The key path, as the user wrote it, and a one-line description of one pydantic error.

    The one way every loader (experiments, sweep specs) words a schema refusal. ``model``
    (the validated class) suggests the nearest key for an unknown one; ``data`` (what was
    validated) lets a per-joint value written as one number be named without the index
    the schema adds (``bandwidth``, not ``bandwidth[0]``).
    """
    loc = _clean_loc(tuple(err["loc"]))
    if err.get("type") == "union_tag_invalid" and loc and loc[-1] == "trajectory":
        loc = (*loc, "space")
    if data is not None and loc and isinstance(loc[-1], int):
        parent: Any = data
        for part in loc[:-1]:
            parent = parent.get(part) if isinstance(parent, Mapping) else None
        if parent is not None and not isinstance(parent, (list, tuple)):
            loc = loc[:-1]
    return loc, _describe(err, model)


def key_path(path: tuple) -> str:
    """A key path as a user writes it: ``trials[0].plant.u_max``.

    >>> key_path(("trials", 0, "plant", "u_max"))
    'trials[0].plant.u_max'
    """
    return _fmt_path(path)


def at_line(lines: Mapping[tuple, int], path: tuple) -> str:
    """`` (line N)`` for a key path when the YAML gave one, else ``""``."""
    return _at(lines, path)


def deep_merge(base: Mapping, over: Mapping) -> dict:
    """``base`` with ``over`` merged in, key by key (a new dict; neither is changed)."""
    return _deep_merge(base, over)


def validate_trial(
    merged: dict,
    *,
    file: str,
    lines: Mapping[tuple, int],
    override_keys: Mapping[str, tuple],
    model: type[_Model] = TrialConfig,
    key_origins: Mapping[str, tuple] | None = None,
) -> Any:
    """Validate a merged trial dict; map the first error back to a key path and line.

    ``override_keys`` maps a top-level section name to the YAML path prefix where it was
    written for this trial (the trial itself, ``defaults`` or ``--set``). ``model`` is
    :class:`TrialConfig` or :class:`LogTrialConfig`. ``key_origins``, if given, refines
    this per dotted key path (see :func:`_key_origins`); it wins over ``override_keys``.
    """
    try:
        return model.model_validate(merged)
    except ValidationError as exc:
        err = _first_error(exc.errors())
        loc, desc = describe_error(err, model, merged)
        section = loc[0] if loc else ""
        prefix = override_keys.get(str(section), ())
        if key_origins is not None:
            prefix = _origin_of(loc, key_origins)
        if prefix[:1] == ("--set",):
            key = prefix[1] if len(prefix) > 1 and len(prefix[1]) > len(_fmt_path(loc)) else None
            raise ConfigError(f"{file}: --set {key or _fmt_path(loc)}: {desc}") from None
        path = (*prefix, *loc)
        line = line_of(lines, path)
        where = f" (line {line})" if line else ""
        raise ConfigError(f"{file}: {_fmt_path(path)}{where}: {desc}") from None


def load_yaml(path: Path) -> tuple[Any, dict[tuple, int]]:
    """Read a YAML file safely; return ``(data, {key_path: line})``. Raises ConfigError."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: file does not exist")
    if not path.is_file():
        raise ConfigError(f"{path}: not a regular file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read as UTF-8 text ({exc})") from None
    try:
        node = yaml.compose(text, Loader=_LineLoader)  # type: ignore[arg-type]
        lines = _line_map(node) if node is not None else {}
        data = yaml.load(text, Loader=_LineLoader)  # noqa: S506 - SafeLoader subclass
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}{where}: not valid YAML: {problem}") from None
    return data, lines


def _key_origins(defaults: Mapping, trial: Mapping, index: int, sets: list) -> dict[str, tuple]:
    """Where each dotted key path of a merged trial was written.

    Values are ``("defaults",)``, ``("trials", index)`` or ``("--set", key)``; the key
    ``""`` is the fallback (the trial itself, e.g. for a missing required key).
    """
    out: dict[str, tuple] = {"": ("trials", index)}

    def walk(d: Mapping, prefix: str, origin: tuple) -> None:
        for k, v in d.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            out[key] = origin
            if isinstance(v, Mapping):
                walk(v, key, origin)

    walk(defaults, "", ("defaults",))
    walk(trial, "", ("trials", index))
    for k, _ in sets:
        out[k] = ("--set", k)
    return out


def _origin_of(loc: tuple, origins: Mapping[str, tuple]) -> tuple:
    """The origin of error location ``loc``: a ``--set`` on it or below it, else the
    deepest recorded key path that contains it, else the fallback ``origins[""]``."""
    dotted = ".".join(str(p) for p in loc)
    for key, origin in origins.items():
        if origin[:1] == ("--set",) and (
            dotted == key or dotted.startswith(key + ".") or key.startswith(dotted + ".")
        ):
            return origin
    parts = [str(p) for p in loc]
    for n in range(len(parts), 0, -1):
        hit = origins.get(".".join(parts[:n]))
        if hit is not None:
            return hit
    return origins.get("", ())


def line_of(lines: Mapping[tuple, int], path: tuple) -> int | None:
    """The YAML line of ``path``, or of its nearest ancestor that has one; None if none."""
    for n in range(len(path), 0, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return None


def _at(lines: Mapping[tuple, int], path: tuple) -> str:
    """`` (line N)`` for a key path when the YAML gave one, else ``""``."""
    return f" (line {lines[path]})" if path in lines else ""


def _validate_log_trial(
    merged: dict,
    file: Path,
    lines: Mapping[tuple, int],
    origin: Mapping[str, tuple],
    key_origins: Mapping[str, tuple] | None = None,
) -> LogTrialConfig:
    """Validate a ``source: log`` trial; resolve its ``path`` against the file's folder.

    ``key_origins`` (:func:`_key_origins`) places an error, a missing ``path`` included, at
    the trial (``trials[i].path``) as for a simulated trial."""
    for k in ("timing", "trajectory"):  # fixed by the log; only inherited ones are dropped
        if k in merged and origin.get(k, ("defaults",))[0] != "trials":
            merged.pop(k)
    trial = validate_trial(
        merged, file=str(file), lines=lines, override_keys=origin, model=LogTrialConfig,
        key_origins=key_origins,
    )  # fmt: skip
    p = Path(trial.path).expanduser()
    if not p.is_absolute():
        p = file.parent / p
    return trial.model_copy(update={"path": os.path.normpath(p.absolute())})


def _resolve_robot(trial: AnyTrialConfig, file: Path) -> AnyTrialConfig:
    """``trial`` with its robot description's file resolved against the config's folder."""
    if not isinstance(trial, TrialConfig):
        return trial
    rb = trial.robot
    if not isinstance(rb, RobotDescription) or rb.package is not None:
        return trial
    key = "urdf" if rb.urdf is not None else "mjcf"
    p = Path(getattr(rb, key)).expanduser()
    if not p.is_absolute():
        p = file.parent / p
    robot = rb.model_copy(update={key: os.path.normpath(p.absolute())})
    return trial.model_copy(update={"robot": robot})


_TOP_KEYS = {"experiment", "description", "defaults", "trials", "sweep", "plugins"}


def _controller_for(kind: str) -> ControllerConfig:
    """The controller section a plugin observer's contract builds it from: the schema's
    defaults with ``kind`` (and its options at their defaults)."""
    return ControllerConfig(kind=kind)


def load_plugins(data: Mapping, file: Path, lines: Mapping[tuple, int]) -> list[Any]:
    """Load the installed plugins and those of the file's ``plugins:`` key (before any
    trial is validated: the schema reads the registries); ConfigError (one line naming the
    file and the key) if one cannot be loaded. Returns the ``plugins:`` ones, in order."""
    from scararepro import plugins

    try:
        plugins.load_installed(_controller_for)
    except plugins.PluginError as exc:
        raise ConfigError(f"{file}: installed plugin ({plugins.GROUP}) {exc}") from None
    items = data.get("plugins")
    if items is None:
        return []
    if not isinstance(items, list) or not all(isinstance(i, str) for i in items):
        raise ConfigError(
            f"{file}: plugins{_at(lines, ('plugins',))}: expected a list of module names "
            f"or .py files (relative to the config's folder), got {items!r}"[:300]
        )
    out = []
    for i, spec in enumerate(items):
        try:
            out.append(plugins.load(spec, file.parent, _controller_for))
        except plugins.PluginError as exc:
            raise ConfigError(f"{file}: plugins[{i}]{_at(lines, ('plugins', i))}: {exc}") from None
    return out


def ensure_plugins(trial: TrialConfig) -> None:
    """Load the plugins ``trial`` names that this process lacks (a worker's first trial)."""
    from scararepro import plugins

    try:
        plugins.ensure(trial.plugins, _controller_for)
    except plugins.PluginError as exc:
        raise ConfigError(f"trial {trial.name!r}: plugins: {exc}") from None


def plugin_refs(trial: AnyTrialConfig, named: list[Any]) -> tuple[PluginRef, ...]:
    """The plugins ``trial`` uses: every one its file names (``named``), then each installed
    one that registered an entry the trial selects by name (its saturation, the adaptation
    signal's saturation, its controller kind, its hardware effects, its trajectory)."""
    from scararepro import plugins

    chosen = list(named)
    if isinstance(trial, TrialConfig):
        keys = [("saturation", trial.saturation.kind), ("controller", trial.controller.kind)]
        keys.append(("saturation", trial.controller.adaptation_signal))
        keys += [("effect", e.kind) for e in trial.plant.effects]
        keys.append(("trajectory", getattr(trial.trajectory, "space", "joint")))
        for r, n in keys:
            p = plugins.origin(r, n)
            if p is not None and p.source == "entry_point" and p not in chosen:
                chosen.append(p)
    fields = ("source", "name", "version", "sha256", "path", "distribution")
    return tuple(PluginRef(**{k: getattr(p, k) for k in fields}) for p in chosen)


def load_experiment(path: Path, overrides: list[str] | None = None) -> Experiment:
    """Load and validate an experiment file; apply ``--set`` overrides to every trial."""
    path = Path(path)
    data, lines = load_yaml(path)
    file = str(path)
    if not isinstance(data, dict):
        got = "an empty document" if data is None else f"a {type(data).__name__}"
        raise ConfigError(
            f"{file}: top level (line 1): expected a mapping with 'experiment' and 'trials', "
            f"got {got}"
        )
    if "base" in data and "trials" not in data:
        raise ConfigError(
            f"{file}: has 'base:' and no 'trials:': this is a sweep spec; run it with "
            f"`scararepro sweep {file}`"
        )
    for k in data:
        if k not in _TOP_KEYS:
            raise ConfigError(
                f"{file}: {k}{_at(lines, (k,))}: unknown key{_did_you_mean(k, _TOP_KEYS)}; "
                f"expected one of {sorted(_TOP_KEYS)}"
            )
    name = data.get("experiment")
    if not isinstance(name, str) or not name or "/" in name:
        got = "missing" if "experiment" not in data else f"got {name!r}"
        raise ConfigError(
            f"{file}: experiment{_at(lines, ('experiment',))}: expected a non-empty name "
            f"without '/' ({got})"
        )
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise ConfigError(f"{file}: defaults{_at(lines, ('defaults',))}: expected a mapping")
    named = load_plugins(data, path, lines)
    trials_raw = data.get("trials")
    if not isinstance(trials_raw, list) or not trials_raw:
        got = "missing" if "trials" not in data else f"got {trials_raw!r}"[:80]
        raise ConfigError(
            f"{file}: trials{_at(lines, ('trials',))}: expected a non-empty list ({got})"
        )
    sets = parse_overrides(overrides or [])
    trials: list[AnyTrialConfig] = []
    names: set[str] = set()
    for i, t in enumerate(trials_raw):
        if not isinstance(t, dict):
            raise ConfigError(f"{file}: trials[{i}]{_at(lines, ('trials', i))}: expected a mapping")
        merged = _deep_merge(defaults, t)
        if "plugins" in merged:
            where = ("trials", i) if "plugins" in t else ("defaults",)
            raise ConfigError(
                f"{file}: {_fmt_path((*where, 'plugins'))}{_at(lines, (*where, 'plugins'))}: "
                "plugins is a top-level key of the experiment file"
            )
        origin = {k: ("defaults",) for k in defaults}
        origin.update({k: ("trials", i) for k in t})
        for k, v in sets:
            set_path(merged, k, v)
            origin[k.split(".")[0]] = ("--set",)
        trial: AnyTrialConfig
        if merged.get("source") == "log":
            trial = _validate_log_trial(
                merged, path, lines, origin, _key_origins(defaults, t, i, sets)
            )
        else:
            trial = validate_trial(
                merged, file=file, lines=lines, override_keys=origin,
                key_origins=_key_origins(defaults, t, i, sets),
            )  # fmt: skip
            trial = _resolve_robot(trial, path)
        refs = plugin_refs(trial, named)
        if refs and isinstance(trial, TrialConfig):
            trial = trial.model_copy(update={"plugins": refs})
        if trial.name in names:
            raise ConfigError(
                f"{file}: trials[{i}].name{_at(lines, ('trials', i, 'name'))}: "
                f"duplicate trial name {trial.name!r}"
            )
        names.add(trial.name)
        trials.append(trial)
    return Experiment(
        name=name,
        description=str(data.get("description", "")),
        source_path=file,
        trials=tuple(trials),
        raw=data,
        overrides=tuple(overrides or ()),
    )
