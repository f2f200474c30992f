# @package _global_
# The paper's model family, trained as well as this project can make it on experiment=best's data budget
# (3000 trajectories, 40 epochs), chosen by sweeps/best_lstm_search.yaml. Why each change, README
# "Accuracy beyond the paper":
# - shuffled 200-step windows in batches of 32 (truncated back-propagation), not 70 whole sequences:
#   about 330 optimiser steps an epoch instead of 3;
# - a learned initial state from each window's first input, so the state does not start from zero;
# - 2 × 128 units, a cosine schedule over the whole run.
defaults:
  - override /loss: A
preset: best_lstm
data:
  n_trajectories: 3000
  window: 200
model:
  num_layers: 2
  hidden_size: 128
  initial_state: learned
optim:
  lr: 0.003
  schedule: cosine
trainer:
  max_epochs: 40
  val_every_n_steps: 329   # once an epoch: 2100 training trajectories x 5 windows / 32
  patience: 10
