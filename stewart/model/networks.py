"""The networks (docs/spec.md, "Network and training"): a stacked LSTM (eq. 3-1 … 3-6) or a static MLP, with an
optional linear path beside either."""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn

from stewart.core.channels import N_CHANNELS
from stewart.model.specs import ACTIVATIONS, NetworkSpec


class LSTMRegressor(nn.Module):
    """Stacked LSTM over (B, T, 18) inputs and a linear head to 18 outputs at every step.

    With a learned initial state, a linear map of the first input gives every layer's (h, c): the
    first step already knows where the platform is, so the zero state's start-up transient goes.
    """

    name: ClassVar[str] = "lstm"  # its model.name

    def __init__(self, spec: NetworkSpec, n_inputs: int = N_CHANNELS, n_outputs: int = N_CHANNELS) -> None:
        super().__init__()
        dropout = spec.dropout if spec.num_layers > 1 else 0.0
        self.lstm = nn.LSTM(n_inputs, spec.hidden_size, spec.num_layers, batch_first=True, dropout=dropout)
        self.head = nn.Linear(spec.hidden_size, n_outputs)
        learned = spec.initial_state == "learned"
        self.initial = nn.Linear(n_inputs, 2 * spec.num_layers * spec.hidden_size) if learned else None

    def initial_state(self, first: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
        """(B, C) normalised first inputs -> (h0, c0), (layers, B, H) each; None: the zero state."""
        if self.initial is None:
            return None
        z = self.initial(first).reshape(-1, 2, self.lstm.num_layers, self.lstm.hidden_size)  # -1: traced batch
        # h = o ⊙ tanh(c) lies in (-1, 1) (eq. 3-6), so h0 is squashed into it; c is unbounded
        return torch.tanh(z[:, 0]).transpose(0, 1).contiguous(), z[:, 1].transpose(0, 1).contiguous()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, T, 18) normalised inputs -> (B, T, 18) normalised targets."""
        hidden, _ = self.lstm(x, self.initial_state(x[:, 0]))
        return self.head(hidden)


class MLPRegressor(nn.Module):
    """A static map applied at every step on its own: (B, T, 18) -> (B, T, 18), no memory of the past."""

    name: ClassVar[str] = "mlp"

    def __init__(self, spec: NetworkSpec, n_inputs: int = N_CHANNELS, n_outputs: int = N_CHANNELS) -> None:
        super().__init__()
        self.activation = spec.activation
        layers: list[nn.Module] = []
        width = n_inputs
        for _ in range(spec.num_layers):
            layers += [nn.Linear(width, spec.hidden_size), getattr(nn, ACTIVATIONS[spec.activation])()]
            if spec.dropout:
                layers.append(nn.Dropout(spec.dropout))
            width = spec.hidden_size
        self.body = nn.Sequential(*layers, nn.Linear(width, n_outputs))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class WithSkip(nn.Module):
    """`network(x) + A x + b`: the network learns only what a linear map of the inputs leaves over."""

    def __init__(self, network: nn.Module, n_inputs: int = N_CHANNELS, n_outputs: int = N_CHANNELS) -> None:
        super().__init__()
        self.network = network
        self.linear = nn.Linear(n_inputs, n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x) + self.linear(x)


NETWORK_MODULES: dict[str, type[nn.Module]] = {n.name: n for n in (LSTMRegressor, MLPRegressor)}  # by model.name


def split_skip(network: nn.Module) -> tuple[nn.Module, nn.Linear | None]:
    """The core network and its linear input-to-output path, if it has one."""
    return (network.network, network.linear) if isinstance(network, WithSkip) else (network, None)


def build_network(spec: NetworkSpec, n_inputs: int = N_CHANNELS) -> nn.Module:
    """The network `spec` names, reading `n_inputs` channels."""
    network = NETWORK_MODULES[spec.name](spec, n_inputs)
    return WithSkip(network, n_inputs) if spec.skip else network
