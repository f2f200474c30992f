# For training on new motion: each trajectory comes from one family, picked by weight.
defaults:
  - mixture_schema
  - sine@members.sine
  - multisine@members.multisine
  - chirp@members.chirp
  - point_to_point@members.point_to_point
  - smooth_random@members.smooth_random
  - _self_
name: mixture
weights:
  sine: 1.0
  multisine: 1.0
  chirp: 1.0
  point_to_point: 1.0
  smooth_random: 1.0
