# Eq. 3-8 weights ω_p : ω_v : ω_a, Table 4 scheme A.
name: A
pose: 1.0
velocity: 0.1
acceleration: 0.01
