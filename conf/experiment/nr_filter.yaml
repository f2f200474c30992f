# @package _global_
# Where learning pays (docs/evaluation.md): NR's pose from a 10 µm encoder's lengths, and its rates from a
# causal filter over NR's last poses, trained on the mixture of trajectory families (the paper's data budget:
# 100 trajectories × 1000 steps). The learner and window: the gated FIR bank at conf/model/gated_fir.yaml's
# window, the lowest mean test acceleration RMSE on the mixture among the points of sweeps/nr_filter.yaml run on
# 2026-12-16 (every point but the gated bank's at W = 251 and 501 on the mixture, which had not finished).
# reports/nr_filter.md's conclusion says whether it is the complete study's best. The keys below are
# the learned filters' (model=pose_lstm on top, too).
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
