# @package _global_
# A model for new motion: experiment=best's recipe (the MLP on single steps, 3000 trajectories, the
# cosine schedule; see best.yaml for why) trained on the mixture of trajectory families instead of the
# paper's sines alone. docs/data.md, "Trajectory families".
defaults:
  - best
  - override /trajectory: mixture
preset: mixture
trainer:
  patience: 40   # no early stop: on the mixture the validation loss is noisy until the cosine schedule cools
