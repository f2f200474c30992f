# @package _global_
# experiment=best's MLP (see best.yaml) trained on what a 10 µm length encoder gives (conf/sensor/encoder.yaml):
# its counted lengths, and leg rates and accelerations from the encoder's causal Savitzky-Golay filter, with
# fresh sensor noise every epoch. The static network on the 18 estimated channels. docs/evaluation.md, "Training through a sensor model".
defaults:
  - best
  - override /sensor: encoder
preset: encoder_mlp
