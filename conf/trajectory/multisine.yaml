# The sine family with three sines a DOF in the paper's band: richer motion, same frequencies.
# Each component's amplitude range is 0.6 of the paper's: the sum reaches about as far as one paper sine.
defaults:
  - sine
  - _self_
components: 3
position_amplitude: [0.0, 0.06]      # m
attitude_amplitude_deg: [0.0, 9.0]   # deg
