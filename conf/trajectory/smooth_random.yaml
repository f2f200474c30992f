# Band-limited random motion: per DOF, 12 random-phase sines at frequencies uniform in the band,
# with a flat spectrum and an RMS drawn per DOF.
defaults:
  - smooth_random_schema
  - _self_
name: smooth_random
components: 12
band_hz: [0.02, 0.3]               # Hz
position_rms: [0.0, 0.04]          # m
attitude_rms_deg: [0.0, 6.0]       # deg
max_draws: 1000
