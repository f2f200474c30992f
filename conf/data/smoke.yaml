# Tiny, for tests and smoke runs: seconds, not minutes.
defaults:
  - paper
  - _self_
n_trajectories: 12
n_steps: 50
batch_size: 4
