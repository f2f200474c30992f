# @package _global_
# experiment=best_lstm on what a 10 µm length encoder gives (conf/sensor/encoder.yaml), reading the counted
# lengths alone (data.inputs=lengths): memory must infer the leg rates and accelerations. docs/evaluation.md, "Training through a sensor model".
defaults:
  - best_lstm
  - override /sensor: encoder
preset: encoder_best_lstm
data:
  inputs: lengths
