# Study: "this phenomenon [chattering] can be reduced using a low pass filter previous to the
# electromechanical actuator" (Sec. 4.2; claim low-pass-filter, scararepro/data/claims.yaml).
# GRNN-SMC of Experiment 1 with a first-order low-pass between the command and the arm
# (plant.actuator.bandwidth, docs/model.md 2.3b) at three cut-offs, and without one. Series
# stored: the chattering index is computed on the torque that reaches the arm.
# Tracking lost: diverged, or IAE above 10 x the unfiltered run's.
# 4 trials of T = 50 s. Expected runtime: a few seconds.
base: ../paper/exp1-controllers.yaml
description: >-
  GRNN-SMC with a low-pass filter (100, 50, 20 Hz) before the actuator, and without: chattering
  of the torque that reaches the arm, and the tracking it costs.
sweep:
  name: study-low-pass
  variants: [grnn_smc]
  zip:
    plant.actuator.bandwidth: [null, 100, 50, 20]   # [Hz]
  replicates: 1
  store_series: true
  exclusion:
    reference: {plant.actuator.bandwidth: null}   # the unfiltered run
    factor: 10
