# Study (PENDING: needs a loop option in scararepro/sim.py, which this study does not own):
# communication faults, i.e. measurements or commands dropped / stale for k samples at a
# given rate. Not run by `make studies` (it globs configs/studies/*.yaml only); it fails to
# validate until `plant.faults` exists.
#
# What sim.py (and config.py) need, precisely:
#   config.PlantConfig gains `faults: Faults | None = None` with
#     class Faults(_Model):
#         rate: float in [0, 1]        # probability per sample that a fault starts
#         hold_samples: int >= 1       # k: the stale value is held for k samples
#         target: "measurement" | "command"
#         seed: int = 0                # own stream: faults do not shift the noise draws
#   sim.simulate, per sample k, with fault_rng = np.random.default_rng(faults.seed) and a
#   counter `held` (samples left in the current fault):
#     if held == 0 and fault_rng.random() < rate: held = hold_samples
#     target measurement: while held > 0, the controller gets the last good (qm, dqm)
#       (e and de are computed from the stale values against the current reference);
#     target command: while held > 0, the plant gets the last applied u (the controller
#       still computes and adapts on its own u; the stored u column is the applied one);
#     held -= 1 after the sample. The draw happens every sample (fault or not), so the
#     fault pattern depends only on (seed, rate, hold_samples, K).
#   scararepro.engine must reject (EngineUnsupported) any non-null plant.faults until
#   its kernel implements the same recursion.
# 3 controllers x 3 rates x 2 targets x 10 replicates = 180 trials of T = 50 s (~1 min
# with the engine, once supported).
base: ../../paper/exp1-controllers.yaml
description: Dropped / stale measurements and commands at several rates.
defaults:
  plant:
    noise: {q_std: 1.0e-4, dq_std: 1.0e-3}
    faults: {rate: 0.0, hold_samples: 5, target: measurement, seed: 0}
sweep:
  name: study-communication-faults
  grid:
    plant.faults.rate: [0.001, 0.01, 0.05]
    plant.faults.target: [measurement, command]
  replicates: 10
  base_seed: 0
  seed_keys: [timing.seed, plant.faults.seed, controller.mlp.seed]
