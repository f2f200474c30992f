# @package _global_
# Where learning pays (docs/evaluation.md): NR's pose from a 10 µm encoder's lengths, and its rates from a
# causal filter over NR's last poses, trained on the mixture of trajectory families (the paper's data budget:
# 100 trajectories × 1000 steps). The learner and window: the least-squares FIR at conf/model/fir.yaml's window,
# the lowest mean test acceleration RMSE on the mixture among the points of sweeps/nr_filter.yaml that had
# finished when it was set (every FIR point; of the gated bank's mixture points, none). Revisit it when the
# study is complete: reports/nr_filter.md's conclusion names the best. The keys below are the learned filters'
# (model=gated_fir or pose_lstm on top); the study trained its gated banks with them.
defaults:
  - override /trajectory: mixture
  - override /sensor: encoder
  - override /model: fir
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
