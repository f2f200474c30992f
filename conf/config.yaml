# The composed configuration. Its defaults are the paper's set-up.
defaults:
  - platform: paper
  - trajectory: sine
  - data: paper
  - _self_

seed: 0  # seeds the trajectories, the split and the loader's shuffling
