"""The normaliser maps the training range onto [-1, 1] and back (eq. 3-7)."""

import numpy as np

from stewart.data.normaliser import Normaliser
from tests.data.conftest import build_sine


def test_normaliser_maps_training_range_to_minus_one_one_and_back(platform, spec):
    dataset = build_sine(platform, spec)
    inputs, targets = dataset.fetch(dataset.splits["train"])
    for normaliser, values in ((dataset.input_normaliser, inputs), (dataset.target_normaliser, targets)):
        y = normaliser.transform(values)
        np.testing.assert_allclose(y.min(axis=(0, 1)), -1.0, atol=1e-12)
        np.testing.assert_allclose(y.max(axis=(0, 1)), 1.0, atol=1e-12)
        np.testing.assert_allclose(normaliser.inverse(y), values, rtol=1e-14, atol=1e-15)
        restored = Normaliser.from_dict(normaliser.to_dict())
        np.testing.assert_array_equal(restored.minimum, normaliser.minimum)
        np.testing.assert_array_equal(restored.maximum, normaliser.maximum)


def test_a_constant_channel_maps_to_zero_and_back():
    normaliser = Normaliser(np.array([0.0, 2.0]), np.array([1.0, 2.0]))
    x = np.array([[0.5, 2.0], [1.0, 2.0]])
    y = normaliser.transform(x)
    np.testing.assert_array_equal(y, [[0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(normaliser.inverse(y), x)
