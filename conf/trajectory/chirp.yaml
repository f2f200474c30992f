# A frequency sweep through the paper's band (0.025-0.075 Hz) and well beyond it: f rises linearly from
# start_hz at t = 0 to end_hz at the last step. Amplitudes are half the paper's, so the accelerations
# at 0.5 Hz (about 0.5 m/s²) stay those of a real rig.
defaults:
  - chirp_schema
  - _self_
name: chirp
position_amplitude: [0.0, 0.05]      # m
attitude_amplitude_deg: [0.0, 7.5]   # deg
start_hz: 0.01
end_hz: 0.5
phase_deg: [0.0, 360.0]
max_draws: 1000
