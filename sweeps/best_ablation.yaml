# What experiment=best owes to each network choice: activation × linear skip × 2 seeds, on the
# preset's data, batches and schedule, at 15 of its 40 epochs (about 4 min a run on 2 cores).
# stewart-report --best sets the eight runs beside the full preset run.
study: best_ablation
sampler: grid
metric: val/mse/pose        # physical pose MSE on validation
direction: minimize
space:
  model.activation: [tanh, silu]
  model.skip: [false, true]
seeds: [0, 1]
overrides: [experiment=best, trainer.max_epochs=15, trainer.progress_bar=false]
