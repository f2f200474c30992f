# @package _global_
# The rate estimator after NR with a recurrent gate (G3, docs/evaluation.md, "Where learning pays"): rate_gate's
# data, bank, epochs and schedule, its gate a GRU trained on each trajectory's whole sequence of gate steps.
defaults:
  - rate_gate
  - override /model: rate_gate_gru
preset: rate_gate_gru
data:
  batch_size: 10        # trajectories a batch: 10 sequences of 200 gate steps, as rate_gate's 2048 steps
