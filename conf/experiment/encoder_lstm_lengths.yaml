# @package _global_
# experiment=encoder_lstm's LSTM on the encoder's lengths alone (data.inputs=lengths): it must infer the leg
# rates and accelerations from the sequence, where memory should earn its keep. docs/evaluation.md, "Training through a sensor model".
defaults:
  - encoder_lstm
preset: encoder_lstm_lengths
data:
  inputs: lengths
