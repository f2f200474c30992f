# The rate estimator after NR whose gate's memory is learned (docs/evaluation.md, "Where learning pays"): the
# bank of rate_gate, a fixed memory only one gate step long, and per DOF a GRU over it in the MLP's place. It
# builds on rate_gate.yaml, so its bank, units (here the GRU's, one layer: the compiled step's) and correction
# are rate_gate's: G3 compares the memories alone.
defaults:
  - rate_gate
  - rate_gate_gru_schema
  - _self_
name: rate_gate_gru
memory: step  # the statistics' time constants: one gate step (step), or rate_gate's (fixed)
