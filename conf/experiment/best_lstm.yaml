# @package _global_
# The paper's model family, trained as well as this project can make it on experiment=best's data budget
# (3000 trajectories, 40 epochs), chosen by sweeps/best_lstm_search.yaml. Why each change, docs/training.md,
# "Presets beyond the paper":
# - shuffled 200-step windows in batches of 32 (truncated back-propagation), not 70 whole sequences:
#   about 330 optimiser steps an epoch instead of 3;
# - a learned initial state from each window's first input, so the state does not start from zero;
# - 3 (the paper's) × 64 units, scheme A's weights, Adam from 0.0094 on a cosine schedule over the whole run, no burn-in:
#   trial 12 of the search, the best validation pose MSE of its 16 trials (reports/best.md).
defaults:
  - override /loss: A
preset: best_lstm
data:
  n_trajectories: 3000
  window: 200
model:
  hidden_size: 64
  initial_state: learned
optim:
  lr: 0.0094
  schedule: cosine
trainer:
  max_epochs: 40
  val_every_n_steps: 329   # once an epoch: 2100 training trajectories x 5 windows / 32
  patience: 10
