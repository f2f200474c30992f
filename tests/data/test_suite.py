"""Evaluation suites: every family with its count and seed, its parts one after another, and unknown families,
sensors and sizes named."""

import dataclasses

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import EvaluateSpec
from stewart.core.kinematics import PlatformSpec
from stewart.data.suite import SuiteSpec, family_set

PARTS = ("scored", "validation", "oracle")


def test_the_generalization_suite_composes_every_family_with_its_count_and_seed():
    suite = EvaluateSpec.from_config(compose(["run=r", "suite=generalization"], config_name="evaluate")).suite
    assert set(suite.families) == {"sine", "multisine", "chirp", "point_to_point", "smooth_random"}
    assert type(suite.families["chirp"].process).__name__ == "ChirpSpec"
    assert len({entry.seed for entry in suite.families.values()}) == 5  # new trajectories for every family
    assert {key: type(sensor).__name__ for key, sensor in suite.sensors.items()} == {
        "ideal": "IdealSpec",
        "encoder_1um": "EncoderSpec",
        "encoder_10um": "EncoderSpec",
        "encoder_100um": "EncoderSpec",
    }
    assert [s.resolution_um for k, s in suite.sensors.items() if k != "ideal"] == [1.0, 10.0, 100.0]
    assert EvaluateSpec.from_config(compose(["run=r"], config_name="evaluate")).suite is None


def test_a_suite_naming_an_unknown_family_or_sensor_is_an_error_naming_the_key():
    entry = {"trajectories": 2, "seed": 1}
    base = {"name": "s", "sensors": {"ideal": {"name": "ideal"}}, "n_steps": 100, "dt": 0.02}
    with pytest.raises(ValueError, match=r"trajectory\.name must be one of"):
        SuiteSpec.from_config({**base, "families": {"spline": {"process": {"name": "spline"}, **entry}}})
    sine = compose().trajectory
    with pytest.raises(ValueError, match=r"sensor\.name must be one of"):
        SuiteSpec.from_config(
            {**base, "sensors": {"x": {"name": "lidar"}}, "families": {"sine": {"process": sine, **entry}}}
        )


def test_a_familys_validation_and_oracle_parts_follow_its_scored_trajectories_at_the_suites_sizes():
    base = {"name": "s", "sensors": {"ideal": {"name": "ideal"}}, "n_steps": 50, "dt": 0.02}
    family = {"sine": {"process": compose().trajectory, "trajectories": 2, "seed": 7}}
    suite = SuiteSpec.from_config({**base, "families": family, "validation_trajectories": 1, "oracle_trajectories": 3})
    assert SuiteSpec.from_config({**base, "families": family}).oracle_trajectories == 100  # the default
    whole = dataclasses.replace(suite, families={"sine": dataclasses.replace(suite.families["sine"], trajectories=6)})
    platform = PlatformSpec.from_config(compose().platform)
    drawn = {part: family_set(platform, suite, "sine", part)[0] for part in PARTS}
    everything = family_set(platform, whole, "sine")[0]
    assert [len(drawn[part]) for part in PARTS] == [2, 1, 3]
    np.testing.assert_array_equal(np.concatenate([drawn[part] for part in PARTS]), everything)


def test_a_part_size_below_one_is_an_error_naming_its_key():
    base = {"name": "s", "sensors": {"ideal": {"name": "ideal"}}, "n_steps": 50, "dt": 0.02}
    family = {"sine": {"process": compose().trajectory, "trajectories": 2, "seed": 7}}
    with pytest.raises(ValueError, match=r"suite\.oracle_trajectories must be an integer ≥ 1, got 0"):
        SuiteSpec.from_config({**base, "families": family, "oracle_trajectories": 0})
