# The paper's network, Table 2: 3 stacked LSTM layers × 32 units, 18 inputs, linear head to 18 outputs.
name: lstm
num_layers: 3
hidden_size: 32
dropout: 0.0   # between LSTM layers; the paper uses none
skip: false    # true: add a linear map of the inputs to the head's outputs
