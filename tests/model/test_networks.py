"""The networks: shapes in and out, what a linear skip adds, the LSTM's initial state."""

import pytest
import torch

from stewart.config.compose import compose
from stewart.model.networks import LSTMRegressor, MLPRegressor, WithSkip, build_network, split_skip
from stewart.model.specs import ModelSpec


def spec(*overrides: str) -> ModelSpec:
    return ModelSpec.from_config(compose(list(overrides)).model)


@pytest.mark.parametrize(("overrides", "kind"), [((), LSTMRegressor), (("model=mlp",), MLPRegressor)])
def test_each_network_maps_every_step_to_eighteen_targets(overrides, kind):
    network = build_network(spec(*overrides), n_inputs=6)
    assert isinstance(network, kind)
    assert network(torch.zeros(3, 7, 6)).shape == (3, 7, 18)


def test_a_skip_adds_a_linear_map_of_the_inputs_to_the_network():
    network = build_network(spec("model=mlp", "model.skip=true"))
    core, linear = split_skip(network)
    assert isinstance(network, WithSkip)
    assert isinstance(core, MLPRegressor)
    x = torch.randn(2, 4, 18)
    torch.testing.assert_close(network(x), core(x) + linear(x))
    assert split_skip(core) == (core, None)


def test_an_mlp_step_sees_no_other_step():
    network = build_network(spec("model=mlp")).eval()
    x = torch.randn(1, 5, 18)
    changed = x.clone()
    changed[0, 0] += 1.0
    torch.testing.assert_close(network(x)[0, 1:], network(changed)[0, 1:])


def test_the_zero_initial_state_is_none_and_a_learned_one_depends_on_the_first_input():
    assert build_network(spec()).initial_state(torch.zeros(2, 18)) is None
    learned = build_network(spec("model.initial_state=learned"))
    h0, c0 = learned.initial_state(torch.randn(2, 18))
    assert h0.shape == c0.shape == (3, 2, 32)  # (layers, batch, hidden) of the paper's 3 × 32
    assert h0.abs().max() < 1  # h = o ⊙ tanh(c) lies in (-1, 1)
    assert not torch.allclose(h0[:, 0], h0[:, 1])
