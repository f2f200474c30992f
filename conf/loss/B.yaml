# Eq. 3-8 weights ω_p : ω_v : ω_a, Table 4 scheme B (the paper's choice).
name: B
pose: 1.0
velocity: 0.3
acceleration: 0.05
