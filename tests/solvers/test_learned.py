"""The learned solver: channels checked, the stepper equals the sequence prediction and torch, lengths-only models."""

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.core import channels
from stewart.solvers.hybrid import HybridFK
from stewart.solvers.learned import LearnedFK
from stewart.solvers.newton import NewtonFK
from stewart.training.train import train
from tests.solvers.conftest import untrained


def test_input_channels_are_checked(platform):
    stepper = NewtonFK(platform).stream()
    with pytest.raises(ValueError, match="NaN or inf"):
        stepper.step(np.full(6, np.nan), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        NewtonFK(platform).stream().step(np.zeros(5), np.zeros(6), np.zeros(6))


@pytest.mark.parametrize(
    "model",
    [
        {"name": "lstm", "num_layers": 3, "hidden_size": 8},
        {"name": "lstm", "num_layers": 2, "hidden_size": 8, "skip": True},
        {"name": "lstm", "num_layers": 2, "hidden_size": 8, "initial_state": "learned"},
        {"name": "mlp", "num_layers": 2, "hidden_size": 16},
        {"name": "mlp", "num_layers": 3, "hidden_size": 16, "activation": "silu", "skip": True},
    ],
)
def test_streaming_steps_equal_the_sequence_prediction_and_torch(smoke_dataset, model):
    _, dataset = smoke_dataset
    learned = LearnedFK(untrained(smoke_dataset, **model))
    inputs, _ = dataset.fetch(dataset.splits["test"][:1])
    legs = (inputs[0, :, :6], inputs[0, :, 6:12], inputs[0, :, 12:])
    whole = np.concatenate(learned.predict(*(x[None] for x in legs)), axis=-1)[0]
    for fast in (True, False):
        stepper = learned.stream(fast=fast)
        steps = np.stack([np.concatenate(stepper.step(*(x[k] for x in legs))) for k in range(len(inputs[0]))])
        np.testing.assert_allclose(steps, whole, rtol=0, atol=1e-5 * np.abs(whole).max())


def test_a_learned_initial_state_is_a_function_of_the_first_input_and_restarts_on_reset(smoke_dataset):
    _, dataset = smoke_dataset
    model = untrained(smoke_dataset, name="lstm", num_layers=2, hidden_size=8, initial_state="learned")
    inputs, _ = dataset.fetch(dataset.splits["test"][:2])
    later = inputs.copy()
    later[:, 1:] = inputs[::-1, 1:]  # the same first step, then another trajectory's
    first = model.predict_physical(inputs)[:, 0]
    np.testing.assert_allclose(model.predict_physical(later)[:, 0], first, rtol=1e-6)
    zero = untrained(smoke_dataset, name="lstm", num_layers=2, hidden_size=8)
    zero.network.lstm.load_state_dict(model.network.lstm.state_dict())
    zero.network.head.load_state_dict(model.network.head.state_dict())
    assert np.abs(zero.predict_physical(inputs)[:, 0] - first).max() > 1e-3  # the state, not the input, differs
    stepper = LearnedFK(model).stream()
    legs = [channels.split(inputs[0, k]) for k in range(3)]
    run = [np.concatenate(stepper.step(*leg)) for leg in legs]
    stepper.reset()
    np.testing.assert_allclose(np.concatenate(stepper.step(*legs[0])), run[0], rtol=1e-12)


def test_the_mlp_baseline_trains_on_the_smoke_experiment(tmp_path, live_store):
    metrics = train(
        compose(["experiment=smoke", "model=mlp", *live_store, f"data.cache_dir={tmp_path / 'cache'}"])
    ).metrics
    assert np.isfinite(metrics["test/rmse/x"])


def test_a_lengths_only_model_predicts_in_batch_and_streaming_alike(lengths_only):
    lstm, _, (lengths, _, _), _ = lengths_only
    learned = LearnedFK(lstm)
    assert not learned.takes_rates
    whole = np.concatenate(learned.predict(lengths), axis=-1)[0]
    for fast in (True, False):
        stepper = learned.stream(fast=fast)
        steps = np.stack([np.concatenate(stepper.step(L)) for L in lengths[0]])
        np.testing.assert_allclose(steps, whole, rtol=1e-4, atol=1e-6)
    hybrid = HybridFK(learned).predict(lengths)
    np.testing.assert_array_equal(hybrid[1], learned.predict(lengths)[1])  # no leg rates: its own rates stand
    first = HybridFK(learned).stream().step(lengths[0, 0])
    np.testing.assert_allclose(np.concatenate(first), np.concatenate([x[0, 0] for x in hybrid]), rtol=1e-4, atol=1e-6)


def test_rates_go_only_to_a_model_that_reads_them(lengths_only):
    lstm, mlp, (lengths, rates, accels), _ = lengths_only
    with pytest.raises(ValueError, match="reads the leg lengths alone"):
        LearnedFK(lstm).predict(lengths, rates, accels)
    with pytest.raises(ValueError, match="reads the leg lengths alone"):
        LearnedFK(lstm).stream().step(lengths[0, 0], rates[0, 0], accels[0, 0])
    with pytest.raises(ValueError, match="pass all three"):
        LearnedFK(mlp).predict(lengths)
    assert LearnedFK(mlp).predict(lengths, rates, accels)[0].shape == lengths.shape
