"""The paper's published numbers (docs/spec.md), to set beside ours. Units as the paper's tables."""

from __future__ import annotations

# Tables 7-9: RMSE and Max Error (after the warm-up) of the reference LSTM, in m, deg, m/s, m/s².
# "position" is the paper's single position row; we read it as x, y and z together.
TABLE_7_9 = {
    "position": (0.00302, 0.0060),
    "roll": (0.026, 0.093),
    "pitch": (0.034, 0.164),
    "yaw": (0.053, 0.615),
    "vx": (0.00247, 0.005),
    "vy": (0.00162, 0.004),
    "vz": (0.00316, 0.006),
    "ax": (0.00647, 0.011),
    "ay": (0.00925, 0.015),
    "az": (0.01362, 0.009),
}


# Table 3: (layers, units) -> (validation MSE, s/epoch on an RTX 3060).
TABLE_3 = {
    (1, 32): (8.56e-5, 0.28),
    (1, 64): (5.23e-5, 0.51),
    (2, 32): (3.18e-5, 0.62),
    (2, 64): (1.86e-5, 1.18),
    (3, 32): (9.12e-6, 1.05),
    (3, 64): (8.35e-6, 1.96),
    (4, 32): (9.28e-6, 1.47),
}


# Table 4: loss-weight scheme -> (pose MSE, velocity MSE, acceleration MSE), physical units.
# The schemes' weights are config values: conf/loss/<scheme>.yaml.
TABLE_4 = {
    "A": (8.02e-6, 2.86e-5, 3.42e-4),
    "B": (9.12e-6, 5.84e-6, 9.57e-5),
    "C": (1.08e-5, 1.08e-5, 1.28e-4),
    "D": (1.35e-5, 7.20e-6, 8.20e-5),
}


# Table 10: one forward step, ms (mean of 100).
TABLE_10_MS = {"newton_raphson": 8.65, "lstm_cpu": 2.34, "lstm_gpu": 0.18}
