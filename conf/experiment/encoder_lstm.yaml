# @package _global_
# An LSTM trained on what a 10 µm length encoder gives (conf/sensor/encoder.yaml): its counted lengths and the
# leg rates and accelerations of its causal Savitzky-Golay filter, fresh sensor noise every epoch. The same
# 3000 trajectories as experiment=best; memory may filter the estimated rates further. docs/evaluation.md, "Training through a sensor model".
# - shuffled 200-step windows (each from a zero state) in batches of 32: about 330 optimiser steps an epoch;
# - 2 × 128 units, a cosine schedule; scheme D's weights, the most on the rates the sensor does not measure.
defaults:
  - override /sensor: encoder
  - override /loss: D
preset: encoder_lstm
data:
  n_trajectories: 3000
  window: 200
model:
  num_layers: 2
  hidden_size: 128
optim:
  lr: 0.003
  schedule: cosine
trainer:
  max_epochs: 40
  val_every_n_steps: 329   # once an epoch: 2100 training trajectories x 5 windows / 32
  patience: 10
