"""The networks and their training module (docs/spec.md, "Network and training"): a stacked LSTM (eq. 3-1 … 3-6)
or a static MLP, eq. 3-8's weighted loss, Adam with a step or cosine schedule."""

from __future__ import annotations

import pickle
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
import mlflow
import numpy as np
import torch
from torch import nn

from stewart.channels import INPUT_SETS, INPUT_WIDTHS, N_CHANNELS, TARGET_GROUPS
from stewart.cli import one_line
from stewart.config import Spec, check_choice, check_integer, check_number
from stewart.data import Normaliser
from stewart.datastore import CorruptFileError
from stewart.kinematics import PlatformSpec
from stewart.sensors import SensorSpec
from stewart.tracking import LEGACY_VALUES, LoggerSpec, get_run, source_run

MODELS = ("lstm", "mlp")
INITIAL_STATES = ("zero", "learned")
SCHEDULES = ("step", "cosine")
ACTIVATIONS = {"tanh": nn.Tanh, "silu": nn.SiLU}


@dataclass
class ModelSpec(Spec):
    """The network (`model` config group, conf/model/): `name` lstm or mlp; `activation` is the mlp's choice,
    `initial_state` the LSTM's: zero (the paper's) or learned from each sequence's first input."""

    group: ClassVar[str] = "model"

    name: str
    num_layers: int
    hidden_size: int
    dropout: float
    activation: str
    skip: bool
    initial_state: str

    def check(self) -> None:
        check_choice("model.name", self.name, MODELS)
        check_choice("model.activation", self.activation, tuple(ACTIVATIONS))
        check_choice("model.initial_state", self.initial_state, INITIAL_STATES)
        if self.name == "lstm" and self.activation != "tanh":
            raise ValueError(f"model.activation: the LSTM's cell uses tanh, got {self.activation!r} (mlp only)")
        if self.name == "mlp" and self.initial_state != "zero":
            raise ValueError(f"model.initial_state: the MLP has no state, got {self.initial_state!r} (lstm only)")
        if not isinstance(self.skip, bool):
            raise ValueError(f"model.skip must be true or false, got {self.skip!r}")
        for key in ("num_layers", "hidden_size"):
            check_integer(f"model.{key}", getattr(self, key), 1)
        check_number("model.dropout", self.dropout, 0.0)
        if self.dropout >= 1.0:
            raise ValueError(f"model.dropout must be below 1, got {self.dropout!r}")


@dataclass
class LossSpec(Spec):
    """ω_p, ω_v, ω_a of eq. 3-8 and the scheme's name (`loss` config group, conf/loss/: Table 4's schemes)."""

    group: ClassVar[str] = "loss"

    name: str
    pose: float
    velocity: float
    acceleration: float

    def check(self) -> None:
        for key in ("pose", "velocity", "acceleration"):
            check_number(f"loss.{key}", getattr(self, key), 0.0)


@dataclass
class OptimSpec(Spec):
    """Adam and its learning-rate schedule (`optim` config group, conf/optim/adam.yaml): step or cosine."""

    group: ClassVar[str] = "optim"

    lr: float
    schedule: str
    lr_decay: float
    lr_decay_every: int
    weight_decay: float

    def check(self) -> None:
        check_number("optim.lr", self.lr, 0.0, strict=True)
        check_choice("optim.schedule", self.schedule, SCHEDULES)
        check_number("optim.lr_decay", self.lr_decay, 0.0, strict=True)
        check_number("optim.weight_decay", self.weight_decay, 0.0)
        check_integer("optim.lr_decay_every", self.lr_decay_every, 1)


class LSTMRegressor(nn.Module):
    """Stacked LSTM over (B, T, 18) inputs and a linear head to 18 outputs at every step.

    With a learned initial state, a linear map of the first input gives every layer's (h, c): the
    first step already knows where the platform is, so the zero state's start-up transient goes.
    """

    def __init__(self, spec: ModelSpec, n_inputs: int = N_CHANNELS, n_outputs: int = N_CHANNELS) -> None:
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

    def __init__(self, spec: ModelSpec, n_inputs: int = N_CHANNELS, n_outputs: int = N_CHANNELS) -> None:
        super().__init__()
        self.activation = spec.activation
        layers: list[nn.Module] = []
        width = n_inputs
        for _ in range(spec.num_layers):
            layers += [nn.Linear(width, spec.hidden_size), ACTIVATIONS[spec.activation]()]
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


def split_skip(network: nn.Module) -> tuple[nn.Module, nn.Linear | None]:
    """The core network and its linear input-to-output path, if it has one."""
    return (network.network, network.linear) if isinstance(network, WithSkip) else (network, None)


def build_network(spec: ModelSpec, n_inputs: int = N_CHANNELS) -> nn.Module:
    """The network `spec` names, reading `n_inputs` channels."""
    network = MLPRegressor(spec, n_inputs) if spec.name == "mlp" else LSTMRegressor(spec, n_inputs)
    return WithSkip(network, n_inputs) if spec.skip else network


def weighted_loss(prediction: torch.Tensor, target: torch.Tensor, weights: LossSpec) -> dict[str, torch.Tensor]:
    """Eq. 3-8: ω_p MSE_p + ω_v MSE_v + ω_a MSE_a, in normalised space; returns the total and each group's MSE."""
    parts = {g: torch.mean((prediction[..., cols] - target[..., cols]) ** 2) for g, cols in TARGET_GROUPS.items()}
    parts["total"] = (
        weights.pose * parts["pose"]
        + weights.velocity * parts["velocity"]
        + weights.acceleration * parts["acceleration"]
    )
    return parts


class ForwardKinematicsModel(L.LightningModule):
    """Trains a network on normalised sequences; its checkpoint alone predicts in physical units.

    The checkpoint's hyperparameters carry the model spec, the loss weights, the
    optimiser, both normalisers, the platform, the channels the network reads
    (`inputs`, a key of channels.INPUT_SETS) and the sensor model it was trained with.
    """

    def __init__(
        self,
        model: dict[str, Any],
        loss: dict[str, Any],
        optim: dict[str, Any],
        input_normaliser: dict[str, list[float]],
        target_normaliser: dict[str, list[float]],
        platform: dict[str, Any],
        inputs: str,
        sensor: dict[str, Any],
    ) -> None:
        super().__init__()
        self.save_hyperparameters(logger=False)
        self.spec = ModelSpec.from_config(model)
        self.weights = LossSpec.from_config(loss)
        self.optim = OptimSpec.from_config(optim)
        check_choice("inputs", inputs, tuple(INPUT_SETS))
        self.inputs = inputs
        self.served = INPUT_SETS[inputs]
        self.sensor = SensorSpec.from_config(sensor)
        self.network = build_network(self.spec, INPUT_WIDTHS[inputs])
        self.input_normaliser = Normaliser.from_dict(input_normaliser)
        self.target_normaliser = Normaliser.from_dict(target_normaliser)
        self.platform = PlatformSpec.from_config(platform)
        self._epoch_start = 0.0
        self._epoch_lr = self.optim.lr

    @classmethod
    def create(
        cls,
        spec: ModelSpec,
        weights: LossSpec,
        optim: OptimSpec,
        inputs: Normaliser,
        targets: Normaliser,
        platform: PlatformSpec,
        input_set: str,
        sensor: SensorSpec,
    ) -> ForwardKinematicsModel:
        """Build from typed configs, the fitted normalisers, the channels it reads and the sensor it trains with."""
        return cls(
            asdict(spec),
            asdict(weights),
            asdict(optim),
            inputs.to_dict(),
            targets.to_dict(),
            asdict(platform),
            input_set,
            asdict(sensor),
        )

    @property
    def n_inputs(self) -> int:
        """How many input channels the network reads: 18, or 6 for the lengths alone."""
        return INPUT_WIDTHS[self.inputs]

    @property
    def takes_rates(self) -> bool:
        """Whether the network reads leg rates and accelerations beside the lengths."""
        return self.n_inputs == N_CHANNELS

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x)

    def _step(self, batch: tuple[torch.Tensor, torch.Tensor], stage: str) -> torch.Tensor:
        inputs, targets = batch
        # targets shorter than the inputs are those of the last steps: the first ones only warm the state up
        prediction = self(inputs)[:, inputs.shape[1] - targets.shape[1] :]
        parts = weighted_loss(prediction, targets, self.weights)
        for name, value in parts.items():
            key = f"{stage}/loss" if name == "total" else f"{stage}/loss_{name}"
            self.log(key, value, on_epoch=True, on_step=False, batch_size=len(inputs), prog_bar=name == "total")
        return parts["total"]

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        self._step(batch, "val")

    def on_train_epoch_start(self) -> None:
        self._epoch_start = time.perf_counter()
        self._epoch_lr = self.trainer.optimizers[0].param_groups[0]["lr"]  # the rate this epoch trains at

    def on_train_epoch_end(self) -> None:
        self.log("epoch_time_s", time.perf_counter() - self._epoch_start, on_epoch=True)
        self.log("lr", self._epoch_lr, on_epoch=True)

    def configure_optimizers(self) -> dict[str, Any]:
        adam = torch.optim.Adam(self.parameters(), lr=self.optim.lr, weight_decay=self.optim.weight_decay)
        if self.optim.schedule == "cosine":
            steps = max(1, int(self.trainer.estimated_stepping_batches))
            cosine = torch.optim.lr_scheduler.CosineAnnealingLR(adam, T_max=steps)
            return {"optimizer": adam, "lr_scheduler": {"scheduler": cosine, "interval": "step"}}
        step = torch.optim.lr_scheduler.StepLR(adam, step_size=self.optim.lr_decay_every, gamma=self.optim.lr_decay)
        return {"optimizer": adam, "lr_scheduler": {"scheduler": step, "interval": "epoch"}}

    @torch.no_grad()
    def predict_physical(self, inputs: np.ndarray) -> np.ndarray:
        """Physical inputs (N, T, C) -> physical predictions (N, T, 18), float64. C is the network's own
        input width, or the 18 measured leg channels, of which it reads its own (`inputs`)."""
        self.eval()
        inputs = np.asarray(inputs, dtype=np.float64)
        if inputs.shape[-1] == N_CHANNELS:
            inputs = inputs[..., self.served]
        elif inputs.shape[-1] != self.n_inputs:
            raise ValueError(f"the network reads {self.n_inputs} or {N_CHANNELS} channels, got {inputs.shape[-1]}")
        x = torch.from_numpy(self.input_normaliser.transform(inputs).astype(np.float32))
        y = self(x.to(self.device)).cpu().numpy().astype(np.float64)
        return self.target_normaliser.inverse(y)


def is_checkpoint(reference: str) -> bool:
    """Whether `reference` names a checkpoint file (a .ckpt path, or any existing path) rather than a run id."""
    return Path(reference).suffix == ".ckpt" or Path(reference).exists()


def load_checkpoint(path: str | Path) -> ForwardKinematicsModel:
    """The model of a checkpoint file, on the CPU; hyperparameters it predates at their LEGACY_VALUES.
    CorruptFileError if the file is not a whole checkpoint of this project."""
    try:
        stored = torch.load(path, map_location="cpu", weights_only=False)["hyper_parameters"]
    except (RuntimeError, EOFError, OSError, KeyError, pickle.UnpicklingError) as error:
        raise CorruptFileError(f"{path} is not a readable checkpoint ({one_line(error)})") from error
    legacy = {"inputs": LEGACY_VALUES["data"]["inputs"], "sensor": LEGACY_VALUES["sensor"]}
    missing = {key: value for key, value in legacy.items() if key not in stored}
    model = LEGACY_VALUES["model"] | stored["model"]
    return ForwardKinematicsModel.load_from_checkpoint(path, map_location="cpu", model=model, **missing)


def load_model(reference: str, logger: LoggerSpec) -> ForwardKinematicsModel:
    """A model from a checkpoint path, or from the best checkpoint of an MLflow run id or of the source run of a
    registered model (``models:/stewart-fk@champion``, ``models:/stewart-fk/3``)."""
    path = Path(reference)
    if is_checkpoint(reference):
        if not path.is_file():
            raise FileNotFoundError(f"no checkpoint file {path}")
        return load_checkpoint(path)
    run_id = source_run(logger, reference)
    get_run(logger, run_id)
    return load_checkpoint(mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path="checkpoints/best.ckpt"))
