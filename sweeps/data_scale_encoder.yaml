# sweeps/data_scale.yaml under the 10 µm length encoder (conf/sensor/encoder.yaml): the MLP on the lengths and
# the rates of the encoder's filter (experiment=encoder_mlp) against the best LSTM on the lengths alone
# (experiment=encoder_best_lstm), where memory should matter. The same budget of 2000 optimiser steps a run.
study: data_scale_encoder
sampler: grid
metric: val/mse/acceleration   # the quantity the encoder does not measure
direction: minimize
space:                          # data size first: a study cut short has both models at its smallest sizes
  data.n_trajectories: [100, 300, 1000, 3000, 10000]
  experiment: [encoder_mlp, encoder_best_lstm]
seeds: [0, 1]
overrides:
  - trainer.max_steps=2000
  - trainer.max_epochs=100000        # the step budget, not the epochs, ends every run
  - trainer.val_every_n_steps=200
  - trainer.patience=100             # no early stop: every run spends its whole budget
  - trainer.progress_bar=false
