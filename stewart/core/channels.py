"""The channel layout of every sample: 18 input channels (legs) and 18 target channels (pose), torch-free.

Inputs are the 6 leg lengths, their rates and their accelerations; targets are
the pose [x, y, z, roll, pitch, yaw], its rate and its acceleration.
Everything that slices, names or labels a channel reads it from here.
"""

from __future__ import annotations

import numpy as np

N_LEGS = 6


N_CHANNELS = 18  # inputs and targets alike: three groups of six


INPUT_NAMES: tuple[str, ...] = tuple(f"{p}L{i}" for p in ("", "d", "dd") for i in range(1, N_LEGS + 1))


INPUT_UNITS: tuple[str, ...] = ("m",) * 6 + ("m/s",) * 6 + ("m/s²",) * 6


TARGET_NAMES: tuple[str, ...] = (
    *("x", "y", "z", "roll", "pitch", "yaw"),
    *("vx", "vy", "vz", "roll_rate", "pitch_rate", "yaw_rate"),
    *("ax", "ay", "az", "roll_acc", "pitch_acc", "yaw_acc"),
)


TARGET_UNITS: tuple[str, ...] = (
    ("m",) * 3 + ("rad",) * 3 + ("m/s",) * 3 + ("rad/s",) * 3 + ("m/s²",) * 3 + ("rad/s²",) * 3
)


# The three groups of six, the same slices for inputs (L, L', L'') and targets (q, q', q'').
POSE = slice(0, 6)


RATE = slice(6, 12)


ACCELERATION = slice(12, 18)


# Within a pose (or its rate or acceleration): translation, then Euler angles.
POSITION = slice(0, 3)


ATTITUDE = slice(3, 6)


# What a model reads of the 18 leg channels (`data.inputs`): the paper's lengths, rates and accelerations,
# or the lengths alone (a recurrent model then infers the rates from the sequence).
INPUT_SETS: dict[str, slice] = {"lengths_rates_accels": slice(0, N_CHANNELS), "lengths": POSE}


INPUT_WIDTHS: dict[str, int] = {name: len(range(N_CHANNELS)[served]) for name, served in INPUT_SETS.items()}


# The target groups of eq. 3-8's loss and of the MSE tables, by name.
TARGET_GROUPS: dict[str, slice] = {"pose": POSE, "velocity": RATE, "acceleration": ACCELERATION}


# Target channels whose unit is angular (rad, rad/s, rad/s²).
ANGULAR_TARGETS = np.array(["rad" in unit for unit in TARGET_UNITS])


def split(channels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., 18) -> its three groups (..., 6): (L, L', L'') for inputs, (q, q', q'') for targets."""
    return channels[..., POSE], channels[..., RATE], channels[..., ACCELERATION]


def join(values: np.ndarray, rates: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
    """Three (..., 6) arrays of the same shape -> (..., 18), in channel order."""
    return np.concatenate([values, rates, accelerations], axis=-1)


Motion = tuple[np.ndarray, np.ndarray, np.ndarray]  # pose, rate, acceleration, each (n, T, 6)
