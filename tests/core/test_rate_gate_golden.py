"""The rate estimator's numbers do not move: estimators frozen before a refactor (tests/core/golden/README.md) give
the outputs they gave then, on the logs they were given then, in a batch and one pose at a time."""

from pathlib import Path

import numpy as np
import pytest

from stewart.core.rate_gate import RateGate

GOLDEN = Path(__file__).parent / "golden"
FROZEN = pytest.mark.parametrize("name", ["memory", "recurrent", "ages", "correction"])


@FROZEN
def test_a_frozen_estimator_gives_its_frozen_output(name):
    estimator = RateGate.read(GOLDEN / f"{name}.npz")
    log = np.load(GOLDEN / f"{name}.log.npz")
    rate, accel = estimator.apply(log["poses"])
    np.testing.assert_allclose(rate, log["rate"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(accel, log["accel"], rtol=1e-9, atol=1e-12)


@FROZEN
def test_a_frozen_estimator_gives_it_one_pose_at_a_time(name):
    stepper = RateGate.read(GOLDEN / f"{name}.npz").stepper()
    log = np.load(GOLDEN / f"{name}.log.npz")
    streamed = np.array([np.concatenate(stepper.push(pose)) for pose in log["poses"]])
    expected = np.concatenate([log["rate"], log["accel"]], axis=-1)
    np.testing.assert_allclose(streamed, expected, rtol=1e-9, atol=1e-12)
