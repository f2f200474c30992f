# A static per-step baseline (the paper's refs. 23–25 made concrete): the same 18 inputs and 18 outputs
# at each step, no memory. 18→128→128→18 has 21k parameters, about the 3 × 32 LSTM's 24k.
defaults:
  - mlp_schema
  - _self_
name: mlp
num_layers: 2      # hidden layers
hidden_size: 128
dropout: 0.0
activation: tanh   # tanh or silu
skip: false        # true: add a linear map of the inputs to the outputs
initial_state: zero  # no state to start: only the LSTM may learn one
