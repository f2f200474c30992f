# The encoder models of the sensor section (conf/experiment/encoder_*.yaml), each trained at each of the
# suite's encoder resolutions: the experiment presets train at 10 µm only, and goal G2 asks about every
# resolution. The Savitzky-Golay window stays the preset's (15 samples) for every resolution.
study: encoder_resolution
sampler: grid
metric: val/mse/acceleration   # physical acceleration MSE on validation: the quantity the encoder does not measure
direction: minimize
space:
  experiment: [encoder_mlp, encoder_lstm, encoder_lstm_lengths]
  sensor.resolution_um: [1.0, 10.0, 100.0]
seeds: [0]
overrides: []
