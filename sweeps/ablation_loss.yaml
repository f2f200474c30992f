# Table 4: loss-weight schemes A–D, three seeds each.
study: ablation_loss
sampler: grid
metric: val/mse/pose        # physical pose MSE on validation: comparable across weights
direction: minimize
space:
  loss: [A, B, C, D]
seeds: [0, 1, 2]
overrides: []
