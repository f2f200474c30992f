# The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"): a bank of
# least-squares FIRs, one per training family and window (stewart.training.rate_gate.BANK_WINDOWS), each
# member's exponentially weighted memory, and a gate over the memory that weighs the members per DOF; on top,
# a nonlinear correction over the last poses and the gated estimates.
name: rate_gate
window: null       # the bank's windows are the estimator's own
num_layers: 2      # the gate's hidden layers (the compiled step has two)
hidden_size: 32    # the gate's units a layer
dropout: 0.0
activation: silu   # the gate's
skip: false
initial_state: zero
correction_window: 50   # poses (1 s at 0.02 s) the correction reads: a move's start is in view; 0: none
correction_hidden: 32   # its units a layer: the step stays no dearer than NR's
correction_steps: 30000 # Adam steps it trains for, on its own once the gate has (256 steps a batch)
