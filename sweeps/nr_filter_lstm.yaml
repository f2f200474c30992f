# The recurrent answer beside sweeps/nr_filter.yaml's windowed filters (goal G3): an LSTM on NR's pose
# increments, no window, on each training process at the 10 µm encoder. Whole sequences a batch (8 of the
# training split's 42: 6 optimiser steps an epoch), 100 epochs: 600 steps, a third of a gated bank's (30 epochs
# of 512-window batches, about 1800), since each step back-propagates through 1000 steps (about 1 s a step on
# one core). One seed.
study: nr_filter_lstm
sampler: grid
metric: test/rmse_after_warmup/acceleration
direction: minimize
space:
  experiment: [nr_filter_sine, nr_filter]
seeds: [0]
overrides: [model=pose_lstm, data.batch_size=8, trainer.max_epochs=100, trainer.val_every_n_steps=60]
