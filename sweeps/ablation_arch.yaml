# Table 3: layers × units, all 8 cells (the paper ran 7), three seeds each.
study: ablation_arch
sampler: grid
metric: val/best_loss       # Table 3's "validation MSE": the best validation loss (eq. 3-8, normalised)
direction: minimize
space:
  model.num_layers: [1, 2, 3, 4]
  model.hidden_size: [32, 64]
seeds: [0, 1, 2]
overrides: []               # the paper's experiment otherwise
