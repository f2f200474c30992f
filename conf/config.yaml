# The composed configuration. Its defaults ARE the paper's set-up (PAPER.md §3.3).
defaults:
  - platform: paper
  - trajectory: sine
  - data: paper
  - model: lstm
  - loss: B
  - optim: adam
  - trainer: paper
  - logger: mlflow
  - eval: paper
  - _self_
  - experiment: paper  # last, so a preset can override anything above

seed: 0         # seeds the trajectories, the split, the shuffling and the weights
preset: paper   # set by the experiment preset; logged as a tag
resume: null    # an MLflow run id: continue that run from its last checkpoint
