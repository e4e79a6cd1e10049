"""Fast closed loop: the equations of :func:`scararepro.core.sim.simulate`, compiled with numba.

This module is the Python side of a second implementation of the reference loop
(``sim.simulate`` with ``controllers.SMC`` and its ``NoObserver`` / ``GRNNObserver`` /
``MLPObserver``). The compiled side is :mod:`scararepro.core.kernel`: one ``@njit`` function
per stage of the reference loop and :func:`~scararepro.core.kernel.run_trial`, the sample
loop that calls them in the reference's order, on a trial given as the named, typed groups
of :mod:`scararepro.core.kernel_groups`. ``sim.py`` and the kernel are peers over
:mod:`scararepro.core.scenario` (true plant, sample grid and reference, fault mask, result
layout). Everything that is not the per-sample recursion is done here in Python with the
reference's own code and passed in through those groups (:func:`prepare`):

* the reference trajectory on the sample grid (``scenario.reference_arrays``, kept per
  process for trials that share a trajectory): ``Reference``;
* the observer's structure (GRNN centres, origins, scales; MLP initial weights and
  feature scale) read from an ``SMC`` built exactly as the reference builds it: ``Observer``;
* the measurement noise, drawn with ``numpy.random.default_rng(seed)`` as a
  ``(K + 1, 4)`` array: the reference draws one ``standard_normal(4)`` per measurement
  taken, the same stream; the kernel consumes one row per measurement taken: ``Sensing``;
* the communication-fault mask, ``scenario.fault_mask``: ``Faults``;
* the two saturations, as compiled first-class functions: each registry entry of
  :mod:`scararepro.core.saturation` gives a scalar form that is compiled here as it is
  (:func:`compiled_saturation`), so a newly registered saturation runs compiled too;
* with ``plant.engine: mujoco``, the true plant: the ``MujocoArm`` the reference builds, the
  model after the payload change (``MujocoArm.model_for``) and MuJoCo's C ``mj_step`` as a
  first-class function of a run-time address (:func:`mujoco_step`; docs/mujoco.md), which
  the kernel's ``advance_mujoco`` calls with the models' and the data's addresses. An address
  is an argument, never a constant of the compiled code, so the kernel stays cached on disk;
  other trials pass a no-op of the same type and need no mujoco.

The variants' codes come from their registries (``controllers.CONTROLLERS[...]
.engine_code``, ``ROBUST_LAWS``, ``LAW_FORMS``, ``LOOPS``); the kernel's branches are the
``OBS_*`` / ``R_*`` / ``LAW_*`` / ``LOOP_*`` constants of :mod:`~scararepro.core.kernel`
(re-exported here), which the registries' own tests (``tests/test_observers.py``) hold
them to.

The contract is ``tests/test_engine.py``: IAE equal to the reference's to 1e-12 relative
and series to 1e-10 absolute, for every controller x saturation x law form x loop mode
and every option. The two implementations differ only in the summation order inside
numpy's matmul / einsum / BLAS (the kernel uses plain loops), a few ulp per sample, and in
``np.linalg.solve`` (two-mass joints, stick friction), whose LAPACK forms two products with
FMA where ``kernel._solve2`` does not: an ulp of the larger term.

What the kernel implements is derived from its groups: :data:`KNOWN_KEYS` is the union of
the config keys each group of :mod:`~scararepro.core.kernel_groups` reads, and
:data:`KNOWN_CHOICES` the ``Literal`` values they implement. What it does not (a controller
kind with ``engine_code=None``, a saturation without a scalar form or whose scalar form
numba cannot compile, a config key no group reads set away from its default) is reported by
:func:`check_supported`, the one test used by :func:`available` and :func:`prepare`;
:func:`run` (the one place that chooses the loop) then falls back to the reference with
``engine="auto"`` and raises :class:`EngineUnsupported` (one line) with ``"numba"``.

Cost. Compilation is cached on disk (``__pycache__``): the first use in a checkout
compiles the kernel's ~45 functions (90 s on a 2-core machine at load ~8, ``make bench``;
each saturation ~0.1 s more); later processes load it in ~1.3 s (plus ~0.5 s to import
numba). Warm, one sample of the paper's GRNN-SMC (45 neurons) takes ~1 us, 1.02x the same
loop in C at ``gcc -O2`` in the same run.

Memory: a trial holds its series, ``(K + 1) x 14`` float64 plus the reference
``(K + 1) x 7``: a 50 s trial at 1 kHz is 50 001 x 21 x 8 B = 8.4 MB (the returned
:class:`~scararepro.core.scenario.SimResult` arrays are 7.6 MB).

Examples
--------
>>> from scararepro.config import TrialConfig
>>> cfg = TrialConfig(name="demo", timing={"T": 0.05})
>>> res = simulate(cfg)
>>> res.status, res.e.shape
('ok', (51, 2))
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, get_args

import numpy as np
from numba import cfunc, types
from numba.core.types.function_type import WrapperAddressProtocol
from pydantic import BaseModel

from scararepro.config import TrialConfig
from scararepro.core import controllers as ctl
from scararepro.core import hardware as hw
from scararepro.core import kernel_groups as kg
from scararepro.core import saturation as satmod
from scararepro.core.kernel import (  # noqa: F401  (the kernel's names, as before the split)
    ARM_FIELDS,
    KERNEL_COLUMNS,
    LAW_PAPER,
    LAW_TEXTBOOK,
    LOOP_PREVIOUS,
    LOOP_SOLVE,
    NCOL,
    OBS_GRNN,
    OBS_MLP,
    OBS_NONE,
    OK,
    PLANT_ELASTIC,
    PLANT_MUJOCO,
    PLANT_RIGID,
    PLANT_STICK,
    R_DEADZONE,
    R_EMOD,
    R_NONE,
    R_PROJECTION,
    R_SIGMA,
    _outside,
    _rk4_rigid,
    _stick_substep,
    run_trial,
)
from scararepro.core.scenario import (
    AT_SAMPLE,
    SimResult,
    divergence_reason,
    fault_mask,
    plant_params,
    plant_problem,
    reference_arrays,
)


class EngineUnsupported(Exception):
    """The compiled engine cannot run this config; ``str()`` is one line saying why."""


#: Values of the schema's ``Literal`` options that the kernel implements (its groups').
KNOWN_CHOICES: dict[tuple[str, ...], tuple[str, ...]] = dict(kg.GROUP_CHOICES)

#: Config keys whose effect the kernel implements (a key path, or a subtree's root): the
#: keys its groups read (:func:`scararepro.core.kernel_groups.known_keys`), besides the
#: sections of the registered observers (:func:`known_keys`). A key added to the schema
#: later runs here only while it has its default value.
KNOWN_KEYS: frozenset[str] = kg.known_keys()

#: Keys of the schema the kernel does not implement: off their default, ``auto`` runs the
#: reference loop and says so (``result.extra["engine_fallback"]``), ``numba`` refuses.
REFERENCE_ONLY: frozenset[str] = frozenset(
    {"robot", "trajectory.posture", "trajectory.height"}  # a described arm (docs/model.md 2.10)
    # Python objects of plugins: a hardware effect, an observer's settings (docs/extending.md)
    | {"plant.effects", "controller.options"}
)


def known_keys() -> frozenset[str]:
    """:data:`KNOWN_KEYS` plus ``controller.<section>`` of every registered observer.

    A compiled observer's section is implemented by the kernel; an uncompiled one's only
    matters when its ``kind`` is chosen, which :func:`check_supported` refuses already.
    """
    sections = {f"controller.{e.section}" for e in ctl.CONTROLLERS.values() if e.section}
    return KNOWN_KEYS | sections


# ----------------------------------------------------------------------------- Python side
_SIG = types.float64(types.float64)
_COMPILED: dict[int, Any] = {}


def compiled_saturation(entry: satmod.Saturation) -> Any:
    """The scalar form of a registered saturation, compiled as a ``float64(float64)`` cfunc
    (cached on disk when its source file allows, else per process).

    Raises :class:`EngineUnsupported` if the entry has no scalar form or numba cannot
    compile it.
    """
    scalar = getattr(entry, "scalar", None)
    name = getattr(entry, "name", "?")
    if scalar is None:
        raise EngineUnsupported(f"saturation {name!r} has no scalar form to compile")
    key = id(scalar)
    hit = _COMPILED.get(key)
    if hit is not None and hit[0] is scalar:
        return hit[1]
    try:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # "cannot cache": retry without the disk cache
                fn = cfunc(_SIG, cache=True)(scalar)
        except Exception:
            fn = cfunc(_SIG, cache=False)(scalar)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise EngineUnsupported(
            f"saturation {name!r}: numba cannot compile its scalar form ({first})"
        ) from None
    _COMPILED[key] = (scalar, fn)
    return fn


#: The type of ``mj_step(const mjModel*, mjData*)`` as the kernel calls it: the two
#: pointers as integers (the same registers in the C ABI of every 64-bit platform numba runs
#: on), so that the kernel takes ``model._address`` / ``data._address`` as they are.
_MJ_SIG = types.void(types.intp, types.intp)


class _CFunction(WrapperAddressProtocol):
    """A C function at a run-time address as a numba first-class function of ``_MJ_SIG``.

    numba reads the address when it unboxes the argument, at each call of the kernel, so
    no address of this process is compiled into the kernel or its disk cache.
    """

    def __init__(self, address: int) -> None:
        self._address = int(address)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return _MJ_SIG


def _mj_nop(m, d):  # the kernel's mjstep when the plant is not MuJoCo (never called)
    pass


@lru_cache(maxsize=1)
def no_mujoco_step() -> Any:
    """A no-op of ``_MJ_SIG`` (a cfunc, cached on disk): needs no mujoco."""
    return cfunc(_MJ_SIG, cache=True)(_mj_nop)


@lru_cache(maxsize=1)
def mujoco_step() -> _CFunction:
    """MuJoCo's C ``mj_step`` as a first-class function of ``_MJ_SIG`` (imports mujoco)."""
    from scararepro.core.mujoco_plant import c_function_address

    return _CFunction(c_function_address("mj_step"))


@dataclass(frozen=True)
class Variants:
    """The registry entries one config selects, as :func:`check_supported` resolved them."""

    sat: satmod.Saturation
    adapt_sat: satmod.Saturation
    controller: ctl.ControllerKind
    robust: ctl.RobustLaw
    law_form: ctl.Choice
    loop: ctl.Choice

    @property
    def observer_code(self) -> int:
        code = self.controller.engine_code
        assert code is not None  # check_supported refuses None
        return code

    @property
    def robust_code(self) -> int:
        code = self.robust.engine_code
        assert code is not None
        return code


def _model_types(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic model classes inside a field annotation (unions, Annotated, Optional)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _model_types(a)]


@lru_cache(maxsize=4)
def _unknown_paths(known: frozenset[str]) -> tuple[tuple[str, ...], ...]:
    """Leaf key paths of the schema that ``known`` does not cover (computed once)."""
    out: list[tuple[str, ...]] = []

    def walk(model: type[BaseModel], path: tuple[str, ...]) -> None:
        for name, f in model.model_fields.items():
            p = (*path, name)
            key = ".".join(p)
            if any(key == k or key.startswith(k + ".") for k in known):
                continue
            subs = _model_types(f.annotation)
            if subs:
                for m in subs:
                    walk(m, p)
            elif p not in out:
                out.append(p)

    walk(TrialConfig, ())
    return tuple(out)


def _off_default(cfg: TrialConfig, path: tuple[str, ...]) -> tuple[bool, Any]:
    """``(True, value)`` if the key at ``path`` is present and differs from its default."""
    obj: Any = cfg
    for k in path[:-1]:
        obj = getattr(obj, k, None)
        if not isinstance(obj, BaseModel):
            return False, None
    field = type(obj).model_fields.get(path[-1])
    if field is None:
        return False, None
    value = getattr(obj, path[-1])
    return value != field.get_default(call_default_factory=True), value


def check_supported(cfg: TrialConfig) -> Variants:
    """Raise :class:`EngineUnsupported` (one line) if the kernel does not implement ``cfg``;
    else return the registry entries it selects.

    The one test of what the compiled engine runs, used by :func:`available`,
    :func:`prepare` and so :func:`run`. It compiles the saturations (once per process).
    """
    if cfg.plant.engine == "mujoco":
        from scararepro.core.mujoco_plant import missing

        why = missing()
        if why:
            raise EngineUnsupported(why)
    c = cfg.controller
    sat = satmod.SATURATIONS.get(cfg.saturation.kind)
    asat_name = cfg.saturation.kind if c.adaptation_signal == "saturation" else c.adaptation_signal
    asat = satmod.adaptation_saturation(cfg.saturation.kind, c.adaptation_signal)
    if not isinstance(sat, satmod.Saturation) or not isinstance(asat, satmod.Saturation):
        name = asat_name if isinstance(sat, satmod.Saturation) else cfg.saturation.kind
        raise EngineUnsupported(f"saturation {name!r} is not a registered Saturation entry")
    compiled_saturation(sat)
    compiled_saturation(asat)
    kind = ctl.CONTROLLERS.get(c.kind)
    if not isinstance(kind, ctl.ControllerKind) or kind.engine_code is None:
        raise EngineUnsupported(f"controller kind {c.kind!r} has no compiled observer")
    robust = ctl.ROBUST_LAWS.get(c.robust.kind)
    if robust is None or robust.engine_code is None:
        raise EngineUnsupported(f"robust kind {c.robust.kind!r} is not compiled")
    law, loop = ctl.LAW_FORMS.get(c.law_form), ctl.LOOPS.get(c.loop)
    if law is None or loop is None:
        raise EngineUnsupported(f"law_form {c.law_form!r} / loop {c.loop!r} is not compiled")
    for path, values in KNOWN_CHOICES.items():
        obj: Any = cfg
        for k in path:
            obj = getattr(obj, k)
        if obj not in values:
            raise EngineUnsupported(f"config key {'.'.join(path)} = {obj!r} is not implemented")
    if cfg.plant.effects:  # the added effects of plugins (hardware.EFFECTS) are Python code
        kinds = ", ".join(repr(e.kind) for e in cfg.plant.effects)
        raise EngineUnsupported(f"hardware effect {kinds} (plant.effects) is not compiled")
    for path in _unknown_paths(known_keys()):
        off, value = _off_default(cfg, path)
        if off:
            raise EngineUnsupported(f"config key {'.'.join(path)} = {value!r} is not implemented")
    return Variants(sat, asat, kind, robust, law, loop)


@dataclass
class _MujocoPlant:
    """The kernel's MuJoCo group and ``mj_step``; ``keep`` holds what the addresses point into."""

    step: Any
    group: kg.Mujoco
    keep: tuple = ()


_EMPTY1 = np.zeros(0)
_EMPTY2 = np.zeros((0, 2))
_EMPTY4 = np.zeros((0, 4))
_NO_FAULT = np.zeros(0, dtype=np.int8)
#: ``Mujoco.bad`` when the plant is not MuJoCo: strided like MujocoArm.bad_values (a field
#: of MuJoCo's warning structs), so that the kernel keeps one compiled signature.
_NO_BAD = np.zeros(4, dtype=np.int32)[::2]


def _no_mujoco() -> _MujocoPlant:
    group = kg.Mujoco(np.zeros(3, dtype=np.int64), _EMPTY1, _EMPTY1, _EMPTY1, _NO_BAD)
    return _MujocoPlant(no_mujoco_step(), group)


def _mujoco_plant(cfg: TrialConfig, q0: tuple, dq0: tuple) -> _MujocoPlant:
    """The MuJoCo arm of ``cfg`` (:func:`scenario.mujoco_arm`, as ``sim._TruePlant``), at
    ``(q0, dq0)``, and the model after the payload change (:meth:`MujocoArm.model_for`)."""
    from scararepro.core.scenario import mujoco_arm, mujoco_params

    pay = cfg.plant.payload
    mj = mujoco_arm(cfg, plant_params(cfg, pay.mass))
    mj.reset(q0, dq0)
    after = mj.model
    if pay.change is not None:
        after = mj.model_for(mujoco_params(plant_params(cfg, pay.change.mass)))
    d = mj.data
    addr = np.array([mj.model._address, after._address, d._address], dtype=np.int64)
    group = kg.Mujoco(addr, d.qpos, d.qvel, d.ctrl, mj.bad_values)
    return _MujocoPlant(mujoco_step(), group, (mj, after))


def _vec(x: Any, n: int = 2) -> Any:
    """``n`` floats (a scalar broadcast), for a group's small vector field."""
    return tuple(float(v) for v in np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)))


def _arm_row(p) -> kg.ArmRow:
    return kg.ArmRow(*(float(getattr(p, f)) for f in ARM_FIELDS))


def _plant_kind(cfg: TrialConfig) -> int:
    """``Plant.kind``, chosen as ``sim._TruePlant`` chooses its kind."""
    pc = cfg.plant
    if pc.engine == "mujoco":
        return PLANT_MUJOCO
    if not pc.elasticity.is_off():
        return PLANT_ELASTIC
    return PLANT_STICK if pc.friction.stick is not None else PLANT_RIGID


def _law(cfg: TrialConfig, smc: ctl.SMC, v: Variants) -> kg.Law:
    model = _arm_row(ctl.nominal_model(cfg.controller))
    return kg.Law(
        _vec(smc.alpha), _vec(smc.xi), float(smc.b1), float(smc.b2),
        v.law_form.engine_code == LAW_TEXTBOOK, v.loop.engine_code == LOOP_SOLVE,
        float(ctl.LOOP_DET_MIN), model,
    )  # fmt: skip


def _observer(code: int, obs) -> tuple[kg.Observer, kg.Network]:
    """The observer's structure as the kernel's groups (``OBS_*``)."""
    z2, z4, one2, one4 = _vec(0.0), _vec(0.0, 4), _vec(1.0), _vec(1.0, 4)  # unused scales: 1

    def arr(x) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=np.float64)

    if code == OBS_NONE:
        return (
            kg.Observer(code, False, 0.0, z4, one4, z2, one2, 0.0, 0.0),
            kg.Network(_EMPTY4, _EMPTY2, _EMPTY4, _EMPTY1),
        )
    if code == OBS_GRNN:
        diagonal = obs.cfg.input_coupling == "diagonal"
        return kg.Observer(
            code, diagonal, float(obs.cfg.spread), _vec(obs.origin, 4), _vec(obs.scale, 4),
            _vec(obs.chi_origin), _vec(obs.chi_scale), 0.0, 0.0,
        ), kg.Network(arr(obs.centres), arr(obs.chi_centres), _EMPTY4, _EMPTY1)  # fmt: skip
    if code == OBS_MLP:
        return kg.Observer(
            code, False, 0.0, _vec(obs.mid, 4), _vec(obs.half, 4), z2, one2,
            float(obs.feature_scale), float(obs.cfg.hidden_gain),
        ), kg.Network(_EMPTY4, _EMPTY2, arr(obs.w1), arr(obs.c))  # fmt: skip
    raise EngineUnsupported(f"observer engine code {code} is not a branch of the kernel")


def _adaptation(cfg: TrialConfig, obs: kg.Observer, v: Variants) -> kg.Adaptation:
    g, rb, ts = cfg.controller.gains, cfg.controller.robust, cfg.timing.Ts
    bound = float(rb.bound) if rb.bound is not None else np.inf
    return kg.Adaptation(
        ts * g.b3, ts * g.b4, ts * obs.hidden_gain, v.robust_code, float(rb.sigma),
        float(rb.nu), float(rb.d0), bound,
    )  # fmt: skip


def _sensing(cfg: TrialConfig, k_total: int, kind: int) -> kg.Sensing:
    pc, tm = cfg.plant, cfg.timing
    noisy = pc.noise.q_std > 0.0 or pc.noise.dq_std > 0.0
    noise = np.random.default_rng(tm.seed).standard_normal((k_total + 1, 4)) if noisy else _EMPTY4
    at_motor = kind == PLANT_ELASTIC and pc.elasticity.measure == "motor"
    return kg.Sensing(
        int(pc.delay.measurement), at_motor, noisy, noise, float(pc.noise.q_std),
        float(pc.noise.dq_std), float(pc.quantisation.q_step), float(pc.quantisation.dq_step),
        pc.velocity.estimate == "difference", float(hw.lowpass_gain(pc.velocity.cutoff, tm.Ts)),
    )  # fmt: skip


def _faults(cfg: TrialConfig, k_total: int) -> kg.Faults:
    mask = _NO_FAULT
    if cfg.faults.rate > 0.0:
        faulty = fault_mask(cfg, k_total + 1)
        mask = faulty.astype(np.int8) if faulty.any() else _NO_FAULT
    return kg.Faults(mask, cfg.faults.target == "measurement")


def _plant_groups(cfg: TrialConfig, kind: int) -> tuple:
    """``(Plant, Drive, Elastic, Stick, Limits)``: the true plant's groups."""
    pc = cfg.plant
    pay = pc.payload
    before = plant_params(cfg, pay.mass)
    after = plant_params(cfg, pay.change.mass) if pay.change is not None else before
    rows = (_arm_row(before), _arm_row(after))
    t_change = float(pay.change.time) if pay.change is not None else np.inf
    # on MuJoCo the drive's lag is its filter actuator and the drive itself ideal (as sim)
    drv = hw.make_drive(type(pc.actuator)() if kind == PLANT_MUJOCO else pc.actuator)
    el, z2 = pc.elasticity, _vec(0.0)
    elastic = kg.Elastic(z2, z2, z2)
    if kind == PLANT_ELASTIC:
        elastic = kg.Elastic(_vec(el.stiffness), _vec(el.damping), _vec(el.motor_inertia))
    smooth = (rows[0]._replace(fc1=0.0, fc2=0.0), rows[1]._replace(fc1=0.0, fc2=0.0))  # _smooth
    stick = kg.Stick(0.0, 0.0, smooth)
    if kind == PLANT_STICK:
        st = pc.friction.stick
        assert st is not None
        stick = kg.Stick(float(st.static_scale), float(st.stribeck_velocity), smooth)
    return (
        kg.Plant(kind, rows, t_change),
        kg.Drive(not drv.ideal, _vec(drv.wc), _vec(drv.rate)),
        elastic,
        stick,
        kg.Limits(float(pc.dq_max), float(pc.e_max), float(pc.w_max)),
    )


@dataclass
class _Prepared:
    """A trial ready for :func:`~scararepro.core.kernel.run_trial`."""

    trial: kg.Trial
    state: kg.State
    sat: Any
    asat: Any
    mj: _MujocoPlant
    variants: Variants

    @property
    def t(self) -> np.ndarray:
        return self.trial.ref.t

    def args(self, ser: np.ndarray) -> tuple:
        """The kernel's arguments, writing the series into ``ser``.

        With the MuJoCo plant the kernel steps ``self.mj``'s data in place: call it once
        per :func:`prepare`.
        """
        return (self.trial, self.state, self.sat, self.asat, self.mj.step, ser)


def prepare(cfg: TrialConfig) -> _Prepared:
    """Everything the kernel needs for ``cfg``, built with the reference's own code.

    Raises :class:`EngineUnsupported` via :func:`check_supported`.
    """
    v = check_supported(cfg)
    why = plant_problem(cfg)
    if why:  # as the reference loop
        raise ValueError(why)
    c, tm, pc = cfg.controller, cfg.timing, cfg.plant
    t, q_ref, dq_ref, ddq_ref, lo, hi = reference_arrays(cfg)
    k_total = len(t) - 1
    smc = ctl.SMC(c, cfg.saturation.kind, lo, hi, reference=np.hstack([q_ref, dq_ref]))
    q0 = _vec(q_ref[0] + np.asarray(cfg.trajectory.initial_error))
    dq0 = _vec(dq_ref[0] + np.asarray(cfg.trajectory.initial_velocity_error))
    kind = _plant_kind(cfg)
    obs, net = _observer(v.observer_code, smc.observer)
    plant, drive, elastic, stick, limits = _plant_groups(cfg, kind)
    mj = _mujoco_plant(cfg, q0, dq0) if kind == PLANT_MUJOCO else _no_mujoco()
    u_max = float(pc.u_max) if pc.u_max is not None else np.inf
    trial = kg.Trial(
        timing=kg.Timing(float(tm.Ts), tm.Ts / tm.substeps, k_total, int(tm.substeps)),
        ref=kg.Reference(t, q_ref, dq_ref, ddq_ref, q0, dq0),
        law=_law(cfg, smc, v),
        obs=obs,
        net=net,
        adapt=_adaptation(cfg, obs, v),
        sense=_sensing(cfg, k_total, kind),
        faults=_faults(cfg, k_total),
        cmd=kg.Command(pc.u_max is not None, u_max, int(pc.delay.command)),
        plant=plant,
        drive=drive,
        elastic=elastic,
        stick=stick,
        limits=limits,
        mujoco=mj.group,
    )
    sat, asat = compiled_saturation(v.sat), compiled_saturation(v.adapt_sat)
    na = len(net.cen) if obs.kind == OBS_GRNN else len(net.w1)
    nb = len(net.chi_cen) if obs.kind == OBS_GRNN else len(net.w1)
    state = kg.new_state(na, nb, len(net.w1), trial.sense.delay, trial.cmd.delay)
    return _Prepared(trial, state, sat, asat, mj, v)


def _status(cfg: TrialConfig, t: np.ndarray, code: int, last: int, value: float):
    """``(status, diverged_at, reason)`` with the reference's strings."""
    if code == OK:
        return "ok", None, None
    when = float(t[last - 1]) if code in AT_SAMPLE else float(t[last])
    return "diverged", when, divergence_reason(code, value, cfg)


def _result(cfg, pr: _Prepared, ser, code, last, fb, dqv) -> SimResult:
    status, when, reason = _status(cfg, pr.t, code, last, dqv)
    s = ser[:last]
    return SimResult(
        t=pr.t[:last], q=s[:, 0:2], dq=s[:, 2:4], q_ref=pr.trial.ref.q[:last],
        dq_ref=pr.trial.ref.dq[:last], e=s[:, 4:6], r=s[:, 6:8], u=s[:, 8:10],
        delta_hat=s[:, 10:12], w_norms=s[:, 12:14], links=cfg.plant.link_lengths,
        status=status, diverged_at=when, reason=reason, loop_fallbacks=int(fb),
        extra={"engine": "numba"},
    )  # fmt: skip


def simulate(cfg: TrialConfig, progress=None) -> SimResult:
    """Compiled equivalent of :func:`scararepro.core.sim.simulate` (same result, ~100x faster).

    Raises :class:`EngineUnsupported` for options the kernel does not implement.
    ``progress``, if given, is called once as ``progress(K, K)`` at the end.
    """
    pr = prepare(cfg)
    ser = np.empty((len(pr.t), NCOL))
    code, last, fb, dqv = run_trial(*pr.args(ser))
    if progress is not None:
        progress(len(pr.t) - 1, len(pr.t) - 1)
    return _result(cfg, pr, ser, code, last, fb, dqv)


_WARM: dict[str, float] = {}


def warmup() -> float:
    """Compile (or load from numba's on-disk cache) the kernel; seconds it took.

    The first call in a fresh checkout compiles (~30-90 s, with the machine's load); later
    processes load the cache in ~1 s. Calls after the first in a process return 0.
    """
    if "single" in _WARM:
        return 0.0
    t0 = time.perf_counter()
    simulate(TrialConfig(name="warmup", timing={"T": 0.002, "Ts": 0.001}))
    _WARM["single"] = time.perf_counter() - t0
    return _WARM["single"]


def available(cfg: TrialConfig) -> bool:
    """Whether the compiled engine can run ``cfg`` (:func:`check_supported` passes)."""
    return unsupported_reason(cfg) is None


def unsupported_reason(cfg: TrialConfig) -> str | None:
    """Why the compiled engine cannot run ``cfg`` (one line), or None if it can."""
    try:
        check_supported(cfg)
    except EngineUnsupported as exc:
        return str(exc)
    return None
