# G3 (docs/evaluation.md, "Where learning pays"): is learned memory worth it? The rate estimator after NR with a
# recurrent gate (a GRU over a memory one gate step long) against the rate_gate study's fixed-memory gate: the
# same data, bank, epochs, optimiser steps and schedule, at 10 µm. `stewart-report rate-gate` sets them side by side.
study: rate_gate_gru
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  sensor.resolution_um: [10.0]
seeds: [0]
overrides: [experiment=rate_gate_gru]
