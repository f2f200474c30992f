# The composed configuration, typed by stewart.config.schemas.RunSpec. Its defaults ARE the paper's set-up
# (docs/spec.md, "Training").
defaults:
  - run_schema
  - platform: paper
  - trajectory: sine
  - data: paper
  - sensor: ideal   # the paper's exact inputs; conf/sensor/ has noise and encoder models
  - model: lstm
  - loss: B
  - optim: adam
  - trainer: paper
  - logger: mlflow
  - eval: paper
  - _self_
  - experiment: paper  # last, so a preset can override anything above
  - optional experiment/model@model: ${experiment}_${model}  # a preset's values for one model (smoke's sizes)

seed: 0         # seeds the trajectories, the split, the shuffling and the weights
preset: ???     # set by the experiment preset; logged as a tag
resume: null    # an MLflow run id: continue that run from its last checkpoint

hydra:
  callbacks:
    multirun_parent:  # every stewart-train --multirun grouped under one MLflow parent run (stewart/tracking/multirun.py)
      _target_: stewart.tracking.multirun.MultirunParent
