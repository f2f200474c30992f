# The rate estimator after NR against its training data (docs/evaluation.md, "Where learning pays"): about 10, 30,
# 100 and 300 trajectories of each of its seven families in training (data.split's 84 %), at 10 µm, each run on
# the optimiser steps of the rate_gate study's 10 µm run (6 epochs of its 400 batches), the noise fresh each epoch;
# that run is the point at about 600. stewart-report --rate-gate draws the learning curve.
study: rate_gate_curve
sampler: grid
metric: suite/generalization/sine/steady/acceleration/savgol_over_estimator
direction: maximize
space:
  data.n_trajectories: [83, 250, 833, 2500]
seeds: [0]
overrides: [experiment=rate_gate, trainer.max_epochs=1000, trainer.max_steps=2400]
