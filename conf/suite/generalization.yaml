# stewart-evaluate run=<id> suite=generalization: the run scored on every family × sensor below, with
# Newton-Raphson and the hybrid beside it. Seeds differ from training's (seed 0): new trajectories.
# Each family's parameters are its conf/trajectory/ option; a missing option is Hydra's error naming it.
defaults:
  - /trajectory/sine@families.sine.process
  - /trajectory/multisine@families.multisine.process
  - /trajectory/chirp@families.chirp.process
  - /trajectory/point_to_point@families.point_to_point.process
  - /trajectory/smooth_random@families.smooth_random.process
  - _self_
name: generalization
families:
  sine: {trajectories: 50, seed: 1001}
  multisine: {trajectories: 50, seed: 1002}
  chirp: {trajectories: 50, seed: 1003}
  point_to_point: {trajectories: 50, seed: 1004}
  smooth_random: {trajectories: 50, seed: 1005}
sensors: [ideal]     # the exact legs; more sensors to come
n_steps: 1000        # the paper's protocol: 20 s at 0.02 s (docs/spec.md, "Training data")
dt: 0.02
