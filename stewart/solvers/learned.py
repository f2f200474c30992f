"""A trained network as a forward-kinematics solver, and its steppers (compiled and eager).

Every solver takes leg lengths, rates and accelerations (m, m/s, m/s²) and returns pose,
pose rate and pose acceleration, the three target groups of :mod:`stewart.core.channels`.
``predict`` works on whole sequences (N, T, 6); ``stream()`` returns a stepper
whose ``step(L, dL, ddL)`` solves ONE time step, (6,) each, carrying its state.
A network trained on the lengths alone (``data.inputs=lengths``) takes only
``predict(L)`` and ``step(L)``; giving it rates is an error.
"""

from __future__ import annotations

import numpy as np
import torch

from stewart.config.compose import compose
from stewart.core import channels
from stewart.core._jit import fk as jit
from stewart.core._jit.numba import compiled
from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec, as_rows, leg_inputs
from stewart.core.sensors import SensorSpec
from stewart.model.checkpoints import load_model
from stewart.model.module import ForwardKinematicsModel
from stewart.model.networks import LSTMRegressor, MLPRegressor, split_skip
from stewart.tracking.spec import LoggerSpec


def _model_inputs(
    model: ForwardKinematicsModel, lengths: np.ndarray, rates: np.ndarray | None, accels: np.ndarray | None
) -> np.ndarray:
    """The channels `model` reads (…, 6) or (…, 18), validated: rates and accelerations go only to a model
    that reads them, and such a model needs both."""
    given = rates is not None, accels is not None
    if not model.takes_rates:
        if any(given):
            raise ValueError(
                "this model reads the leg lengths alone (data.inputs=lengths): pass no length_rates or length_accels"
            )
        rows, lead = as_rows(("lengths", lengths))
        return rows[0].reshape(*lead, channels.N_LEGS)
    if not all(given):
        raise ValueError(
            f"this model reads leg lengths, rates and accelerations (data.inputs={model.inputs}): pass all three"
        )
    return leg_inputs(lengths, rates, accels)  # type: ignore[arg-type]


class LearnedFK:
    """A trained network (LSTM or MLP) as a forward-kinematics solver; no initial value needed.

    `sensor` is the sensor model it was trained with: an encoder's ``rates_of`` gives the leg rates an
    18-channel model expects from measured lengths; `takes_rates` says whether it reads them at all.
    """

    def __init__(self, model: ForwardKinematicsModel) -> None:
        self.model = model.eval()
        self.platform: PlatformSpec = model.platform
        self.sensor: SensorSpec = model.sensor
        self.takes_rates = model.takes_rates

    @classmethod
    def load(cls, reference: str, logger: LoggerSpec | None = None) -> LearnedFK:
        """From an MLflow run id (its best checkpoint), a registry URI (``models:/stewart-fk@champion``: the best
        checkpoint of the version's source run) or a checkpoint path.

        Runs and models are looked up in `logger`'s store; None: the composed config's (conf/logger/).
        """
        return cls(load_model(reference, logger or LoggerSpec.from_config(compose().logger)))

    def predict(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        """Whole sequences (N, T, 6) each, from the initial state -> pose, rate, acceleration (N, T, 6) each.
        Rates and accelerations only for a model that reads them (`takes_rates`)."""
        return channels.split(
            self.model.predict_physical(_model_inputs(self.model, lengths, length_rates, length_accels))
        )

    def stream(self, fast: bool = True) -> FastStepper | TorchStepper:
        """A stepper from the initial state (zero or learned): compiled over the weights (`fast`), or eager torch."""
        return FastStepper(self.model) if fast else TorchStepper(self.model)


class TorchStepper:
    """One step at a time through the torch modules themselves, on the model's device: the eager baseline."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        self.model = model
        self.network, self.skip = split_skip(model.network)
        self.state: tuple[torch.Tensor, torch.Tensor] | None = None
        device = model.device
        self.in_scale, self.in_shift = (torch.from_numpy(a).float().to(device) for a in model.input_normaliser.affine())
        self.out_scale, self.out_shift = (
            torch.from_numpy(a).float().to(device) for a in model.target_normaliser.inverse_affine()
        )

    @torch.no_grad()
    def step(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        x = _model_inputs(self.model, lengths, length_rates, length_accels)
        x = torch.from_numpy(x).float().to(self.in_scale.device)
        x = (x * self.in_scale + self.in_shift).reshape(1, 1, self.model.n_inputs)
        if isinstance(self.network, LSTMRegressor):
            state = self.network.initial_state(x[:, 0]) if self.state is None else self.state
            hidden, self.state = self.network.lstm(x, state)
            y = self.network.head(hidden)
        else:
            y = self.network(x)
        if self.skip is not None:
            y = y + self.skip(x)
        y = y.reshape(channels.N_CHANNELS) * self.out_scale + self.out_shift
        return channels.split(y.double().cpu().numpy())


class FastStepper:
    """One step at a time in one compiled call over the trained weights (float64), with the LSTM state."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        self.model = model
        network, skip = split_skip(model.network)
        width = channels.N_CHANNELS
        units = jit.Affine(*model.input_normaliser.affine(), *model.target_normaliser.inverse_affine())
        self.y, self.xn = np.empty(width), np.empty(model.n_inputs)
        skip_w = np.zeros((width, model.n_inputs)) if skip is None else _numpy(skip.weight)
        skip_b = np.zeros(width) if skip is None else _numpy(skip.bias)
        if isinstance(network, LSTMRegressor):
            self._lstm = True
            lstm = network.lstm
            n, hidden = lstm.num_layers, lstm.hidden_size
            widths = [lstm.input_size] + [hidden] * (n - 1)
            w_ih = np.zeros((n, 4 * hidden, max(widths)))
            w_hh, bias = np.empty((n, 4 * hidden, hidden)), np.empty((n, 4 * hidden))
            for layer in range(n):
                w_ih[layer, :, : widths[layer]] = _numpy(getattr(lstm, f"weight_ih_l{layer}"))
                w_hh[layer] = _numpy(getattr(lstm, f"weight_hh_l{layer}"))
                bias[layer] = _numpy(getattr(lstm, f"bias_ih_l{layer}")) + _numpy(getattr(lstm, f"bias_hh_l{layer}"))
            weights = jit.LSTMWeights(w_ih, w_hh, bias, np.array(widths, dtype=np.int64))
            head = jit.Head(_numpy(network.head.weight), _numpy(network.head.bias), skip_w, skip_b)
            self.h, self.c = np.zeros((n, hidden)), np.zeros((n, hidden))
            self._args = (units, weights, head, self.h, self.c, np.empty(4 * hidden), self.xn, self.y)
            learned = network.initial
            self.initial = None if learned is None else (_numpy(learned.weight), _numpy(learned.bias))
            self.fresh = True
            kernel = jit.lstm_step
        elif isinstance(network, MLPRegressor):
            self._lstm = False
            linears = [m for m in network.body if isinstance(m, torch.nn.Linear)]
            hidden_layers, last = linears[:-1], linears[-1]
            widths = [m.in_features for m in hidden_layers]
            hidden = hidden_layers[0].out_features
            stacked = np.zeros((len(hidden_layers), hidden, max(widths)))
            biases = np.empty((len(hidden_layers), hidden))
            for k, layer in enumerate(hidden_layers):
                stacked[k, :, : widths[k]] = _numpy(layer.weight)
                biases[k] = _numpy(layer.bias)
            weights = jit.MLPWeights(stacked, biases, np.array(widths, dtype=np.int64), network.activation == "silu")
            head = jit.Head(_numpy(last.weight), _numpy(last.bias), skip_w, skip_b)
            self._args = (units, weights, head, np.empty(max(hidden, width)), np.empty(hidden), self.xn, self.y)
            kernel = jit.mlp_step
        else:
            raise TypeError(f"no fast path for {type(network).__name__}")
        self._in = np.empty(model.n_inputs)
        self._step = compiled(kernel, self._in, *self._args)
        self.in_scale, self.in_shift = units.in_scale, units.in_shift

    def reset(self) -> None:
        """Back to the initial state of a new sequence: zero, or the learned one from its first input."""
        if self._lstm:
            self.h[:] = 0.0
            self.c[:] = 0.0
            self.fresh = True

    def _start(self, x: np.ndarray) -> None:
        """The learned initial state from the first input (once a sequence: numpy is fast enough)."""
        weight, bias = self.initial  # type: ignore[misc]
        z = (weight @ (x * self.in_scale + self.in_shift) + bias).reshape(2, *self.h.shape)
        self.h[:] = np.tanh(z[0])  # as LSTMRegressor.initial_state
        self.c[:] = z[1]

    def step(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        x = _model_inputs(self.model, lengths, length_rates, length_accels)
        if x.shape != (self.model.n_inputs,):
            raise ValueError(f"a step takes (6,) arrays, got inputs of shape {x.shape}")
        x = np.ascontiguousarray(x, dtype=np.float64)
        if self._lstm:
            if self.fresh and self.initial is not None:
                self._start(x)
            self.fresh = False
        self._step(x, *self._args)
        return channels.split(self.y.copy())


def _numpy(parameter: torch.Tensor) -> np.ndarray:
    return parameter.detach().cpu().double().numpy()
