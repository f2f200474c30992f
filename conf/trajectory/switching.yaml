# Motion that changes character within one trajectory, as a real log does (docs/data.md): segments of 2 to 6 s,
# each the motion of one of these families, the next fading in over half a second, so one trajectory holds a
# quick move after slow motion, a hop of band, or one family after another.
defaults:
  - switching_schema
  - sine@members.sine
  - multisine@members.multisine
  - chirp@members.chirp
  - point_to_point@members.point_to_point
  - smooth_random@members.smooth_random
  - continuum@members.continuum
  - _self_
name: switching
weights:
  sine: 1.0
  multisine: 1.0
  chirp: 1.0
  point_to_point: 1.0
  smooth_random: 1.0
  continuum: 1.0
segment_s: [2.0, 6.0]   # s, each segment's length, uniform
blend_s: 0.5            # s, the crossfade from one segment's motion to the next's
max_draws: 100
