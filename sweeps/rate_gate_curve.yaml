# The rate estimator after NR against its training data (docs/evaluation.md, "Where learning pays"): about 10, 30,
# 100, 300 and 1,000 trajectories of each of its seven families in training (data.split's 84 %), at 10 µm, each run
# on the optimiser steps of the rate_gate study's 10 µm run (6 epochs of its 400 batches), the noise fresh each
# epoch; that run is the point at about 600. An epoch's gate steps are built and shuffled 2,500 trajectories at a
# time (model.epoch_chunk): every point up to 300 a family fits one chunk and trains as with no chunks, and 1,000 a
# family's 7,000 train in three, each smaller than the 600 point's whole epoch. `stewart-report rate-gate` draws
# the learning curve.
study: rate_gate_curve
sampler: grid
metric: suite/generalization/sine/steady/acceleration/bar_over_estimator
direction: maximize
space:
  data.n_trajectories: [83, 250, 833, 2500, 8333]
seeds: [0]
overrides: [experiment=rate_gate, trainer.max_epochs=1000, trainer.max_steps=2400, model.epoch_chunk=2500]
