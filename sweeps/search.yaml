# Beyond the paper's grid: TPE over layers, units, learning rate and loss weights, with median pruning.
study: search
sampler: tpe
metric: val/mse/pose        # physical pose MSE on validation: comparable across weights
direction: minimize
n_trials: 40
pruning: true               # median pruner on val/loss_pose, via PyTorchLightningPruningCallback
space:
  model.num_layers: {low: 1, high: 4, int: true}
  model.hidden_size: [32, 64, 128]
  optim.lr: {low: 0.0005, high: 0.02, log: true}
  loss.velocity: {low: 0.05, high: 1.0, log: true}
  loss.acceleration: {low: 0.005, high: 0.5, log: true}
seeds: [0]
overrides: []
