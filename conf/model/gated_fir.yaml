# A learned causal filter after Newton-Raphson that adapts its bandwidth (docs/evaluation.md, "Where learning
# pays"): FIRs over the last W, W/2, W/4 and W/8 of NR's poses, started as least-squares FIRs, and a small
# network reading their estimates that weighs them per output (a gate), trained together with Lightning.
defaults:
  - gated_fir_schema
  - _self_
name: gated_fir
window: 101        # samples: 2 s at data.dt = 0.02 s; experiment=nr_filter's (its comment says why)
num_layers: 2      # the gate's hidden layers
hidden_size: 64    # the gate's units a layer
activation: silu   # the gate's
