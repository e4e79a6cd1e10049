"""``make bench``: the same GRNN-SMC closed loop in five implementations, side by side.

The loop is ``configs/paper/exp1-controllers.yaml``'s ``grnn_smc`` trial: 50 s at
Ts = 1 ms (50 000 samples), one RK4 step per sample, sin(atan) saturation, a GRNN with
points (3, 3, 2, 2) = 36 Psi neurons and chi (3, 3) = 9 neurons (45 in all), payload
change at 25 s, tanh-smoothed Coulomb friction. Implementations:

* ``numba engine, sweep-shaped``: 16 such trials (b1 varied), each
  :func:`scararepro.core.engine.simulate` + ``records.sim_record``, over a pool of one process
  per core (what a sweep task does); wall time per trial-step.
* ``numba engine, kernel``: the compiled loop alone on prepared arrays (the like-for-like
  comparison with C).
* ``numba engine, simulate()``: :func:`scararepro.core.engine.simulate`, end to end (reference
  trajectory, GRNN grid, result object).
* ``C gcc -O2``: ``benchmarks/grnn_smc.c``, compiled here into ``benchmarks/build/``, fed
  the kernel's own input arrays; its IAE is checked against ``sim.simulate``. Its slot and
  variant codes are C enums generated from the Python registries (:func:`codes_header`).
* ``reference sim.simulate``: the readable per-step numpy loop, on T = 2 s, per step.
* ``python-control nlsys``: a discrete-time ``control.nlsys`` whose update function is
  one controller + RK4 sample, run by ``control.input_output_response`` on T = 1 s.

A second case, ``plant`` (:func:`plant_benchmark`), times the true plant alone over a 50 s
trial of ``configs/paper/exp2-saturations.yaml``'s ``sat`` trial (Coulomb off, which MuJoCo
cannot represent as a tanh): the 50 000 commands ``u`` recorded from that closed loop are
replayed, one sample = one RK4 step, on the MuJoCo plant (:class:`MujocoArm`, ``step`` per
sample as a loop would call it), on the reference ``sim.rk4_step`` and on the numba
engine's RK4 (``kernel._rk4_rigid`` in a compiled loop); the three alternate repeat by repeat and
report seconds per 50 s trial and the ratio to the fastest; their final states are checked
against each other. The same case then times the closed loop on that plant
(:func:`mujoco_loop_benchmark`): the 50 s GRNN-SMC ``sat`` trial with ``plant.engine:
mujoco`` (``coulomb_width: 0``: the Coulomb term as MuJoCo's frictionloss), end to end by
:func:`scararepro.core.engine.simulate` (the compiled loop stepping MuJoCo through
``mj_step``) and by :func:`scararepro.core.sim.simulate` (the reference loop, once), and the
same trial on the analytic plant by the compiled loop; seconds per 50 s trial, and the IAE
of the two MuJoCo loops against each other. ``python benchmarks/run.py --plant`` runs only
this case.

A third case, ``robot`` (:func:`robot_benchmark`, ``--robot`` alone), times the 7-joint Panda
of ``configs/examples/panda.yaml`` (GRNN-SMC, MuJoCo plant) per 1 kHz step through the
compiled n-joint loop (``core/njoint_kernel.py``, the whole 20 s trial end to end), the
reference loop and its controller step alone (numpy + Pinocchio), against MuJoCo's own
``mj_step`` on the same plant model as the baseline; the issue's target is the compiled loop
at most 10 us per step (about 2.2x ``mj_step``'s 4.6 us on an idle core).

Every time is the median of several repeats. Writes ``benchmarks/results.json``:
``{"machine": ..., "compile": ..., "checks": ..., "results": [{name, us_per_step,
trial_steps_per_s, ratio_to_fastest}, ...], "plant": {...}}``.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BUILD = HERE / "build"
CONFIG = ROOT / "configs/paper/exp1-controllers.yaml"
TRIAL = "grnn_smc"
POOL_TRIALS = 16  # trials in the sweep-shaped benchmark
T_REFERENCE = 2.0  # [s] simulated by the reference loop
T_CONTROL = 1.0  # [s] simulated by python-control
REPEATS_FAST = 9  # repeats of the 50 s kernel and C runs (medians)
PLANT_CONFIG = ROOT / "configs/paper/exp2-saturations.yaml"
PLANT_TRIAL = "sat"
PLANT_OVERRIDES = ["plant.friction.coulomb_scale=0"]
REPEATS_PLANT = 5  # repeats of each 50 s plant replay (medians)
LOOP_OVERRIDES = ["plant.engine=mujoco", "plant.friction.coulomb_width=0"]
REPEATS_LOOP = 5  # repeats of the compiled 50 s closed loops (medians); the reference runs once


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def with_timing(cfg, T: float):
    return cfg.model_copy(update={"timing": cfg.timing.model_copy(update={"T": T})})


def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    gcc = shutil.which("gcc")
    gcc_v = subprocess.run([gcc, "--version"], capture_output=True, text=True).stdout if gcc else ""
    return {
        "cpu": cpu or platform.processor(),
        "cores": os.cpu_count(),
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        "gcc": gcc_v.splitlines()[0] if gcc_v else None,
    }


def _pool_init() -> None:
    from scararepro.core import engine

    engine.warmup()


def _pool_task(cfg) -> dict:
    """One sweep task: simulate a trial with the compiled engine and compute its metrics."""
    from scararepro.core import loop
    from scararepro.results import records

    res, used = loop.run(cfg, engine="numba")
    return records.sim_record(cfg, res, used)


# ---------------------------------------------------------------------------- sweep path
SWEEP_SMALL, SWEEP_LARGE = 8, 24  # trials of the two sweeps whose difference is timed
REPEATS_SWEEP = 3


def _sweep_of(n: int, folder: Path):
    """A sweep of ``n`` GRNN-SMC paper trials (b1 = 40 + i), nothing stored but the table."""
    import yaml

    from scararepro.sweeps.spec import load_sweep

    spec = folder / f"bench-{n}.yaml"
    doc = {
        "base": str(CONFIG),
        "sweep": {"name": f"bench-{n}", "variants": [TRIAL],
                  "grid": {"controller.gains.b1": [40.0 + i for i in range(n)]}},
    }  # fmt: skip
    spec.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return load_sweep(spec)


def sweep_path_benchmark(kernel_s) -> dict:
    """The sweep machinery end to end against the compiled loop alone, as ratios.

    ``run_sweep`` (task building, the worker's re-validation, the loop, metrics and record,
    the table's rows and checkpoints) on ``SWEEP_SMALL`` and ``SWEEP_LARGE`` trials, fresh
    each time; the difference divided by the extra trials is the marginal cost of a trial
    (the fixed start-up of a pool or a sweep folder is left out: a study has thousands of
    trials). ``in-process`` runs the tasks in this process (``LocalExecutor(1)``): the
    per-trial overhead outside the loop. ``processes`` runs a pool of one process per core:
    its wall time per trial times the workers, which adds the transfer and the parent's work
    competing for the cores; on a machine shared with other jobs a worker gets less than a
    core, so ``processes_cpu`` also gives the pool's CPU seconds per trial (parent plus
    workers, ``getrusage``) against the kernel's (``process_time``), which load does not
    inflate. Kernel and sweeps alternate, repeat by repeat.
    """
    import resource

    def cpu() -> float:
        c = resource.getrusage(resource.RUSAGE_CHILDREN)
        return time.process_time() + c.ru_utime + c.ru_stime

    from scararepro.sweeps.executors import LocalExecutor
    from scararepro.sweeps.run import run_sweep

    workers = os.cpu_count() or 1
    out: dict = {"trials": [SWEEP_SMALL, SWEEP_LARGE], "workers": workers}
    per: dict[str, list[float]] = {"in_process": [], "processes": [], "kernel": [],
                                   "processes_cpu": [], "kernel_cpu": []}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweeps = {n: _sweep_of(n, folder) for n in (SWEEP_SMALL, SWEEP_LARGE)}
        for rep in range(REPEATS_SWEEP):
            for label, make, scale in (
                ("in_process", lambda: LocalExecutor(1), 1),
                ("processes", lambda: LocalExecutor(workers), workers),
            ):
                wall, used = {}, {}
                for n, sw in sweeps.items():
                    t0, c0 = time.perf_counter(), cpu()
                    run_sweep(sw, folder / f"{label}-{rep}", executor=make(), resume=False,
                              engine="numba")  # fmt: skip
                    wall[n], used[n] = time.perf_counter() - t0, cpu() - c0
                extra = (wall[SWEEP_LARGE] - wall[SWEEP_SMALL]) / (SWEEP_LARGE - SWEEP_SMALL)
                per[label].append(extra * scale)
                if label == "processes":
                    per["processes_cpu"].append(
                        (used[SWEEP_LARGE] - used[SWEEP_SMALL]) / (SWEEP_LARGE - SWEEP_SMALL)
                    )
            per["kernel"].append(kernel_s())
            c0 = time.process_time()
            kernel_s()
            per["kernel_cpu"].append((time.process_time() - c0) / 3)  # kernel_s: 3 repeats
    k = statistics.median(per["kernel"])
    for label in ("in_process", "processes"):
        m = statistics.median(per[label])
        out[label] = {"ms_per_trial": round(m * 1e3, 2), "ratio_to_kernel": round(m / k, 3)}
    out["kernel_ms_per_trial"] = round(k * 1e3, 2)
    kc, pc = statistics.median(per["kernel_cpu"]), statistics.median(per["processes_cpu"])
    out["processes_cpu"] = {
        "ms_per_trial": round(pc * 1e3, 2),
        "ratio_to_kernel": round(pc / kc, 3),
        "kernel_cpu_ms": round(kc * 1e3, 2),
    }
    return out


# ---------------------------------------------------------------------------- compile
COMPILE_SNIPPET = """
import time, json
t0 = time.perf_counter()
from scararepro.core import engine
from scararepro.config import TrialConfig
t1 = time.perf_counter()
engine.warmup()
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "single_s": t2 - t1}))
"""


def compile_costs() -> dict:
    """Cold compile (empty numba cache) and warm start (cache filled) in fresh processes."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = {}
        for label in ("cold", "warm"):
            p = subprocess.run(
                [sys.executable, "-c", COMPILE_SNIPPET], env=env, capture_output=True, text=True
            )
            if p.returncode != 0:
                raise RuntimeError(p.stderr)
            out[label] = {k: round(v, 3) for k, v in json.loads(p.stdout).items()}
    return out


# ---------------------------------------------------------------------------- C
#: The C loop's input, laid out from the kernel's named groups (kernel_groups.Trial):
#: ``(slot, size, value)``; :func:`codes_header` turns the slots into the C enums F_*, I_*.
C_FLOATS = (
    ("TS", 1, lambda tr: tr.timing.ts), ("H", 1, lambda tr: tr.timing.h),
    ("ALPHA", 2, lambda tr: tr.law.alpha), ("XI", 2, lambda tr: tr.law.xi),
    ("B1", 1, lambda tr: tr.law.b1), ("B2", 1, lambda tr: tr.law.b2),
    ("G3", 1, lambda tr: tr.adapt.g3), ("G4", 1, lambda tr: tr.adapt.g4),
    ("TCHANGE", 1, lambda tr: tr.plant.t_change), ("DQMAX", 1, lambda tr: tr.limits.dq_max),
    ("Q0", 2, lambda tr: tr.ref.q0), ("DQ0", 2, lambda tr: tr.ref.dq0),
    ("INOFF", 4, lambda tr: tr.obs.in_off), ("INSCALE", 4, lambda tr: tr.obs.in_scale),
    ("CHIOFF", 2, lambda tr: tr.obs.chi_off), ("CHISCALE", 2, lambda tr: tr.obs.chi_scale),
    ("SPREAD", 1, lambda tr: tr.obs.spread), ("DETMIN", 1, lambda tr: tr.law.det_min),
)  # fmt: skip
C_INTS = (
    ("K", lambda pr: pr.trial.timing.k), ("SUB", lambda pr: pr.trial.timing.sub),
    ("OBS", lambda pr: pr.trial.obs.kind), ("SAT", lambda pr: pr.variants.sat.code),
    ("ASAT", lambda pr: pr.variants.adapt_sat.code),
    ("LAW", lambda pr: pr.variants.law_form.engine_code),
    ("LOOP", lambda pr: pr.variants.loop.engine_code),
    ("DIAG", lambda pr: int(pr.trial.obs.diagonal)),
)  # fmt: skip


def c_slots() -> list[tuple[str, int]]:
    """The C enums of the input's slots: ``F_<NAME>`` offsets into fp, ``I_<NAME>`` into ip."""
    out, at = [], 0
    for name, size, _ in C_FLOATS:
        out.append((f"F_{name}", at))
        at += size
    return out + [(f"I_{name}", i) for i, (name, _) in enumerate(C_INTS)]


def write_c_input(path: Path, pr) -> None:
    """The C loop's input file: the kernel's own numbers (``engine.prepare``), by name."""
    tr = pr.trial
    fp = np.concatenate([np.broadcast_to(np.asarray(f(tr), float), (n,)) for _, n, f in C_FLOATS])
    ip = np.array([int(f(pr)) for _, f in C_INTS], dtype=np.int64)
    arm = np.vstack([tr.law.model, tr.plant.rows])  # the model, the plant before, after
    with open(path, "wb") as f:
        hdr = [len(fp), len(ip), tr.timing.k, len(tr.net.cen), len(tr.net.chi_cen)]
        f.write(np.asarray(hdr, dtype=np.int64).tobytes())
        f.write(np.ascontiguousarray(fp, dtype=np.float64).tobytes())
        f.write(ip.tobytes())
        for a in (arm, tr.ref.t, tr.ref.q, tr.ref.dq, tr.ref.ddq, tr.net.cen, tr.net.chi_cen):
            f.write(np.ascontiguousarray(a, dtype=np.float64).tobytes())


def codes_header() -> str:
    """C enums of the input's slots and of the registries' codes, from the Python side."""
    from scararepro.core import controllers, saturation

    def enum(pairs) -> str:
        return "enum { " + ", ".join(f"{k} = {int(v)}" for k, v in pairs) + " };"

    def ident(name: str) -> str:
        return "".join(ch if ch.isalnum() else "_" for ch in name).upper()

    lines = [
        "/* generated by benchmarks/run.py from scararepro's registries: do not edit */",
        enum(c_slots()),
        enum((f"SAT_{ident(n)}", e.code) for n, e in saturation.SATURATIONS.items()),
        enum(
            (f"OBS_{ident(n)}", e.engine_code)
            for n, e in controllers.CONTROLLERS.items()
            if e.engine_code is not None
        ),
        enum((f"LAW_{ident(n)}", e.engine_code) for n, e in controllers.LAW_FORMS.items()),
        enum((f"LOOP_{ident(n)}", e.engine_code) for n, e in controllers.LOOPS.items()),
    ]
    return "\n".join(lines) + "\n"


def build_c() -> Path:
    BUILD.mkdir(exist_ok=True)
    (BUILD / "codes.h").write_text(codes_header(), encoding="utf-8")
    exe = BUILD / "grnn_smc"
    cmd = ["gcc", "-O2", "-I", str(BUILD), "-o", str(exe), str(HERE / "grnn_smc.c"), "-lm"]
    subprocess.run(cmd, check=True)
    return exe


def run_c(exe: Path, inp: Path, repeats: int) -> tuple[float, float]:
    out = subprocess.run([str(exe), str(inp), str(repeats)], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr)
    _best, med, iae, _last = out.stdout.split()
    return float(med), float(iae)


# ---------------------------------------------------------------------------- python-control
def control_system(cfg):
    """The closed loop as a discrete-time ``control.nlsys``; the state carries the weights."""
    import control

    from scararepro.core.controllers import SMC
    from scararepro.core.model import bias, mass_matrix
    from scararepro.core.scenario import n_samples, plant_params
    from scararepro.core.sim import rk4_step
    from scararepro.core.trajectories import reference, reference_range

    ts = cfg.timing.Ts
    k_total = n_samples(cfg)
    t = np.arange(k_total + 1) * ts
    q_ref, dq_ref, ddq_ref = reference(cfg.trajectory, t)
    lo, hi = reference_range(cfg.trajectory, cfg.timing.T)
    smc = SMC(cfg.controller, cfg.saturation.kind, lo, hi)
    obs, g = smc.observer, cfg.controller.gains
    n_a, n_b = obs.w_mn.size, obs.w_m.size
    pay = cfg.plant.payload
    p_before = plant_params(cfg, pay.mass)
    p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    t_change = pay.change.time if pay.change is not None else np.inf

    def update(tk, x, u_in, params):
        k = int(round(tk / ts))
        q, dq = x[0:2], x[2:4]
        w_mn = x[4 : 4 + n_a].reshape(obs.w_mn.shape)
        w_m = x[4 + n_a : 4 + n_a + n_b].reshape(obs.w_m.shape)
        e, de = q - q_ref[k], dq - dq_ref[k]
        r = de + smc.alpha * e
        acc = ddq_ref[k] - g.b1 * smc.sat(g.b2 * r) - smc.xi * np.sign(r)
        m = mass_matrix(q, smc.model)
        v = bias(q, dq, smc.model) + m @ acc
        qbar = x[0:4]
        psi, chi = obs.psi(qbar), obs.chi(q)
        a, b = w_mn.T @ psi, np.einsum("k,kij->ij", chi, w_m)
        u = np.linalg.solve(np.eye(2) + m @ b, v - m @ a)
        s = smc.adapt_sat(g.b2 * r)
        w_mn = w_mn + ts * g.b3 * np.outer(psi, s)
        w_m = w_m + ts * g.b4 * np.einsum("k,i,j->kij", chi, s, u)
        q, dq = rk4_step(q, dq, u, p_before if tk < t_change else p_after, ts)
        return np.concatenate([q, dq, w_mn.ravel(), w_m.ravel()])

    n_x = 4 + n_a + n_b
    sys_ = control.nlsys(update, None, inputs=1, states=n_x, outputs=n_x, dt=ts, name="grnn_smc")
    x0 = np.zeros(n_x)
    x0[0:2] = q_ref[0] + np.asarray(cfg.trajectory.initial_error)
    x0[2:4] = dq_ref[0] + np.asarray(cfg.trajectory.initial_velocity_error)
    return sys_, t, x0, q_ref


def run_control(cfg) -> float:
    """IAE [deg s] of the python-control simulation (checks it is the same loop)."""
    import control

    from scararepro.core.metrics import iae

    sys_, t, x0, q_ref = control_system(cfg)
    resp = control.input_output_response(sys_, t, 0.0, x0)
    e = resp.states[0:2].T - q_ref
    return iae(t, np.degrees(e))


# ---------------------------------------------------------------------------- plant
def _numba_plant():
    from numba import njit

    from scararepro.core.kernel import _rk4_rigid

    @njit(cache=False)
    def replay(q, dq, u, arm, t, t_change, h):
        """The engine's RK4 of one sample per ``u`` row (kernel.advance_smooth's step)."""
        q0, q1, dq0, dq1 = q[0], q[1], dq[0], dq[1]
        for k in range(u.shape[0]):
            u0, u1 = u[k, 0], u[k, 1]
            p = arm[0] if t[k] < t_change else arm[1]
            q0, q1, dq0, dq1 = _rk4_rigid(q0, q1, dq0, dq1, u0, u1, u0, u1, u0, u1, p, h)
        return np.array([q0, q1, dq0, dq1])

    return replay


def plant_benchmark() -> dict | None:
    """Seconds per 50 s trial of plant stepping: MuJoCo, reference rk4_step, numba RK4."""
    try:
        import mujoco
    except ImportError:
        print("mujoco not installed (pip install '.[mujoco]'): plant case skipped")
        return None
    from scararepro.config import load_experiment
    from scararepro.core import engine, sim
    from scararepro.core.kernel import ARM_FIELDS
    from scararepro.core.mujoco_plant import MujocoArm
    from scararepro.core.scenario import plant_params

    exp = load_experiment(PLANT_CONFIG, PLANT_OVERRIDES)
    cfg = next(c for c in exp.trials if c.name == PLANT_TRIAL)
    ts, k_total = cfg.timing.Ts, round(cfg.timing.T / cfg.timing.Ts)
    assert cfg.timing.substeps == 1
    res = engine.simulate(cfg)
    u = np.ascontiguousarray(res.u[:k_total])
    t = res.t[:k_total]
    q0, dq0 = res.q[0].copy(), res.dq[0].copy()
    pay = cfg.plant.payload
    p_before = plant_params(cfg, pay.mass)
    p_after = plant_params(cfg, pay.change.mass) if pay.change is not None else p_before
    t_change = pay.change.time if pay.change is not None else np.inf
    links = cfg.plant.link_lengths

    def run_mujoco():
        arm = MujocoArm(p_before, links, ts)
        arm.reset(q0, dq0)
        step, changed = arm.step, False
        for k in range(k_total):
            if not changed and t[k] >= t_change:
                arm.set_params(p_after)
                changed = True
            q, dq = step(u[k], 1)
        return np.concatenate([q, dq])

    def run_reference():
        q, dq = q0, dq0
        for k in range(k_total):
            q, dq = sim.rk4_step(q, dq, u[k], p_before if t[k] < t_change else p_after, ts)
        return np.concatenate([q, dq])

    replay = _numba_plant()
    arm_rows = np.array([[float(getattr(p, f)) for f in ARM_FIELDS] for p in (p_before, p_after)])

    def run_numba():
        return replay(q0, dq0, u, arm_rows, t, t_change, ts)

    run_numba()  # compile
    names = {
        "mujoco": f"MuJoCo {mujoco.__version__} RK4 (MujocoArm.step per sample)",
        "reference": "reference sim.rk4_step (numpy per step)",
        "numba": "numba engine RK4 (kernel._rk4_rigid, compiled loop)",
    }
    fns = {"mujoco": run_mujoco, "reference": run_reference, "numba": run_numba}
    times: dict[str, list[float]] = {k: [] for k in fns}
    finals: dict[str, np.ndarray] = {}
    for _ in range(REPEATS_PLANT):  # alternate, so that load hits them alike
        for key, fn in fns.items():
            t0 = time.perf_counter()
            finals[key] = fn()
            times[key].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    fastest = min(med.values())
    ref = finals["reference"]
    out = {
        "loop": f"{PLANT_CONFIG.relative_to(ROOT)}:{PLANT_TRIAL} {' '.join(PLANT_OVERRIDES)}, "
        f"u replayed from the closed loop, T={cfg.timing.T:g} s, Ts={ts:g} s, 1 RK4 step/sample",
        "results": [
            {
                "name": names[k],
                "s_per_50s_trial": round(med[k] * 50.0 / cfg.timing.T, 4),
                "us_per_step": round(med[k] / k_total * 1e6, 3),
                "ratio_to_fastest": round(med[k] / fastest, 2),
            }
            for k in fns
        ],
        "final_state_rel_diff_to_reference": {
            k: float(np.max(np.abs(finals[k] - ref)) / np.max(np.abs(ref)))
            for k in ("mujoco", "numba")
        },
    }
    w = max(len(n) for n in names.values())
    print(f"\nplant stepping, {out['loop']}")
    print(f"{'plant':<{w}}  {'s / 50 s':>9}  {'us/step':>9}  {'x fastest':>9}")
    for r in out["results"]:
        print(
            f"{r['name']:<{w}}  {r['s_per_50s_trial']:>9.3f}  {r['us_per_step']:>9.3f}  "
            f"{r['ratio_to_fastest']:>9.2f}"
        )
    print(f"final states against the reference: {out['final_state_rel_diff_to_reference']}")
    out["closed_loop"] = mujoco_loop_benchmark()
    return out


def mujoco_loop_benchmark() -> dict:
    """Seconds per 50 s closed-loop trial on the MuJoCo plant: compiled, reference; and the
    compiled loop on the analytic plant (same trial, same Coulomb law)."""
    from scararepro.config import load_experiment
    from scararepro.core import engine, sim
    from scararepro.core.metrics import iae

    exp = load_experiment(PLANT_CONFIG, LOOP_OVERRIDES)
    cfg = next(c for c in exp.trials if c.name == PLANT_TRIAL)
    analytic = cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"engine": "analytic"})})
    assert engine.unsupported_reason(cfg) is None
    t0 = time.perf_counter()
    engine.simulate(with_timing(cfg, 0.01))  # load the kernel (and mujoco) once
    load = time.perf_counter() - t0
    runs = {"mujoco_numba": cfg, "analytic_numba": analytic}
    times: dict[str, list[float]] = {k: [] for k in runs}
    res = {}
    for _ in range(REPEATS_LOOP):  # alternate, so that load hits them alike
        for key, c in runs.items():
            t0 = time.perf_counter()
            res[key] = engine.simulate(c)
            times[key].append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    res["mujoco_reference"] = sim.simulate(cfg)
    times["mujoco_reference"] = [time.perf_counter() - t0]
    med = {k: statistics.median(v) for k, v in times.items()}
    scale = 50.0 / cfg.timing.T
    iaes = {k: iae(r.t, np.degrees(r.e)) for k, r in res.items()}
    names = {
        "mujoco_numba": "MuJoCo plant, compiled loop (engine.simulate, mj_step from numba)",
        "mujoco_reference": "MuJoCo plant, reference loop (sim.simulate, MujocoArm.step)",
        "analytic_numba": "analytic plant, compiled loop (engine.simulate)",
    }
    out = {
        "loop": f"{PLANT_CONFIG.relative_to(ROOT)}:{PLANT_TRIAL} {' '.join(LOOP_OVERRIDES)}, "
        f"GRNN-SMC, T={cfg.timing.T:g} s, Ts={cfg.timing.Ts:g} s, end to end",
        "kernel_load_s": round(load, 3),
        "results": [
            {
                "name": names[k],
                "s_per_50s_trial": round(med[k] * scale, 4),
                "us_per_sample": round(med[k] / (len(res[k].t) - 1) * 1e6, 3),
                "repeats": len(times[k]),
                "IAE_deg_s": iaes[k],
                "status": res[k].status,
            }
            for k in names
        ],
        "mujoco_IAE_rel_diff_compiled_vs_reference": abs(
            iaes["mujoco_numba"] - iaes["mujoco_reference"]
        )
        / iaes["mujoco_reference"],
        "mujoco_series_max_abs_diff_compiled_vs_reference": float(
            max(
                np.max(
                    np.abs(getattr(res["mujoco_numba"], f) - getattr(res["mujoco_reference"], f))
                )
                for f in ("q", "dq", "e", "u", "delta_hat", "w_norms")
            )
        ),
    }
    w = max(len(n) for n in names.values())
    print(f"\nclosed loop on the MuJoCo plant, {out['loop']}")
    print(f"{'loop':<{w}}  {'s / 50 s':>9}  {'us/sample':>9}  {'IAE deg s':>10}")
    for r in out["results"]:
        print(
            f"{r['name']:<{w}}  {r['s_per_50s_trial']:>9.3f}  {r['us_per_sample']:>9.3f}  "
            f"{r['IAE_deg_s']:>10.5f}"
        )
    print(
        "compiled vs reference on MuJoCo: IAE rel diff "
        f"{out['mujoco_IAE_rel_diff_compiled_vs_reference']:.3g}, series max abs diff "
        f"{out['mujoco_series_max_abs_diff_compiled_vs_reference']:.3g}"
    )
    return out


ROBOT_CONFIG = ROOT / "configs/examples/panda.yaml"
ROBOT_TRIAL = "grnn_smc"
T_ROBOT = 1.0  # [s] of the 7-joint reference loop
T_ROBOT_COMPILED = 20.0  # [s] of the compiled loop: the example's whole trial
REPEATS_ROBOT = 3


def robot_benchmark() -> dict | None:
    """The 7-joint Panda (``configs/examples/panda.yaml``'s ``grnn_smc``: GRNN with 50 + 25
    centres along the reference, MuJoCo plant, sin(atan), payload change) per 1 kHz step,
    against MuJoCo's own ``mj_step`` on the same plant model (the baseline: what stepping
    the plant alone costs), all alternating in one run: the compiled loop
    (:func:`scararepro.core.njoint_kernel.simulate`, the whole 20 s trial end to end:
    setup, kernel, tip kinematics), the reference loop (1 s) and its controller step alone.
    None without the ``robots`` extra."""
    try:
        import mujoco
        import pinocchio  # noqa: F401
    except ImportError:
        print("robot benchmark skipped: pip install 'scararepro[robots]'")
        return None
    from scararepro.config import load_experiment
    from scararepro.core import njoint_kernel, sim
    from scararepro.core.controllers import SMC
    from scararepro.core.robot import RobotPlant
    from scararepro.core.scenario import reference_arrays, robot_setup

    exp = load_experiment(ROBOT_CONFIG)
    full = next(c for c in exp.trials if c.name == ROBOT_TRIAL)
    cfg = with_timing(full, T_ROBOT)
    compiled = with_timing(full, T_ROBOT_COMPILED)
    setup = robot_setup(cfg)
    assert setup is not None
    k_total = int(round(T_ROBOT / cfg.timing.Ts))
    k_compiled = int(round(T_ROBOT_COMPILED / cfg.timing.Ts))
    plant = RobotPlant(setup.desc, cfg.timing.Ts, setup.before, setup.after)
    m, d = plant.before, plant.data

    def mj_alone():
        d.ctrl[:] = 0.1
        for _ in range(k_total):
            mujoco.mj_step(m, d)

    t, q_ref, dq_ref, ddq_ref, lo, hi = reference_arrays(cfg)
    ctrl = SMC(cfg.controller, cfg.saturation.kind, lo, hi, nominal=setup.nominal,
               reference=np.hstack([q_ref, dq_ref]))  # fmt: skip

    def controller_alone():
        for k in range(k_total):
            ctrl.step(q_ref[k], dq_ref[k], ddq_ref[k], 0.0 * q_ref[k], 0.0 * dq_ref[k], 1e-3)

    t0 = time.perf_counter()
    njoint_kernel.warmup(compiled)  # compile, or load numba's cache
    warm_s = time.perf_counter() - t0
    times: dict[str, list[float]] = {"loop": [], "compiled": [], "mj_step": [], "controller": []}
    status = compiled_status = "?"
    res = {}
    for _ in range(REPEATS_ROBOT):  # alternate, so that load hits them alike
        plant.reset(q_ref[0], dq_ref[0])
        t0 = time.perf_counter()
        mj_alone()
        times["mj_step"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res["compiled"] = njoint_kernel.simulate(compiled)
        times["compiled"].append((time.perf_counter() - t0) * k_total / k_compiled)
        t0 = time.perf_counter()
        controller_alone()
        times["controller"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res["loop"] = sim.simulate(cfg)
        times["loop"].append(time.perf_counter() - t0)
    status, compiled_status = res["loop"].status, res["compiled"].status
    us = {k: statistics.median(v) / k_total * 1e6 for k, v in times.items()}
    names = {
        "mj_step": "MuJoCo mj_step alone (the baseline)",
        "compiled": "7-joint GRNN-SMC closed loop, compiled njoint_kernel.simulate, end to end",
        "controller": "GRNN-SMC controller step alone (numpy + Pinocchio)",
        "loop": "7-joint GRNN-SMC closed loop, reference sim.simulate, end to end",
    }
    # the two loops on the same trial (T sets the GRNN's centres along the reference)
    a, b = njoint_kernel.simulate(cfg), res["loop"]
    gap = max(
        float(np.abs(getattr(a, f) - getattr(b, f)).max())
        / max(float(np.abs(getattr(b, f)).max()), 1.0)
        for f in ("q", "dq", "e", "u", "delta_hat", "w_norms")
    )
    out = {
        "loop": f"{ROBOT_CONFIG.relative_to(ROOT)}:{ROBOT_TRIAL}, Ts=1 ms, {setup.desc.n} joints; "
        f"compiled T={T_ROBOT_COMPILED:g} s (status {compiled_status}), reference "
        f"T={T_ROBOT:g} s (status {status})",
        "compiled_warmup_s": round(warm_s, 2),
        "compiled_vs_reference_max_rel_diff": gap,
        "results": [
            {
                "name": names[k],
                "us_per_step": round(us[k], 2),
                "ratio_to_mj_step": round(us[k] / us["mj_step"], 2),
            }
            for k in names
        ],  # fmt: skip
    }
    print(f"\nany arm: {out['loop']}")
    w = max(len(n) for n in names.values())
    print(f"{'what':<{w}}  {'us/step':>9}  {'x mj_step':>9}")
    for r in out["results"]:
        print(f"{r['name']:<{w}}  {r['us_per_step']:>9.2f}  {r['ratio_to_mj_step']:>9.2f}")
    print(f"compiled vs reference on the {T_ROBOT:g} s trial: max relative difference "
          f"{gap:.2g}; warm-up {warm_s:.2f} s")  # fmt: skip
    return out


# ---------------------------------------------------------------------------- main
def main() -> int:
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    from scararepro.config import load_experiment
    from scararepro.core import engine
    from scararepro.core.metrics import iae
    from scararepro.core.sim import simulate as ref_simulate

    t_start = time.perf_counter()
    cfg = next(c for c in load_experiment(CONFIG).trials if c.name == TRIAL)
    k_total = round(cfg.timing.T / cfg.timing.Ts)
    grnn = cfg.controller.grnn
    print(
        f"loop: {CONFIG.name}:{TRIAL}, T = {cfg.timing.T:g} s, Ts = {cfg.timing.Ts:g} s, "
        f"{grnn.points} + {grnn.chi_points} GRNN neurons"
    )

    print("compile cost (fresh processes, empty numba cache then filled) ...", flush=True)
    comp = compile_costs()
    print(f"  cold: {comp['cold']}\n  warm: {comp['warm']}")

    engine.warmup()
    rows: list[tuple[str, float]] = []  # (name, seconds per trial-step)
    checks: dict[str, float] = {}

    # engine, sweep-shaped: one trial per task over a process pool
    cfgs = [
        cfg.model_copy(
            update={
                "name": f"b1={40 + i}",
                "controller": cfg.controller.model_copy(
                    update={"gains": cfg.controller.gains.model_copy(update={"b1": 40.0 + i})}
                ),
            }
        )
        for i in range(POOL_TRIALS)
    ]
    workers = os.cpu_count() or 1
    with ProcessPoolExecutor(workers, initializer=_pool_init) as pool:
        list(pool.map(_pool_task, cfgs[:workers]))  # warm every worker
        tp = median_time(lambda: list(pool.map(_pool_task, cfgs)), 3)
    rows.append(
        (
            f"numba engine, sweep-shaped ({POOL_TRIALS} x simulate() + metrics, "
            f"{workers} processes)",
            tp / (POOL_TRIALS * k_total),
        )
    )

    # engine, kernel alone and simulate() end to end
    pr = engine.prepare(cfg)
    ser = np.empty((len(pr.t), engine.NCOL))

    args = pr.args(ser)

    def kernel():
        engine.run_trial(*args)

    have_c = shutil.which("gcc") is not None
    if have_c:
        exe = build_c()
        inp = BUILD / "input_50s.bin"
        write_c_input(inp, pr)
    # kernel, simulate() and C alternate, repeat by repeat, so that load hits them alike
    t_kernel, t_sim, t_c = [], [], []
    for _ in range(REPEATS_FAST):
        t_kernel.append(median_time(kernel, 1))
        t_sim.append(median_time(lambda: engine.simulate(cfg), 1))
        if have_c:
            tc1, iae_c = run_c(exe, inp, 1)
            t_c.append(tc1)
    tk = statistics.median(t_kernel)
    rows.append(("numba engine, single (kernel)", tk / k_total))
    ts_ = statistics.median(t_sim)
    t_prep = median_time(lambda: engine.prepare(cfg), 20)
    from scararepro.core import scenario

    def prepare_cold():
        scenario._CACHE.clear()
        engine.prepare(cfg)

    t_prep_cold = median_time(prepare_cold, 5)
    rows.append(("numba engine, single (simulate(), end to end)", ts_ / k_total))
    res50 = engine.simulate(cfg)
    checks["engine_IAE_50s_deg_s"] = iae(res50.t, np.degrees(res50.e))

    # C
    if have_c:
        rows.append(("C gcc -O2 (same loop, same inputs)", statistics.median(t_c) / k_total))
        checks["C_IAE_50s_deg_s"] = iae_c
        # the same loop: C on a short trial against the reference implementation itself
        short = with_timing(cfg, T_REFERENCE)
        write_c_input(BUILD / "input_short.bin", engine.prepare(short))
        _, iae_c_short = run_c(exe, BUILD / "input_short.bin", 1)
        ref_short = ref_simulate(short)
        iae_ref_short = iae(ref_short.t, np.degrees(ref_short.e))
        checks["C_vs_reference_IAE_rel_diff"] = abs(iae_c_short - iae_ref_short) / iae_ref_short
        if checks["C_vs_reference_IAE_rel_diff"] > 1e-9:
            print(f"WARNING: the C loop's IAE differs from sim.simulate's: {checks}")
    else:
        print("gcc not found: C reference skipped")

    # reference python loop
    short = with_timing(cfg, T_REFERENCE)
    tr = median_time(lambda: ref_simulate(short), 3)
    rows.append(
        ("reference sim.simulate (numpy per step)", tr / round(T_REFERENCE / cfg.timing.Ts))
    )

    # python-control
    try:
        import control  # noqa: F401
    except ImportError:
        print("python-control not installed (pip install '.[bench]'): skipped")
    else:
        ctl_cfg = with_timing(cfg, T_CONTROL)
        tpc = median_time(lambda: run_control(ctl_cfg), 3)
        rows.append(("python-control nlsys + input_output_response", tpc / round(T_CONTROL / 1e-3)))
        ref_c = ref_simulate(ctl_cfg)
        iae_ref_c = iae(ref_c.t, np.degrees(ref_c.e))
        checks["python_control_vs_reference_IAE_rel_diff"] = (
            abs(run_control(ctl_cfg) - iae_ref_c) / iae_ref_c
        )

    fastest = min(s for _, s in rows)
    results = [
        {
            "name": name,
            "us_per_step": round(s * 1e6, 4),
            "trial_steps_per_s": round(1.0 / s),
            "ratio_to_fastest": round(s / fastest, 2),
        }
        for name, s in rows
    ]
    c_row = next((s for n, s in rows if n.startswith("C ")), None)
    if c_row is not None:
        checks["engine_kernel_over_C"] = round(tk / k_total / c_row, 3)
        checks["engine_simulate_end_to_end_over_C"] = round(ts_ / k_total / c_row, 3)
    checks["prepare_ms_cold_reference"] = round(t_prep_cold * 1e3, 3)
    checks["prepare_ms_warm"] = round(t_prep * 1e3, 3)
    print("sweep path (run_sweep end to end against the kernel alone) ...", flush=True)
    sweep_path = sweep_path_benchmark(lambda: median_time(kernel, 3))
    inp, prc = sweep_path["in_process"], sweep_path["processes"]
    print(
        f"  per trial: kernel {sweep_path['kernel_ms_per_trial']} ms; sweep in-process "
        f"{inp['ms_per_trial']} ms (x{inp['ratio_to_kernel']}), {sweep_path['workers']} "
        f"processes {prc['ms_per_trial']} ms per worker (x{prc['ratio_to_kernel']})"
    )
    checks["sweep_in_process_over_kernel"] = sweep_path["in_process"]["ratio_to_kernel"]
    checks["sweep_processes_over_kernel"] = sweep_path["processes"]["ratio_to_kernel"]
    checks["sweep_processes_cpu_over_kernel_cpu"] = sweep_path["processes_cpu"]["ratio_to_kernel"]
    print(
        f"  CPU per trial: kernel {sweep_path['processes_cpu']['kernel_cpu_ms']} ms, pool "
        f"{sweep_path['processes_cpu']['ms_per_trial']} ms "
        f"(x{sweep_path['processes_cpu']['ratio_to_kernel']})"
    )
    plant = plant_benchmark()
    robot = robot_benchmark()
    doc = {
        "loop": f"{CONFIG.relative_to(ROOT)}:{TRIAL}, T=50 s, Ts=1 ms, 1 RK4 step/sample, "
        "GRNN (3,3,2,2)=36 + chi (3,3)=9 neurons, sin(atan)",
        "machine": machine(),
        "compile": comp,
        "checks": checks,
        "results": results,
        "sweep_path": sweep_path,
        "plant": plant,
        "robot": robot,
    }
    (HERE / "results.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")

    w = max(len(r["name"]) for r in results)
    print(f"\n{'implementation':<{w}}  {'us/step':>9}  {'trial-steps/s':>13}  {'x fastest':>9}")
    for r in results:
        print(
            f"{r['name']:<{w}}  {r['us_per_step']:>9.3f}  {r['trial_steps_per_s']:>13,}  "
            f"{r['ratio_to_fastest']:>9.2f}"
        )
    print(f"\nchecks: {json.dumps(checks)}")
    print(f"wrote {HERE / 'results.json'} in {time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--plant"]:
        sys.exit(0 if plant_benchmark() is not None else 1)
    if sys.argv[1:] == ["--robot"]:
        sys.exit(0 if robot_benchmark() is not None else 1)
    sys.exit(main())
