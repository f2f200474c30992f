# The paper's random sines (§3.2, docs/spec.md): each DOF = home + sum of K sines A·sin(2π f t + φ),
# every parameter uniform in [min, max]. Trajectories that drive a leg outside the stroke are redrawn.
defaults:
  - sine_schema
  - _self_
name: sine
components: 1                      # K: one sine per DOF, as in the paper
position_amplitude: [0.0, 0.1]     # m (§3.2)
attitude_amplitude_deg: [0.0, 15.0]  # deg (§3.2)
frequency_hz: [0.025, 0.075]       # Hz (§3.2)
phase_deg: [0.0, 360.0]            # deg: 0 … 2π rad (§3.2)
max_draws: 1000                    # candidates a trajectory may draw before sampling gives up
