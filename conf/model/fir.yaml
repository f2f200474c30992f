# A learned causal filter after Newton-Raphson (docs/evaluation.md, "Where learning pays"): NR gives the pose from
# the measured lengths, and a least-squares FIR from its last `window` poses gives the pose rate and acceleration
# at the newest, per DOF, fitted in closed form on the training split read through the run's sensor.
defaults:
  - fir_schema
  - _self_
name: fir
window: 251        # samples: 5 s at data.dt = 0.02 s
