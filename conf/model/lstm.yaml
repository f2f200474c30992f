# The paper's network, Table 2: 3 stacked LSTM layers × 32 units, 18 inputs, linear head to 18 outputs.
defaults:
  - lstm_schema
  - _self_
name: lstm
num_layers: 3
hidden_size: 32
dropout: 0.0   # between LSTM layers; the paper uses none
activation: tanh  # fixed: the LSTM cell's own nonlinearity (eq. 3-3, 3-6); only model=mlp may change it
skip: false    # true: add a linear map of the inputs to the head's outputs
initial_state: zero  # the paper's h = c = 0; learned: a linear map of the first input gives every layer's (h, c)
