# G3 (docs/evaluation.md, "Where learning pays") at two more seeds: both recurrent gates, the GRU over one gate
# step's memory (model.memory=step, sweeps/rate_gate_gru.yaml) and over the MLP gate's (fixed,
# sweeps/rate_gate_gru_fixed.yaml), at seeds 1 and 2, each set by `stewart-report rate-gate` against
# sweeps/rate_gate_seeds.yaml's fixed-memory gate of the same seed at 10 µm: whether G3's answer is the seed's.
study: rate_gate_gru_seeds
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  model.memory: [step, fixed]
  sensor.resolution_um: [10.0]
seeds: [1, 2]
overrides: [experiment=rate_gate_gru]
