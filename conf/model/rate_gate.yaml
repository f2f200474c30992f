# The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"): a bank of
# least-squares FIRs, one per training family and window (bank_windows), each
# member's exponentially weighted memory, and a gate over the memory that weighs the members per DOF; on top,
# a nonlinear correction over the last poses and the gated estimates.
defaults:
  - rate_gate_schema
  - _self_
name: rate_gate
bank_windows: [11, 25, 51, 101, 251, 501]  # samples: 0.2 … 10 s at 0.02 s, one member a family each
hidden_size: 32    # the gate's units in each of its two SiLU layers (the compiled step's)
correction_window: 50   # poses (1 s at 0.02 s) the correction reads: a move's start is in view; 0: none
correction_hidden: 32   # its units a layer: the step stays no dearer than NR's
correction_steps: 30000 # Adam steps it trains for, on its own once the gate has (256 steps a batch)
ages: true             # the gate reads how full each memory's time constant is: a young memory looks like an old one
epoch_chunk: null      # trajectories whose gate steps an epoch builds and shuffles at once; null: all (the largest arrays a run holds)
