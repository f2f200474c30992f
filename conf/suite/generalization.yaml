# stewart-evaluate run=<id> suite=generalization: the run scored on every family × sensor model below, with
# Newton-Raphson and the hybrid beside it. Seeds differ from training's (seed 0): new trajectories.
# Each family's parameters are its conf/trajectory/ option; a missing option is Hydra's error naming it.
defaults:
  - /trajectory/sine@families.sine.process
  - /trajectory/multisine@families.multisine.process
  - /trajectory/chirp@families.chirp.process
  - /trajectory/point_to_point@families.point_to_point.process
  - /trajectory/smooth_random@families.smooth_random.process
  - /sensor/ideal@sensors.ideal
  - /sensor/encoder@sensors.encoder_1um
  - /sensor/encoder@sensors.encoder_10um
  - /sensor/encoder@sensors.encoder_100um
  - _self_
name: generalization
families:
  sine: {trajectories: 50, seed: 1001}
  multisine: {trajectories: 50, seed: 1002}
  chirp: {trajectories: 50, seed: 1003}
  point_to_point: {trajectories: 50, seed: 1004}
  smooth_random: {trajectories: 50, seed: 1005}
# The sensor models (conf/sensor/) the legs are read through: the exact legs, and encoders of three
# resolutions with causal Savitzky-Golay rates. Each window is the one with the lowest leg-acceleration
# RMSE on 20 sine trajectories of another seed (5) among 5, 9, 15, 25, 41, 61, 81 and 121 samples.
sensors:
  encoder_1um: {resolution_um: 1.0, window: 9}
  encoder_10um: {resolution_um: 10.0}  # conf/sensor/encoder.yaml's: 10 µm, window 15
  encoder_100um: {resolution_um: 100.0, window: 25}
n_steps: 1000        # the paper's protocol: 20 s at 0.02 s (docs/spec.md, "Training data")
dt: 0.02
