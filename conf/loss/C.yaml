# Eq. 3-8 weights ω_p : ω_v : ω_a, Table 4 scheme C.
name: C
pose: 1.0
velocity: 0.5
acceleration: 0.1
