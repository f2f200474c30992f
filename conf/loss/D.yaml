# Eq. 3-8 weights ω_p : ω_v : ω_a, Table 4 scheme D.
name: D
pose: 1.0
velocity: 1.0
acceleration: 0.2
