"""Any arm from a robot description (URDF or MJCF): the true plant and the nominal model.

A ``robot:`` section (:class:`scararepro.config.RobotDescription`) names a file; this module
reads it once (:func:`load`), cleans it for pure dynamics and gives

* the true plant, :class:`RobotPlant`: MuJoCo with one torque motor per joint (the
  description's own actuators, position servos included, are dropped), RK4 at
  ``Ts / substeps``, and the mismatch written into the model's fields (masses and inertias
  scaled, damping, dry friction as ``frictionloss``, armature, a payload on the tip body and
  its mid-run change as a second model of the same sizes);
* the controller's nominal model, :class:`PinocchioNominal`: Pinocchio's CRBA and RNEA on
  the same cleaned description (gravity included), plus the description's joint damping and
  its Coulomb friction ``f sign(dq)``, the same terms eq. (4) gives the SR-800.

Cleaning (the same for both engines): visual and collision geometry removed, ``continuous``
joints made ``revolute`` without limits, the ``freeze`` joints made ``fixed`` at 0. Refused,
each in one line naming the file and the element (:class:`RobotError`): a missing or
malformed file, an unknown joint in ``freeze``, a joint type other than revolute, prismatic
or fixed (or a hinge/slide in MJCF), a mimic joint left moving, a moving body without mass.

Both engines are optional (``pip install 'scararepro[robots]'`` brings Pinocchio and
example-robot-data; ``mujoco`` is the ``mujoco`` extra): :func:`missing` gives the one line.
docs/model.md 2.10 explains the choices.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from scararepro.config import RobotDescription

#: What a ``robot:`` description needs installed (the one message).
MISSING = "robot: a robot description needs Pinocchio and MuJoCo: pip install 'scararepro[robots]'"
#: Packages whose robot files ``robot.package`` may name, and the folder they sit in.
PACKAGES = {"example-robot-data": "share/example-robot-data/robots"}
#: Limits written for a ``continuous`` joint made ``revolute`` (never reached: limits are off).
UNLIMITED = 1.0e6


class RobotError(ValueError):
    """A description that cannot be used; ``str()`` is one line naming the file and element."""


def missing() -> str | None:
    """:data:`MISSING` if Pinocchio or MuJoCo cannot be imported, else None."""
    try:
        import mujoco  # noqa: F401
        import pinocchio  # noqa: F401
    except ImportError:
        return MISSING
    return None


def description_file(desc: RobotDescription) -> Path:
    """The description's file: ``urdf`` / ``mjcf``, or ``model`` inside ``package``."""
    if desc.package is None:
        return Path(desc.path)
    return _package_file(desc.package, desc.model)


@lru_cache(maxsize=32)
def _package_file(package: str, model: str) -> Path:
    """``model`` inside the installed ``package`` (cached: reading a package's file list
    costs about 25 ms, a tenth of a 20 s 7-joint trial on the compiled loop)."""
    folder = PACKAGES.get(package)
    if folder is None:
        raise RobotError(f"robot.package: {package!r}; expected one of {sorted(PACKAGES)}")
    from importlib import metadata

    try:
        files = metadata.files(package) or []
    except metadata.PackageNotFoundError:
        raise RobotError(
            f"robot.package: {package} is not installed: pip install 'scararepro[robots]'"
        ) from None
    want = f"{folder}/{model}".replace("\\", "/")
    for f in files:
        if str(f).replace("\\", "/").endswith(want):
            return Path(str(f.locate()))
    raise RobotError(f"robot.model: {model!r} is not a file under {package}'s robots/")


# ----------------------------------------------------------------------------- loading
@dataclass(frozen=True)
class Description:
    """A cleaned description: its text for both engines and what the loop needs to know.

    ``joints``: the moving joints in the order of q (MuJoCo's and Pinocchio's, checked
    equal); ``lower``, ``upper``: their limits (``-inf, inf`` when unlimited); ``tip``: the
    body carrying the payload and the recorded point; ``damping``, ``friction``: the
    description's per-joint viscous and Coulomb terms (the nominal model's).
    """

    file: str
    kind: str  # "urdf" or "mjcf"
    text: str
    joints: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    tip: str
    tip_offset: tuple[float, float, float]
    gravity: bool
    damping: np.ndarray
    friction: np.ndarray

    @property
    def n(self) -> int:
        return len(self.joints)


def load(desc: RobotDescription) -> Description:
    """Read and clean ``desc``'s file (cached per file content and options)."""
    path = description_file(desc)
    if not path.is_file():
        raise RobotError(f"{path}: robot description file does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotError(f"{path}: cannot read as UTF-8 text ({exc})") from None
    kind = "mjcf" if desc.mjcf is not None else "urdf"
    if desc.package is not None and path.suffix.lower() == ".xml":
        kind = "mjcf"
    return _load(
        str(path), kind, text, tuple(desc.freeze), desc.tip, tuple(desc.tip_offset),
        desc.gravity == "on",
    )  # fmt: skip


@lru_cache(maxsize=16)
def _load(
    file: str,
    kind: str,
    text: str,
    freeze: tuple[str, ...],
    tip: str | None,
    tip_offset: tuple[float, float, float],
    gravity: bool,
) -> Description:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotError(f"{file}: not well-formed XML ({exc})") from None
    if kind == "urdf":
        return _clean_urdf(file, root, freeze, tip, tip_offset, gravity)
    return _clean_mjcf(file, root, freeze, tip, tip_offset, gravity)


def _clean_urdf(file, root, freeze, tip, tip_offset, gravity) -> Description:
    if root.tag != "robot":
        raise RobotError(f"{file}: root element <{root.tag}>; a URDF has <robot>")
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for el in root.findall("transmission") + root.findall("gazebo") + root.findall("mujoco"):
        root.remove(el)
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name in freeze:
        if name not in joints:
            moving = [n for n, j in joints.items() if j.get("type") != "fixed"]
            raise RobotError(f"{file}: robot.freeze: joint {name!r} is not in the model "
                             f"(its moving joints: {', '.join(map(str, moving))})")  # fmt: skip
        j = joints[name]
        j.set("type", "fixed")
        for tag in ("limit", "mimic", "axis", "dynamics", "safety_controller", "calibration"):
            for el in j.findall(tag):
                j.remove(el)
    names, lower, upper, damping, friction = [], [], [], [], []
    for name, j in joints.items():
        jt = j.get("type")
        if jt == "fixed":
            continue
        if jt not in ("revolute", "continuous", "prismatic"):
            raise RobotError(
                f"{file}: joint {name!r} has type {jt!r}; supported: revolute, continuous, "
                "prismatic, fixed (freeze it with robot.freeze, or remove it)"
            )
        if j.find("mimic") is not None:
            raise RobotError(
                f"{file}: joint {name!r} is a mimic joint; freeze it (robot.freeze) or remove it"
            )
        lim = j.find("limit")
        if jt == "continuous":
            j.set("type", "revolute")
            if lim is None:
                lim = ET.SubElement(j, "limit")
            lim.set("lower", repr(-UNLIMITED))
            lim.set("upper", repr(UNLIMITED))
            lim.set("effort", lim.get("effort", "0"))
            lim.set("velocity", lim.get("velocity", "0"))
            lower.append(-math.inf)
            upper.append(math.inf)
        else:
            if lim is None:
                raise RobotError(f"{file}: joint {name!r} ({jt}) has no <limit>")
            lower.append(_num(file, name, lim, "lower", 0.0))
            upper.append(_num(file, name, lim, "upper", 0.0))
            lim.set("effort", lim.get("effort", "0"))
            lim.set("velocity", lim.get("velocity", "0"))
        dyn = j.find("dynamics")
        damping.append(_num(file, name, dyn, "damping", 0.0) if dyn is not None else 0.0)
        friction.append(_num(file, name, dyn, "friction", 0.0) if dyn is not None else 0.0)
        names.append(str(name))
    if not names:
        raise RobotError(f"{file}: no moving joint left (all fixed or frozen)")
    links = [ln.get("name") for ln in root.findall("link")]
    tip_body = tip or _last_child(joints[names[-1]])
    if tip_body not in links:
        raise RobotError(f"{file}: robot.tip: link {tip_body!r} is not in the model")
    # MuJoCo's URDF reader: keep every body (fusestatic off: the tip keeps its name), take
    # the inertias as given (no balancing, none from geometry: there is none left)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mj, "compiler",
        {"fusestatic": "false", "inertiafromgeom": "false", "balanceinertia": "false",
         "discardvisual": "true", "angle": "radian", "autolimits": "true"},
    )  # fmt: skip
    return Description(
        file=file, kind="urdf", text=ET.tostring(root, encoding="unicode"),
        joints=tuple(names), lower=np.array(lower), upper=np.array(upper), tip=str(tip_body),
        tip_offset=tip_offset, gravity=gravity, damping=np.array(damping),
        friction=np.array(friction),
    )  # fmt: skip


def _last_child(joint) -> str:
    """The child link of the last moving joint (the default tip)."""
    child = joint.find("child")
    return str(child.get("link")) if child is not None else ""


def _num(file: str, joint: str, el, key: str, default: float) -> float:
    v = el.get(key)
    if v is None:
        return default
    try:
        x = float(v)
    except ValueError:
        raise RobotError(f"{file}: joint {joint!r}: {key}={v!r} is not a number") from None
    if not math.isfinite(x):
        raise RobotError(f"{file}: joint {joint!r}: {key}={v!r} is not finite")
    return x


def _clean_mjcf(file, root, freeze, tip, tip_offset, gravity) -> Description:
    """MJCF: joints are read from MuJoCo's compiled model (see :func:`_mjcf_spec`)."""
    if root.tag != "mujoco":
        raise RobotError(f"{file}: root element <{root.tag}>; an MJCF file has <mujoco>")
    mj = _mujoco()
    try:
        spec = mj.MjSpec.from_file(file)
        spec.compile()
    except Exception as exc:  # noqa: BLE001 - MuJoCo raises ValueError or its own errors
        raise RobotError(f"{file}: MuJoCo cannot read it ({str(exc).splitlines()[0]})") from None
    jn = [j.name for j in spec.joints]
    for name in freeze:
        if name not in jn:
            raise RobotError(f"{file}: robot.freeze: joint {name!r} is not in the model "
                             f"(its joints: {', '.join(jn)})")  # fmt: skip
    names, lower, upper, damping, friction = [], [], [], [], []
    for j in spec.joints:
        if j.name in freeze:
            continue
        if j.type not in (mj.mjtJoint.mjJNT_HINGE, mj.mjtJoint.mjJNT_SLIDE):
            raise RobotError(
                f"{file}: joint {j.name!r} has type {j.type.name}; supported: hinge, slide "
                "(freeze it with robot.freeze)"
            )
        if not j.name:
            raise RobotError(f"{file}: a joint has no name; name every joint")
        limited = j.limited == mj.mjtLimited.mjLIMITED_TRUE or (
            j.limited == mj.mjtLimited.mjLIMITED_AUTO and j.range[0] < j.range[1]
        )
        lower.append(float(j.range[0]) if limited else -math.inf)
        upper.append(float(j.range[1]) if limited else math.inf)
        damping.append(float(j.damping[0]) if np.ndim(j.damping) else float(j.damping))
        friction.append(float(j.frictionloss))
        names.append(j.name)
    if not names:
        raise RobotError(f"{file}: no moving joint left (all frozen)")
    bodies = [b.name for b in spec.bodies]
    tip_body = tip or bodies[-1]
    if tip_body not in bodies:
        raise RobotError(f"{file}: robot.tip: body {tip_body!r} is not in the model")
    return Description(
        file=file, kind="mjcf", text=ET.tostring(root, encoding="unicode"),
        joints=tuple(names), lower=np.array(lower), upper=np.array(upper), tip=str(tip_body),
        tip_offset=tip_offset, gravity=gravity, damping=np.array(damping),
        friction=np.array(friction),
    )  # fmt: skip


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise RobotError(MISSING) from exc
    return mujoco


def _pinocchio() -> Any:
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise RobotError(MISSING) from exc
    return pinocchio


# ----------------------------------------------------------------------------- MuJoCo
@dataclass(frozen=True)
class PlantFields:
    """The true plant's mismatch, as MuJoCo model fields (docs/model.md 2.10)."""

    mass_scale: float = 1.0
    damping: tuple[float, ...] | None = None  # per joint, absolute; None: the description's
    frictionloss: tuple[float, ...] | None = None
    armature: tuple[float, ...] | None = None
    payload: float = 0.0
    actuator_tc: float | None = None  # first-order lag time constant [s] of every motor


def mujoco_spec(d: Description, h: float, fields: PlantFields) -> Any:
    """The MuJoCo spec of ``d`` with torque motors on its joints, RK4 at ``h``."""
    mj = _mujoco()
    try:
        if d.kind == "urdf":
            spec = mj.MjSpec.from_string(d.text)
        else:
            spec = mj.MjSpec.from_file(d.file)
    except Exception as exc:  # noqa: BLE001
        raise RobotError(f"{d.file}: MuJoCo cannot read it ({str(exc).splitlines()[0]})") from None
    frozen = [j for j in spec.joints if j.name not in d.joints]
    for j in frozen:  # MJCF: a frozen joint is removed (its body welded to the parent at 0)
        spec.delete(j)
    for a in list(spec.actuators):
        spec.delete(a)
    for s in list(spec.sensors):
        spec.delete(s)
    for g in spec.geoms:  # no contacts: pure dynamics (MJCF geoms also carry no mass here)
        g.contype = 0
        g.conaffinity = 0
    for name in d.joints:  # one torque motor per joint (or a first-order lag: filter)
        act = spec.add_actuator()
        act.name = f"u_{name}"
        act.target = name
        act.trntype = mj.mjtTrn.mjTRN_JOINT
        act.gear[0] = 1.0
        act.ctrllimited = mj.mjtLimited.mjLIMITED_FALSE
        if fields.actuator_tc is not None:
            act.dyntype = mj.mjtDyn.mjDYN_FILTER
            act.dynprm[0] = fields.actuator_tc
            act.actlimited = mj.mjtLimited.mjLIMITED_FALSE
        act.gaintype = mj.mjtGain.mjGAIN_FIXED
        act.gainprm[0] = 1.0
        act.biastype = mj.mjtBias.mjBIAS_NONE
    opt = spec.option
    opt.timestep = h
    opt.integrator = mj.mjtIntegrator.mjINT_RK4
    opt.gravity = [0.0, 0.0, -9.81] if d.gravity else [0.0, 0.0, 0.0]
    flags = mj.mjtDisableBit
    dis = flags.mjDSBL_CONTACT | flags.mjDSBL_LIMIT | flags.mjDSBL_EQUALITY
    dis |= flags.mjDSBL_AUTORESET
    if not d.gravity:
        dis |= flags.mjDSBL_GRAVITY
    opt.disableflags = int(dis)
    return spec


def mujoco_model(d: Description, h: float, fields: PlantFields) -> Any:
    """The compiled MuJoCo model of the true plant, the mismatch written into its fields."""
    spec = mujoco_spec(d, h, fields)
    try:
        m = spec.compile()
    except Exception as exc:  # noqa: BLE001
        raise RobotError(
            f"{d.file}: MuJoCo cannot compile it ({str(exc).splitlines()[0]})"
        ) from None
    names = tuple(m.joint(i).name for i in range(m.njnt))
    if names != d.joints or m.nv != d.n or m.nq != d.n:
        raise RobotError(f"{d.file}: MuJoCo's joints {names} are not the description's {d.joints}")
    write_fields(m, d, fields)
    return m


def write_fields(m: Any, d: Description, f: PlantFields) -> None:
    """``f`` into ``m``: masses and inertias scaled, damping, dry friction, armature and the
    payload (a point mass at ``d.tip_offset`` of the tip body), then ``mj_setConst``."""
    mj = _mujoco()
    if f.mass_scale != 1.0:
        m.body_mass[:] *= f.mass_scale
        m.body_inertia[:] *= f.mass_scale
    m.dof_damping[:] = d.damping if f.damping is None else f.damping
    m.dof_frictionloss[:] = d.friction if f.frictionloss is None else f.frictionloss
    m.dof_armature[:] = 0.0 if f.armature is None else f.armature
    if f.payload > 0.0:
        add_point_mass(m, m.body(d.tip).id, f.payload, np.asarray(d.tip_offset, dtype=float))
    dry = bool(np.any(m.dof_frictionloss > 0.0))
    if dry:  # MuJoCo's dry friction is a constraint: stiff and nearly hard (docs/mujoco.md)
        m.dof_solref[:, 0] = 2.0 * m.opt.timestep
        m.dof_solref[:, 1] = 1.0
        m.dof_solimp[:, 0:2] = 0.999
        m.dof_solimp[:, 2] = 0.001
        m.opt.disableflags &= ~int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)
    else:
        m.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)
    mj.mj_setConst(m, mj.MjData(m))


def add_point_mass(m: Any, body: int, mass: float, pos: np.ndarray) -> None:
    """Add a point mass ``mass`` at ``pos`` (body frame) to body ``body`` of ``m``: the new
    mass, COM and central inertia (principal axes into ``body_iquat``)."""
    mj = _mujoco()
    m0 = float(m.body_mass[body])
    c0 = np.array(m.body_ipos[body], dtype=float)
    rot = np.zeros(9)
    mj.mju_quat2Mat(rot, np.array(m.body_iquat[body], dtype=float))
    r = rot.reshape(3, 3)
    i0 = r @ np.diag(m.body_inertia[body]) @ r.T  # central inertia, body frame
    mt = m0 + mass
    c = (m0 * c0 + mass * pos) / mt

    def shift(mm: float, d: np.ndarray) -> np.ndarray:  # parallel axis: mm (|d|^2 I - d d^T)
        return mm * (float(d @ d) * np.eye(3) - np.outer(d, d))

    i_new = i0 + shift(m0, c0 - c) + shift(mass, pos - c)
    w, v = np.linalg.eigh(0.5 * (i_new + i_new.T))
    if np.linalg.det(v) < 0:
        v[:, 0] = -v[:, 0]
    q = np.zeros(4)
    mj.mju_mat2Quat(q, v.reshape(-1))
    m.body_mass[body] = mt
    m.body_ipos[body] = c
    m.body_inertia[body] = w
    m.body_iquat[body] = q


class RobotPlant:
    """The true plant of a described arm in MuJoCo: the SR-800 plant's interface.

    ``models``: the model before the payload change and after it (same sizes: one
    ``MjData`` steps either). ``step(u, n, after)`` holds ``ctrl = u`` over ``n`` RK4 steps.
    """

    def __init__(self, d: Description, h: float, before: PlantFields, after: PlantFields):
        mj = _mujoco()
        self._mj = mj
        self.desc = d
        self.before = mujoco_model(d, h, before)
        self.after = self.before if after == before else mujoco_model(d, h, after)
        self.data = mj.MjData(self.before)
        self._tip = self.before.body(d.tip).id
        self._off = np.asarray(d.tip_offset, dtype=float)

    def reset(self, q, dq) -> None:
        mj, d = self._mj, self.data
        mj.mj_resetData(self.before, d)
        d.qpos[:] = q
        d.qvel[:] = dq
        mj.mj_forward(self.before, d)

    @property
    def bad_values(self) -> np.ndarray:
        """MuJoCo's counts of a non-finite or huge qpos, qvel, qacc or ctrl (a view into the
        data, as :attr:`MujocoArm.bad_values`): any count above 0 is a runaway."""
        w = self._mj.mjtWarning
        return self.data.warning.number[int(w.mjWARN_BADQPOS) : int(w.mjWARN_BADCTRL) + 1]

    def step(self, u, n: int, after: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``n`` RK4 steps with ``ctrl = u`` held; the model after the change if ``after``."""
        u = np.asarray(u, dtype=float)
        if not np.all(np.isfinite(u)):
            raise ValueError(f"control u = {u} is not finite")
        self.data.ctrl[:] = u
        self._mj.mj_step(self.after if after else self.before, self.data, n)
        return self.data.qpos.copy(), self.data.qvel.copy()

    def tip(self, q: np.ndarray) -> np.ndarray:
        """The tip point ``x, y, z`` [m] (world frame) at each row of ``q`` (N, n)."""
        mj, m = self._mj, self.before
        s = mj.MjData(m)
        out = np.zeros((len(q), 3))
        for i, qi in enumerate(np.atleast_2d(q)):
            s.qpos[:] = qi
            mj.mj_kinematics(m, s)
            out[i] = s.xpos[self._tip] + s.xmat[self._tip].reshape(3, 3) @ self._off
        return out

    def mass_matrix(self, q, after: bool = False) -> np.ndarray:
        """MuJoCo's ``M(q)`` (armature included), by ``mj_mulM`` columns."""
        mj = self._mj
        m = self.after if after else self.before
        s = mj.MjData(m)
        s.qpos[:] = q
        mj.mj_forward(m, s)
        out = np.zeros((m.nv, m.nv))
        for i, e in enumerate(np.eye(m.nv)):
            mj.mj_mulM(m, s, out[i], e)
        return out

    def bias(self, q, dq, after: bool = False) -> np.ndarray:
        """``qfrc_bias - qfrc_passive``: Coriolis, centrifugal, gravity and damping."""
        mj = self._mj
        m = self.after if after else self.before
        s = mj.MjData(m)
        s.qpos[:] = q
        s.qvel[:] = dq
        mj.mj_forward(m, s)
        return s.qfrc_bias - s.qfrc_passive


# ----------------------------------------------------------------------------- Pinocchio
class PinocchioNominal:
    """The controller's nominal model of a described arm: Pinocchio on the same cleaned
    description. ``M(q)`` by CRBA; ``N(q, dq) = RNEA(q, dq, 0) + D dq + f sign(dq)`` with
    the description's damping ``D`` and friction ``f`` (eq. 2's ``C dq + f``, gravity
    included). The SMC reads ``n``, :meth:`mass_matrix` and :meth:`bias`."""

    def __init__(self, d: Description):
        pin = _pinocchio()
        self._pin = pin
        self.desc = d
        try:
            if d.kind == "urdf":
                model = pin.buildModelFromXML(d.text)
            else:
                model = pin.buildModelFromMJCF(d.file)
        except Exception as exc:  # noqa: BLE001 - Pinocchio raises RuntimeError / ValueError
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RobotError(f"{d.file}: Pinocchio cannot read it ({msg})") from None
        if d.kind == "mjcf":
            keep = set(d.joints)
            lock = [i for i in range(1, model.njoints) if model.names[i] not in keep]
            if lock:
                model = pin.buildReducedModel(model, lock, pin.neutral(model))
        names = tuple(model.names[1:])
        if names != d.joints or model.nq != d.n or model.nv != d.n:
            raise RobotError(f"{d.file}: Pinocchio's joints {names} are not {d.joints}")
        model.gravity.linear = np.array([0.0, 0.0, -9.81 if d.gravity else 0.0])
        for i in range(1, model.njoints):
            if not model.inertias[i].mass > 0.0:
                raise RobotError(
                    f"{d.file}: the body moved by joint {model.names[i]!r} has no mass "
                    "(a model without inertias cannot be simulated)"
                )
        self.model = model
        self.data = model.createData()
        self.n = d.n
        self.damping = np.asarray(d.damping, dtype=float)
        self.friction = np.asarray(d.friction, dtype=float)
        self._zero = np.zeros(d.n)
        self._lower = np.tril_indices(d.n, -1)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        m = np.array(self._pin.crba(self.model, self.data, np.asarray(q, dtype=float)))
        m[self._lower] = m.T[self._lower]  # CRBA fills the upper triangle
        return m

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        tau = self._pin.rnea(self.model, self.data, q, dq, self._zero)
        return tau + self.damping * dq + self.friction * np.sign(dq)

    def rigid_bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``RNEA(q, dq, 0) + D dq`` (no dry friction): MuJoCo's ``qfrc_bias - qfrc_passive``."""
        tau = self._pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(dq, float),
                             self._zero)  # fmt: skip
        return tau + self.damping * np.asarray(dq, float)


#: Inverse kinematics: largest tip error [m] accepted, and Newton iterations per sample.
IK_TOL = 1e-10
IK_ITERATIONS = 100


def tip_ik(
    d: Description, nominal: PinocchioNominal, p: np.ndarray, posture: np.ndarray,
    t: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Joint angles (N, n) that put the tip point on ``p`` (N, 3) [m]: at each sample the
    point of the joint space nearest to ``posture`` (Euclidean) on the tip's constraint
    ``fk(q) = p``, by Newton steps ``dq = J+ e + (I - J+ J)(posture - q)`` warm-started from
    the previous sample (a smooth function of time while the arm stays off singularities).
    Raises :class:`RobotError` naming the first time the tip cannot get there."""
    pin = _pinocchio()
    model, data = nominal.model, nominal.data
    if not model.existFrame(d.tip):
        raise RobotError(f"{d.file}: robot.tip: {d.tip!r} is not a frame of the model")
    fid = model.getFrameId(d.tip)
    off = np.asarray(d.tip_offset, dtype=float)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    eye = np.eye(d.n)
    q = np.array(posture, dtype=float)
    out = np.zeros((len(p), d.n))
    for k, target in enumerate(p):
        for _ in range(IK_ITERATIONS):
            j6 = pin.computeFrameJacobian(model, data, q, fid, frame)  # also places the frame
            pose = data.oMf[fid]
            r = pose.rotation @ off
            e = target - (pose.translation + r)
            skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
            jp = j6[:3] - skew @ j6[3:]
            jjt = jp @ jp.T
            tr = float(np.trace(jjt))
            if abs(float(np.linalg.det(jjt))) > 1e-12 * tr**3:  # full row rank
                jpinv = jp.T @ np.linalg.inv(jjt)
            else:  # rank-deficient (a planar arm's z): the SVD's pseudo-inverse
                jpinv = np.linalg.pinv(jp, rcond=1e-9)
            step = jpinv @ e + (eye - jpinv @ jp) @ (posture - q)
            q = q + step
            if float(np.linalg.norm(e)) < IK_TOL and float(np.linalg.norm(step)) < 1e-9:
                break
        else:
            raise RobotError(
                f"{d.file}: trajectory: the tip {d.tip!r} cannot reach the path at "
                f"t = {t[k]:.4g} s (|error| {np.linalg.norm(e):.3g} m after {IK_ITERATIONS} "
                "Newton steps): out of reach or singular"
            )
        out[k] = q
    return out


def tip_position(d: Description, nominal: PinocchioNominal, q: np.ndarray) -> np.ndarray:
    """The tip point [m] at joint angles ``q`` (Pinocchio's forward kinematics)."""
    pin = _pinocchio()
    model, data = nominal.model, nominal.data
    fid = model.getFrameId(d.tip)
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    pin.updateFramePlacement(model, data, fid)
    pose = data.oMf[fid]
    return pose.translation + pose.rotation @ np.asarray(d.tip_offset, dtype=float)


def check_inertias(d: Description, nominal: PinocchioNominal) -> None:
    """``M(q)`` positive definite at the limits' midpoint (a model without inertias fails)."""
    both = np.isfinite(d.lower) & np.isfinite(d.upper)
    q = np.zeros(d.n)
    q[both] = 0.5 * (d.lower[both] + d.upper[both])
    m = nominal.mass_matrix(q)
    if not np.all(np.linalg.eigvalsh(m) > 0.0):
        raise RobotError(f"{d.file}: M(q) is not positive definite: a body has no inertia")
