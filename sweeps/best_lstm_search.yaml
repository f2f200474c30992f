# Choosing experiment=best_lstm: TPE over the LSTM's initial state, depth, width, learning rate, burn-in and
# loss weights, on the preset's data (3000 trajectories, 200-step windows, batches of 32, cosine schedule)
# at a short budget of 1000 optimiser steps a trial (3 of the preset's 40 epochs; about 3 min a trial on one
# core). Optuna's TPE draws its first 10 trials at random, then 6 guided ones. (The first 12 ran before the
# workers' samplers were seeded apart (fixed at 40862d9): trials 0-9 came in identical pairs, 5 distinct draws.)
study: best_lstm_search
sampler: tpe
metric: val/mse/pose        # physical pose MSE on validation: the LSTM's weakest group, comparable across weights
direction: minimize
n_trials: 16
pruning: true
space:
  model.initial_state: [zero, learned]
  model.num_layers: [2, 3]
  model.hidden_size: [64, 128]
  optim.lr: {low: 0.001, high: 0.01, log: true}
  data.burn_in: [0, 50]
  loss: [A, B]
seeds: [0]
overrides: [experiment=best_lstm, trainer.max_steps=1000, trainer.val_every_n_steps=200, trainer.progress_bar=false]
