# The rate estimator after NR whose gate's memory is learned (docs/evaluation.md, "Where learning pays"): the
# bank of rate_gate, a fixed memory only one gate step long, and per DOF a GRU over it in the MLP's place.
defaults:
  - rate_gate_gru_schema
  - _self_
name: rate_gate_gru
bank_windows: [11, 25, 51, 101, 251, 501]  # samples: 0.2 … 10 s at 0.02 s, one member a family each
hidden_size: 32    # the GRU's units (one layer, the compiled step's), as the memory gate's layers
correction_window: 50   # the correction on top, as rate_gate's: G3 compares the memories alone
correction_hidden: 32
correction_steps: 30000
