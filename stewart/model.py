"""The networks and their training module (PAPER.md §3.3): a stacked LSTM, eq. 3-8's weighted loss, Adam, StepLR."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import lightning as L
import numpy as np
import torch
from torch import nn

from stewart.config import GroupConfig, check_integer, check_number
from stewart.data import Normaliser
from stewart.kinematics import Platform
from stewart.metrics import GROUPS

MODELS = ("lstm", "mlp")
SCHEDULES = ("step", "cosine")
ACTIVATIONS = {"tanh": nn.Tanh, "silu": nn.SiLU}


@dataclass(frozen=True)
class ModelSpec(GroupConfig):
    """The network (`model` config group)."""

    group: ClassVar[str] = "model"

    name: str = "lstm"  # lstm: the paper's; mlp: a static per-step baseline (refs. 23-25)
    num_layers: int = 3  # Table 2 (for mlp: hidden layers)
    hidden_size: int = 32  # Table 2
    dropout: float = 0.0  # between layers; the paper uses none
    activation: str = "tanh"  # mlp only: tanh or silu
    skip: bool = False  # add a linear map of the inputs to the outputs (FK is close to linear near home)

    def __post_init__(self) -> None:
        if self.name not in MODELS:
            raise ValueError(f"model.name must be one of {MODELS}, got {self.name!r}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"model.activation must be one of {tuple(ACTIVATIONS)}, got {self.activation!r}")
        if not isinstance(self.skip, bool):
            raise ValueError(f"model.skip must be true or false, got {self.skip!r}")
        for key in ("num_layers", "hidden_size"):
            check_integer(f"model.{key}", getattr(self, key), 1)
        check_number("model.dropout", self.dropout, 0.0)
        if self.dropout >= 1.0:
            raise ValueError(f"model.dropout must be below 1, got {self.dropout!r}")


@dataclass(frozen=True)
class LossWeights(GroupConfig):
    """ω_p, ω_v, ω_a of eq. 3-8 (`loss` config group); the default is Table 4's scheme B."""

    group: ClassVar[str] = "loss"

    name: str = "B"
    pose: float = 1.0
    velocity: float = 0.3
    acceleration: float = 0.05

    def __post_init__(self) -> None:
        for key in ("pose", "velocity", "acceleration"):
            check_number(f"loss.{key}", getattr(self, key), 0.0)


@dataclass(frozen=True)
class OptimSpec(GroupConfig):
    """Adam and its step schedule (`optim` config group)."""

    group: ClassVar[str] = "optim"

    lr: float = 0.005  # Table 2: initial learning rate
    schedule: str = "step"  # step: Table 2's; cosine: from lr to 0 over all training steps
    lr_decay: float = 0.2  # Table 2: factor …
    lr_decay_every: int = 100  # … every 100 epochs
    weight_decay: float = 0.0

    def __post_init__(self) -> None:
        check_number("optim.lr", self.lr, 0.0, strict=True)
        if self.schedule not in SCHEDULES:
            raise ValueError(f"optim.schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        check_number("optim.lr_decay", self.lr_decay, 0.0, strict=True)
        check_number("optim.weight_decay", self.weight_decay, 0.0)
        check_integer("optim.lr_decay_every", self.lr_decay_every, 1)


class LSTMRegressor(nn.Module):
    """Stacked LSTM over (B, T, 18) inputs and a linear head to 18 outputs at every step."""

    def __init__(self, spec: ModelSpec, n_inputs: int = 18, n_outputs: int = 18) -> None:
        super().__init__()
        dropout = spec.dropout if spec.num_layers > 1 else 0.0
        self.lstm = nn.LSTM(n_inputs, spec.hidden_size, spec.num_layers, batch_first=True, dropout=dropout)
        self.head = nn.Linear(spec.hidden_size, n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, T, 18) normalised inputs -> (B, T, 18) normalised targets."""
        hidden, _ = self.lstm(x)
        return self.head(hidden)


class MLPRegressor(nn.Module):
    """A static map applied at every step on its own: (B, T, 18) -> (B, T, 18), no memory of the past."""

    def __init__(self, spec: ModelSpec, n_inputs: int = 18, n_outputs: int = 18) -> None:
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

    def __init__(self, network: nn.Module, n_inputs: int = 18, n_outputs: int = 18) -> None:
        super().__init__()
        self.network = network
        self.linear = nn.Linear(n_inputs, n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x) + self.linear(x)


def build_network(spec: ModelSpec) -> nn.Module:
    """The network `spec` names."""
    network = MLPRegressor(spec) if spec.name == "mlp" else LSTMRegressor(spec)
    return WithSkip(network) if spec.skip else network


def weighted_loss(prediction: torch.Tensor, target: torch.Tensor, weights: LossWeights) -> dict[str, torch.Tensor]:
    """Eq. 3-8: ω_p MSE_p + ω_v MSE_v + ω_a MSE_a, in normalised space; returns the total and each group's MSE."""
    parts = {group: torch.mean((prediction[..., cols] - target[..., cols]) ** 2) for group, cols in GROUPS.items()}
    parts["total"] = (
        weights.pose * parts["pose"]
        + weights.velocity * parts["velocity"]
        + weights.acceleration * parts["acceleration"]
    )
    return parts


class ForwardKinematicsModel(L.LightningModule):
    """Trains a network on normalised sequences; its checkpoint alone predicts in physical units.

    The checkpoint's hyperparameters carry the model spec, the loss weights, the
    optimiser, both normalisers and the platform.
    """

    def __init__(
        self,
        model: dict[str, Any],
        loss: dict[str, Any],
        optim: dict[str, Any],
        input_normaliser: dict[str, list[float]],
        target_normaliser: dict[str, list[float]],
        platform: dict[str, Any],
    ) -> None:
        super().__init__()
        self.save_hyperparameters(logger=False)
        self.spec = ModelSpec(**model)
        self.weights = LossWeights(**loss)
        self.optim = OptimSpec(**optim)
        self.network = build_network(self.spec)
        self.input_normaliser = Normaliser.from_dict(input_normaliser)
        self.target_normaliser = Normaliser.from_dict(target_normaliser)
        self.platform = Platform(**{k: tuple(v) if isinstance(v, list) else v for k, v in platform.items()})
        self._epoch_start = 0.0
        self._epoch_lr = self.optim.lr

    @classmethod
    def create(
        cls,
        spec: ModelSpec,
        weights: LossWeights,
        optim: OptimSpec,
        inputs: Normaliser,
        targets: Normaliser,
        platform: Platform,
    ) -> ForwardKinematicsModel:
        """Build from typed configs and the fitted normalisers."""
        return cls(asdict(spec), asdict(weights), asdict(optim), inputs.to_dict(), targets.to_dict(), asdict(platform))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x)

    def _step(self, batch: tuple[torch.Tensor, torch.Tensor], stage: str) -> torch.Tensor:
        inputs, targets = batch
        parts = weighted_loss(self(inputs), targets, self.weights)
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
        """Physical inputs (N, T, 18) -> physical predictions (N, T, 18), float64."""
        self.eval()
        x = torch.from_numpy(self.input_normaliser.transform(np.asarray(inputs, dtype=np.float64)).astype(np.float32))
        y = self(x.to(self.device)).cpu().numpy().astype(np.float64)
        return self.target_normaliser.inverse(y)
