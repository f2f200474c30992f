# Motion between and beyond the families, for the rate estimator after NR (docs/evaluation.md, "Where learning
# pays"): two sines a DOF, each frequency log-uniform over a band wider than every family's, each amplitude's
# range the paper's up to the knee and falling as (knee / f)² above it, so fast sines accelerate as a rig does.
defaults:
  - continuum_schema
  - _self_
name: continuum
components: 2
position_amplitude: [0.0, 0.06]      # m
attitude_amplitude_deg: [0.0, 9.0]   # deg
frequency_hz: [0.01, 1.0]            # Hz, log-uniform
knee_hz: 0.15                        # Hz
phase_deg: [0.0, 360.0]
max_draws: 1000
