# @package _global_
# Where learning pays (docs/evaluation.md): NR's pose from a 10 µm encoder's lengths, and its rates from a
# learned causal filter over NR's last poses, trained on the mixture of trajectory families (the paper's data
# budget: 100 trajectories × 1000 steps). The learner and window are a starting point, gated_fir over 5 s:
# the study that is to choose them (sweeps/nr_filter.yaml) is not built yet (docs/evaluation.md).
defaults:
  - override /trajectory: mixture
  - override /sensor: encoder
  - override /model: gated_fir
preset: nr_filter
data:
  batch_size: 512       # windows a batch
optim:
  lr: 0.001
  schedule: cosine
trainer:
  max_epochs: 30        # an epoch: every window of the training split once, under fresh sensor noise
  val_every_n_steps: 100
  patience: 10
  progress_bar: false
