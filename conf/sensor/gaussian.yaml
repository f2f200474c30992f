# White Gaussian noise on each measured channel.
defaults:
  - gaussian_schema
  - _self_
name: gaussian
length_sigma_um: 5.0       # µm: the noise that leaves NR's pose within about 7 µm
rate_sigma_um_s: 250.0     # µm/s: σ/Δt at the paper's 0.02 s
accel_sigma_um_s2: 12500.0  # µm/s²: σ/Δt² at 0.02 s
