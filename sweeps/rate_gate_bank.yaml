# The rate estimator after NR over its four design axes at once (docs/evaluation.md, "Where learning pays"): the
# bank (the least it was designed with, 51 to 501 samples; the shipped, 11 to 501; and the shipped without its 10-s member), the
# memory (experiment=rate_gate, fixed EW statistics; experiment=rate_gate_gru, a GRU), the data (about 100 and 600
# trajectories a family in training) and the encoder's resolution. 36 runs of about 12 min each on 2 cores: a
# night's study, not a step of make reports; sweeps/rate_gate.yaml, rate_gate_gru.yaml and rate_gate_curve.yaml
# are its slices that the report reads.
study: rate_gate_bank
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  model.bank_windows: ["[51,101,251,501]", "[11,25,51,101,251,501]", "[11,25,51,101,251]"]
  experiment: [rate_gate, rate_gate_gru]
  data.n_trajectories: [833, 5000]
  sensor.resolution_um: [10.0, 1.0, 100.0]
seeds: [0]
overrides: []
