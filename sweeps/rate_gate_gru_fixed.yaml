# G3 (docs/evaluation.md, "Where learning pays"), the second way: the recurrent gate over the fixed memory the MLP
# gate reads (model.memory=fixed), so what it remembers is learned on top of the designed memory, not in its place.
# The rest as sweeps/rate_gate_gru.yaml: the same data, bank, epochs, optimiser steps and schedule, at 10 µm.
study: rate_gate_gru_fixed
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  sensor.resolution_um: [10.0]
seeds: [0]
overrides: [experiment=rate_gate_gru, model.memory=fixed]
