# @package _global_
# The rate estimator after NR, trained at its own scale (docs/evaluation.md, "Where learning pays"): simulation
# is free, so not the paper's 100 trajectories but 5,000 of the five suite families and the continuum's two
# (about 600 each in training), through a 10 µm encoder (sensor.resolution_um= for another), the noise fresh every epoch.
defaults:
  - override /trajectory: estimator_mixture
  - override /sensor: encoder
  - override /model: rate_gate
preset: rate_gate
data:
  n_trajectories: 5000
  split: [0.84, 0.08, 0.08]
  batch_size: 2048      # gate steps a batch
optim:
  lr: 0.003
  schedule: cosine
trainer:
  max_epochs: 6         # an epoch: every gate step of the training split once, under fresh sensor noise
  val_every_n_steps: 200
  patience: 100
  progress_bar: false
