# The recurrent answer (docs/evaluation.md, "Where learning pays"): an LSTM on the stream of NR's pose
# increments, with no window, its state carrying the history, to the pose rates and accelerations.
name: pose_lstm
window: null
num_layers: 2
hidden_size: 64
dropout: 0.0
activation: tanh
skip: false
initial_state: zero
correction_window: 0   # a rate gate's alone (conf/model/rate_gate.yaml)
correction_hidden: 0
correction_steps: 0
