# @package _global_
# Seconds, for tests and a first look: tiny data, a tiny network (conf/experiment/model/smoke_<model>.yaml), a few
# epochs.
defaults:
  - override /data: smoke
preset: smoke
trainer:
  max_epochs: 4
  val_every_n_steps: 2
  patience: 5
  progress_bar: false
