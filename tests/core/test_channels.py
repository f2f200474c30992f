"""The channel layout: names, units, groups and slices of the 18 inputs and 18 targets, importable without torch."""

import numpy as np

from stewart.core import channels
from stewart.core.channels import INPUT_NAMES, INPUT_UNITS, TARGET_GROUPS, TARGET_NAMES, TARGET_UNITS


def test_channel_names_and_order():
    assert INPUT_NAMES[:7] == ("L1", "L2", "L3", "L4", "L5", "L6", "dL1")
    assert INPUT_NAMES[12:] == ("ddL1", "ddL2", "ddL3", "ddL4", "ddL5", "ddL6")
    assert (
        *("x", "y", "z", "roll", "pitch", "yaw"),
        *("vx", "vy", "vz", "roll_rate", "pitch_rate", "yaw_rate"),
        *("ax", "ay", "az", "roll_acc", "pitch_acc", "yaw_acc"),
    ) == TARGET_NAMES


def test_units_follow_the_groups():
    assert len(INPUT_UNITS) == len(TARGET_UNITS) == channels.N_CHANNELS == 18
    assert set(INPUT_UNITS[channels.RATE]) == {"m/s"}
    assert TARGET_UNITS[channels.POSE] == ("m", "m", "m", "rad", "rad", "rad")
    assert TARGET_UNITS[channels.ACCELERATION][channels.ATTITUDE] == ("rad/s²",) * 3
    assert channels.ANGULAR_TARGETS.sum() == 9


def test_the_groups_tile_the_channels_in_order():
    covered = [i for cols in TARGET_GROUPS.values() for i in range(18)[cols]]
    assert covered == list(range(18))
    assert [TARGET_NAMES[cols][0] for cols in TARGET_GROUPS.values()] == ["x", "vx", "ax"]


def test_split_and_join_are_inverse():
    x = np.arange(2 * 3 * 18, dtype=float).reshape(2, 3, 18)
    lengths, rates, accels = channels.split(x)
    assert lengths.shape == (2, 3, 6)
    np.testing.assert_array_equal(rates[..., 0], x[..., 6])
    np.testing.assert_array_equal(channels.join(lengths, rates, accels), x)
