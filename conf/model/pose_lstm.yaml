# The recurrent answer (docs/evaluation.md, "Where learning pays"): an LSTM on the stream of NR's pose
# increments, with no window, its state carrying the history, to the pose rates and accelerations.
defaults:
  - pose_lstm_schema
  - _self_
name: pose_lstm
num_layers: 2
hidden_size: 64
