"""The LightningModule that trains a network on normalised sequences with eq. 3-8's weighted loss, and predicts
in physical units from its checkpoint alone."""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any

import lightning as L
import numpy as np
import torch

from stewart.core.channels import INPUT_SETS, INPUT_WIDTHS, N_CHANNELS, TARGET_GROUPS
from stewart.core.kinematics import PlatformSpec
from stewart.core.sensors import SensorSpec
from stewart.core.spec import check_choice
from stewart.data.normaliser import Normaliser
from stewart.model.networks import build_network
from stewart.model.specs import LossSpec, ModelSpec, NetworkSpec, OptimSpec


def weighted_loss(prediction: torch.Tensor, target: torch.Tensor, weights: LossSpec) -> dict[str, torch.Tensor]:
    """Eq. 3-8: ω_p MSE_p + ω_v MSE_v + ω_a MSE_a, in normalised space; returns the total and each group's MSE."""
    parts = {g: torch.mean((prediction[..., cols] - target[..., cols]) ** 2) for g, cols in TARGET_GROUPS.items()}
    parts["total"] = (
        weights.pose * parts["pose"]
        + weights.velocity * parts["velocity"]
        + weights.acceleration * parts["acceleration"]
    )
    return parts


def scheduled_adam(module: L.LightningModule, optim: OptimSpec) -> dict[str, Any]:
    """Lightning's optimiser config for `module`: Adam under `optim`'s step or cosine schedule."""
    adam = torch.optim.Adam(module.parameters(), lr=optim.lr, weight_decay=optim.weight_decay)
    if optim.schedule == "cosine":
        steps = max(1, int(module.trainer.estimated_stepping_batches))
        cosine = torch.optim.lr_scheduler.CosineAnnealingLR(adam, T_max=steps)
        return {"optimizer": adam, "lr_scheduler": {"scheduler": cosine, "interval": "step"}}
    step = torch.optim.lr_scheduler.StepLR(adam, step_size=optim.lr_decay_every, gamma=optim.lr_decay)
    return {"optimizer": adam, "lr_scheduler": {"scheduler": step, "interval": "epoch"}}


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
        spec: NetworkSpec,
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
        return scheduled_adam(self, self.optim)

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
