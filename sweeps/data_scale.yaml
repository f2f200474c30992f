# Accuracy against data: each model at 100 ... 10000 trajectories (70 % of them train), 2 seeds, at one budget
# of 2000 optimiser steps a run whatever the data size, so a point differs from its neighbours only in its
# data. The presets train for 40 epochs (13000-20000 steps); 2000 steps keeps the study's 20 runs within
# about an hour on 2 cores, so its absolute errors are above the presets'. stewart-report --data-scale.
study: data_scale
sampler: grid
metric: val/mse/pose
direction: minimize
space:                          # data size first: a study cut short has both models at its smallest sizes
  data.n_trajectories: [100, 300, 1000, 3000, 10000]
  experiment: [best, best_lstm]
seeds: [0, 1]
overrides:
  - trainer.max_steps=2000
  - trainer.max_epochs=100000        # the step budget, not the epochs, ends every run
  - trainer.val_every_n_steps=200
  - trainer.patience=100             # no early stop: every run spends its whole budget
  - trainer.progress_bar=false
