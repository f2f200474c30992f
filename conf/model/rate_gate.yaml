# The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"): a bank of
# least-squares FIRs, one per training family and window (stewart.training.rate_gate.BANK_WINDOWS), each
# member's exponentially weighted memory, and a gate over the memory that weighs the members per DOF.
name: rate_gate
window: null       # the bank's windows are the estimator's own
num_layers: 2      # the gate's hidden layers (the compiled step has two)
hidden_size: 32    # the gate's units a layer
dropout: 0.0
activation: silu   # the gate's
skip: false
initial_state: zero
