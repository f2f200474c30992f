# The rate estimator after NR whose gate's memory is learned (docs/evaluation.md, "Where learning pays"): the
# bank of rate_gate, a fixed memory only one gate step long, and per DOF a GRU over it in the MLP's place.
name: rate_gate_gru
window: null       # the bank's windows are the estimator's own
num_layers: 1      # the GRU's layers (the compiled step has one)
hidden_size: 32    # the GRU's units, as the memory gate's layers
dropout: 0.0
activation: silu   # unused: the GRU's cell has its own
skip: false
initial_state: zero
correction_window: 50   # the correction on top, as rate_gate's: G3 compares the memories alone
correction_hidden: 32
correction_steps: 30000
