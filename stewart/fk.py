"""Forward-kinematics solvers behind one small interface: learned, Newton-Raphson, and the hybrid of both.

Each takes leg lengths, rates and accelerations (m, m/s, m/s²) and returns pose,
pose rate and pose acceleration, the three target groups of :mod:`stewart.channels`.
``predict`` works on whole sequences (N, T, 6); ``stream()`` returns a stepper
whose ``step(L, dL, ddL)`` solves ONE time step, (6,) each, carrying its state.
A network trained on the lengths alone (``data.inputs=lengths``) takes only
``predict(L)`` and ``step(L)``; giving it rates is an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from stewart import _fk_jit as jit
from stewart import channels
from stewart.kinematics import (
    NR_MAX_ITER,
    NR_TOL,
    FKResult,
    PlatformSpec,
    as_rows,
    forward_kinematics,
    inverse_kinematics,
    pose_rates,
)
from stewart.model import ForwardKinematicsModel, LSTMRegressor, MLPRegressor, load_model, split_skip
from stewart.sensors import SensorSpec, causal_savgol
from stewart.settings import compose
from stewart.tracking import LoggerSpec

Triple = tuple[np.ndarray, np.ndarray, np.ndarray]


def _inputs(lengths: np.ndarray, rates: np.ndarray, accels: np.ndarray) -> np.ndarray:
    """The 18 input channels (…, 18) from three (…, 6) leg arrays, validated as the kinematics functions do."""
    rows, lead = as_rows(("lengths", lengths), ("length_rates", rates), ("length_accels", accels))
    return channels.join(*rows).reshape(*lead, channels.N_CHANNELS)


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
    return _inputs(lengths, rates, accels)  # type: ignore[arg-type]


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
    ) -> Triple:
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
    ) -> Triple:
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
        self.in_scale, self.in_shift = model.input_normaliser.affine()
        self.out_scale, self.out_shift = model.target_normaliser.inverse_affine()
        width = channels.N_CHANNELS
        self.y, self.xn = np.empty(width), np.empty(model.n_inputs)
        self.skip_w = np.zeros((width, model.n_inputs)) if skip is None else _numpy(skip.weight)
        self.skip_b = np.zeros(width) if skip is None else _numpy(skip.bias)
        if isinstance(network, LSTMRegressor):
            self._lstm = True
            lstm = network.lstm
            n, hidden = lstm.num_layers, lstm.hidden_size
            widths = [lstm.input_size] + [hidden] * (n - 1)
            self.w_ih = np.zeros((n, 4 * hidden, max(widths)))
            self.w_hh = np.empty((n, 4 * hidden, hidden))
            self.bias = np.empty((n, 4 * hidden))
            for layer in range(n):
                self.w_ih[layer, :, : widths[layer]] = _numpy(getattr(lstm, f"weight_ih_l{layer}"))
                self.w_hh[layer] = _numpy(getattr(lstm, f"weight_hh_l{layer}"))
                self.bias[layer] = _numpy(getattr(lstm, f"bias_ih_l{layer}")) + _numpy(
                    getattr(lstm, f"bias_hh_l{layer}")
                )
            self.widths = np.array(widths, dtype=np.int64)
            self.head_w, self.head_b = _numpy(network.head.weight), _numpy(network.head.bias)
            self.h, self.c = np.zeros((n, hidden)), np.zeros((n, hidden))
            self.gates = np.empty(4 * hidden)
            learned = network.initial
            self.initial = None if learned is None else (_numpy(learned.weight), _numpy(learned.bias))
            self.fresh = True
        elif isinstance(network, MLPRegressor):
            self._lstm = False
            linears = [m for m in network.body if isinstance(m, torch.nn.Linear)]
            hidden_layers, head = linears[:-1], linears[-1]
            widths = [m.in_features for m in hidden_layers]
            hidden = hidden_layers[0].out_features
            self.weights = np.zeros((len(hidden_layers), hidden, max(widths)))
            self.biases = np.empty((len(hidden_layers), hidden))
            for k, layer in enumerate(hidden_layers):
                self.weights[k, :, : widths[k]] = _numpy(layer.weight)
                self.biases[k] = _numpy(layer.bias)
            self.widths = np.array(widths, dtype=np.int64)
            self.silu = network.activation == "silu"
            self.head_w, self.head_b = _numpy(head.weight), _numpy(head.bias)
            self.a, self.b = np.empty(max(hidden, width)), np.empty(hidden)
        else:
            raise TypeError(f"no fast path for {type(network).__name__}")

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
    ) -> Triple:
        x = _model_inputs(self.model, lengths, length_rates, length_accels)
        if x.shape != (self.model.n_inputs,):
            raise ValueError(f"a step takes (6,) arrays, got inputs of shape {x.shape}")
        if self._lstm:
            if self.fresh and self.initial is not None:
                self._start(x)
            self.fresh = False
            jit.lstm_step(
                x, self.in_scale, self.in_shift, self.w_ih, self.w_hh, self.bias, self.widths,
                self.head_w, self.head_b, self.skip_w, self.skip_b, self.out_scale, self.out_shift,
                self.h, self.c, self.gates, self.xn, self.y,
            )  # fmt: skip
        else:
            jit.mlp_step(
                x, self.in_scale, self.in_shift, self.weights, self.biases, self.widths, self.silu,
                self.head_w, self.head_b, self.skip_w, self.skip_b, self.out_scale, self.out_shift,
                self.a, self.b, self.xn, self.y,
            )  # fmt: skip
        return channels.split(self.y.copy())


def _numpy(parameter: torch.Tensor) -> np.ndarray:
    return parameter.detach().cpu().double().numpy()


@dataclass
class NewtonFK:
    """Newton-Raphson tracking (Table 10's set-up): each step starts from the previous pose; exact rates.

    `initial_pose` (6,), or (N, 6) for :meth:`track`, is needed, as for any NR; home if not given.
    """

    platform: PlatformSpec
    initial_pose: np.ndarray | None = None
    tol: float = NR_TOL
    max_iter: int = NR_MAX_ITER

    def _start(self) -> np.ndarray:
        return self.platform.home_pose if self.initial_pose is None else np.asarray(self.initial_pose, dtype=float)

    def stream(self) -> NewtonStepper:
        return NewtonStepper(self.platform, self._start().copy(), self.tol, self.max_iter)

    def track(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> Triple:
        """Whole sequences (N, T, 6) each: every trajectory tracked step by step from its own previous solution,
        the first step from `initial_pose`; exact rates. Returns pose, rate, acceleration (N, T, 6) each.

        A step where NR does not converge keeps its last iterate, and the next step starts from it.
        """
        legs = _inputs(lengths, length_rates, length_accels)
        if legs.ndim != 3:
            raise ValueError(f"track takes (N, T, 6) sequences, got inputs of shape {legs.shape}")
        lengths, length_rates, length_accels = channels.split(legs)
        pose = self.poses(lengths)
        return (pose, *pose_rates(self.platform, pose, length_rates, length_accels))

    def poses(self, lengths: np.ndarray) -> np.ndarray:
        """Poses (N, T, 6) of length sequences (N, T, 6), each step from the previous solution, the first from
        `initial_pose`. A step where NR does not converge keeps its last iterate."""
        return self.solve(lengths)[0]

    def solve(
        self, lengths: np.ndarray, progress: Callable[[int], None] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`poses`, and where NR converged (N, T); `progress`, if given, is called with each step done."""
        lengths = np.asarray(lengths, dtype=np.float64)
        pose = np.empty_like(lengths)
        converged = np.empty(lengths.shape[:2], dtype=bool)
        previous = np.broadcast_to(self._start(), pose[:, 0].shape)
        for k in range(pose.shape[1]):
            result = forward_kinematics(self.platform, lengths[:, k], previous, self.tol, self.max_iter)
            previous = pose[:, k] = result.pose
            converged[:, k] = result.converged
            if progress is not None:
                progress(1)
        return pose, converged


@dataclass
class FilteredNewtonFK:
    """The estimator a control engineer writes for measured lengths alone: NR tracking of the lengths, and
    pose rate and acceleration from a causal Savitzky-Golay filter (degree `order`, last `window` samples
    at `dt` s) on NR's poses."""

    platform: PlatformSpec
    dt: float
    window: int
    order: int = 2

    def track(self, lengths: np.ndarray, initial_pose: np.ndarray) -> Triple:
        """Length sequences (N, T, 6), NR's first step from `initial_pose` (N, 6) -> pose, rate, acceleration
        (N, T, 6) each, causally."""
        pose = NewtonFK(self.platform, initial_pose=initial_pose).poses(lengths)
        return (pose, *causal_savgol(pose, self.dt, self.window, self.order))

    @classmethod
    def tuned(
        cls,
        platform: PlatformSpec,
        dt: float,
        lengths: np.ndarray,
        truth: np.ndarray,
        windows: Sequence[int],
        orders: Sequence[int] = (2,),
        skip: int = 0,
    ) -> FilteredNewtonFK:
        """The filter whose (order, window), among `orders` × `windows` (window > order), gives the lowest
        acceleration RMSE against `truth` (N, T, 18) on validation `lengths` (N, T, 6), NR starting from the
        true first poses, leaving out the first `skip` steps (the rates' warm-up, say)."""
        pose = NewtonFK(platform, initial_pose=truth[:, 0, channels.POSE]).poses(lengths)
        accel = truth[:, skip:, channels.ACCELERATION]

        def error(choice: tuple[int, int]) -> float:
            order, window = choice
            return float(np.mean((causal_savgol(pose, dt, window, order)[1][:, skip:] - accel) ** 2))

        order, window = min(((o, w) for o in orders for w in windows if w > o), key=error)
        return cls(platform, dt, window, order)


@dataclass
class NewtonStepper:
    """State: the last pose. ``converged`` and ``iterations`` describe the last step."""

    platform: PlatformSpec
    pose: np.ndarray
    tol: float
    max_iter: int
    converged: bool = True
    iterations: int = 0

    def step(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> Triple:
        result = forward_kinematics(self.platform, lengths, self.pose, self.tol, self.max_iter)
        self.converged, self.iterations = bool(result.converged), int(result.iterations)
        self.pose = result.pose
        if not self.converged:
            raise ValueError(f"Newton-Raphson did not converge (residual {float(result.residual):.3g} m)")
        rate, accel = pose_rates(self.platform, self.pose, length_rates, length_accels)
        return self.pose.copy(), rate, accel


@dataclass
class HybridFK:
    """The learned estimate seeds a few Newton-Raphson iterations, then exact rates: no initial value, exact.

    The pose rates are the exact ones of the refined pose and the leg rates, unless `learned_rates`: leg
    rates estimated from measured lengths make "exact" pose rates no better than their estimate, and the
    network's own rates may be better. A model on the lengths alone is given no leg rates, so its own rates
    stand. If NR does not converge within `max_iter`, the step falls back to the learned estimate and
    ``fallback`` says so.
    """

    learned: LearnedFK
    tol: float = 1e-9
    max_iter: int = 3
    learned_rates: bool = False

    def stream(self) -> HybridStepper:
        stepper = self.learned.stream(fast=True)
        return HybridStepper(self.learned.platform, stepper, self.tol, self.max_iter, self.learned_rates)

    def refine(self, lengths: np.ndarray, estimate: np.ndarray) -> FKResult:
        """NR from the learned pose `estimate` (…, 6) towards `lengths` (…, 6), at most `max_iter` iterations."""
        return forward_kinematics(self.learned.platform, lengths, estimate, self.tol, self.max_iter)

    def predict(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Triple:
        """Whole sequences (N, T, 6) each: the learned estimate refined by NR, with exact rates where NR
        converged and the learned answer where it did not (as the stepper's fallback)."""
        return self.solve(lengths, length_rates, length_accels)[0]

    def solve(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> tuple[Triple, np.ndarray]:
        """:meth:`predict`, and where NR converged (N, T): elsewhere the step fell back to the learned answer."""
        learned = self.learned.predict(lengths, length_rates, length_accels)
        result = self.refine(lengths, learned[0])
        ok = result.converged[..., None]
        pose = np.where(ok, result.pose, learned[0])
        rate, accel = _rates(self.learned.platform, pose, length_rates, length_accels, learned, self.learned_rates)
        return (pose, np.where(ok, rate, learned[1]), np.where(ok, accel, learned[2])), result.converged


def _rates(
    platform: PlatformSpec,
    pose: np.ndarray,
    rates: np.ndarray | None,
    accels: np.ndarray | None,
    learned: Triple,
    keep: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The exact pose rates of `pose` and the leg rates, or (`keep`, or without leg rates) the `learned`
    estimate's."""
    if keep or rates is None or accels is None:
        return learned[1], learned[2]
    return pose_rates(platform, pose, rates, accels)


@dataclass
class HybridStepper:
    """State: the learned stepper's. ``fallback`` and ``iterations`` describe the last step."""

    platform: PlatformSpec
    learned: FastStepper
    tol: float
    max_iter: int
    learned_rates: bool
    fallback: bool = False
    iterations: int = 0

    def step(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Triple:
        estimate = self.learned.step(lengths, length_rates, length_accels)
        result = forward_kinematics(self.platform, lengths, estimate[0], self.tol, self.max_iter)
        self.iterations = int(result.iterations)
        self.fallback = not bool(result.converged)
        if self.fallback:
            return estimate
        return result.pose, *_rates(
            self.platform, result.pose, length_rates, length_accels, estimate, self.learned_rates
        )


@dataclass(frozen=True)
class ColdStart:
    """Newton-Raphson started from home on each sample: how often, how fast, and how often wrongly it converges."""

    samples: int
    converged_rate: float
    mean_iterations: float  # over converged samples
    wrong_solution_rate: float  # converged, but to a pose other than the true one (error > `wrong_above`)


def cold_start(
    platform: PlatformSpec,
    poses: np.ndarray,
    tol: float = NR_TOL,
    max_iter: int = NR_MAX_ITER,
    wrong_above: float = 1e-4,
) -> ColdStart:
    """Cold-start statistics of NR from the home pose on true poses (n, 6): it needs no tracking history."""
    result = forward_kinematics(platform, inverse_kinematics(platform, poses), platform.home_pose, tol, max_iter)
    converged = result.converged
    wrong = converged & (np.abs(result.pose - poses).max(axis=-1) > wrong_above)
    n = len(poses)
    return ColdStart(
        samples=n,
        converged_rate=float(converged.mean()),
        mean_iterations=float(result.iterations[converged].mean()) if converged.any() else math.nan,
        wrong_solution_rate=float(wrong.mean()),
    )
