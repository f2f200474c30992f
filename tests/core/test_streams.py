"""Random streams: each consumer of a seed draws from its own namespace, fixed forever."""

import numpy as np

from stewart.core.streams import Stream, generator, seed_sequence


def test_the_namespaces_are_the_ones_every_dataset_was_generated_with():
    # changing one would change every dataset, split and noise draw made before: their cache keys would lie
    assert {s.name: s.value for s in Stream} == {
        "TRAJECTORY": 0,
        "SPLIT": 1,
        "MIXTURE": 2,
        "SUITE_SENSOR": 3,
        "SENSOR_NOISE": 4,
        "SWITCHING": 5,  # added after the rest: no dataset drawn before it drew from it
    }


def test_a_stream_is_numpys_seed_sequence_at_its_spawn_key():
    direct = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(4, 3, 1))).random(5)
    np.testing.assert_array_equal(generator(7, Stream.SENSOR_NOISE, 3, 1).random(5), direct)
    assert seed_sequence(7, Stream.SPLIT).spawn_key == (1,)


def test_streams_of_different_namespaces_or_keys_differ():
    draws = [generator(0, stream, 0).random() for stream in Stream]
    assert len(set(draws)) == len(draws)
    assert generator(0, Stream.TRAJECTORY, 1).random() != generator(0, Stream.TRAJECTORY, 2).random()
