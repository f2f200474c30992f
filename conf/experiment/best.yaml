# @package _global_
# Beyond the paper: every RMSE row of Tables 7-9 at least 3x better than the paper's, on the
# same test protocol (held-out trajectories of the same process; same metrics and warm-up windows).
# Why each change, docs/training.md, "Presets beyond the paper":
# - FK and the pose rates are static maps of (L, L', L''), so a static network is enough, and without
#   memory there is no start-up transient: the MLP, with SiLU (tanh saturates: sweeps/best_ablation.yaml,
#   reports/best.md; a linear skip helps tanh more than SiLU, so it stays off as in model/mlp);
# - it trains on single steps drawn across trajectories (data.window=1), in batches of 4096;
# - 30x the paper's trajectories: its 70 training trajectories cover the 6-DOF workspace thinly;
# - a cosine schedule over the whole run, and scheme A's weights (pose is the hardest group to fit).
defaults:
  - override /model: mlp
  - override /loss: A
preset: best
data:
  n_trajectories: 3000
  window: 1
  batch_size: 4096
model:
  num_layers: 3
  hidden_size: 256
  activation: silu
optim:
  lr: 0.003
  schedule: cosine
trainer:
  max_epochs: 40
  val_every_n_steps: 513   # once an epoch: 2100 training trajectories x 1000 steps / 4096
  patience: 10
