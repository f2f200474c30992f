"""Training a learned pose filter with Lightning: the loss is the mean square of the rate and acceleration errors,
each divided by its channel's spread over its own sequence, so the twelve channels, and slow and fast motion,
weigh alike (as the per-family ratios the filter is judged by do)."""

from __future__ import annotations

import time
from typing import Any

import lightning as L
import torch

from stewart.model.module import scheduled_adam
from stewart.model.pose_filters import GatedFIRBank, PoseLSTM
from stewart.model.rate_gate import MemoryGate, RecurrentGate, ranking_loss
from stewart.model.specs import OptimSpec


class FilterLearner(L.LightningModule):
    """`net` (a :class:`GatedFIRBank` on windows, or a :class:`PoseLSTM` or a recurrent rate gate on whole
    sequences, whose first `skip` steps only warm its state up) fitted to exact rates and accelerations (…, 12)
    by Adam under `optim`."""

    def __init__(
        self, net: GatedFIRBank | PoseLSTM | MemoryGate | RecurrentGate, optim: OptimSpec, skip: int = 0
    ) -> None:
        super().__init__()
        self.net, self.optim, self.skip = net, optim, skip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    def _step(self, batch: tuple[torch.Tensor, ...], stage: str) -> torch.Tensor:
        inputs, targets, scale = batch
        return self._loss(self(inputs), targets, scale, stage)

    def _loss(self, estimates: torch.Tensor, targets: torch.Tensor, scale: torch.Tensor, stage: str) -> torch.Tensor:
        error = (estimates - targets) / scale
        if error.dim() == 3:  # sequences: their first `skip` steps only warm the state up
            error = error[:, self.skip :]
        loss = error.square().mean()
        self.log(f"{stage}/loss", loss, on_epoch=True, on_step=False, batch_size=len(targets), prog_bar=True)
        return loss

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: tuple[torch.Tensor, torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        self._step(batch, "val")

    def on_train_epoch_start(self) -> None:
        self._epoch_start = time.perf_counter()

    def on_train_epoch_end(self) -> None:
        self.log("epoch_time_s", time.perf_counter() - self._epoch_start, on_epoch=True)

    def configure_optimizers(self) -> dict[str, Any]:
        return scheduled_adam(self, self.optim)


class GateLearner(FilterLearner):
    """A rate gate trained as :class:`FilterLearner` trains a filter, on batches that also hold each step's
    trajectory's member ranks (B, K, 2, 6); for the first `rank_fraction` of its optimiser steps the loss adds
    :func:`ranking_loss` at `temperature` (logged as ``train/rank_loss``), so every member is weighed by how
    good it is before the mean square alone decides."""

    def __init__(
        self, net: MemoryGate | RecurrentGate, optim: OptimSpec, skip: int, rank_fraction: float, temperature: float
    ) -> None:
        super().__init__(net, optim, skip)
        self.rank_fraction, self.temperature = rank_fraction, temperature
        self._rank_until = 0

    def on_train_start(self) -> None:
        self._rank_until = self.rank_fraction * self.trainer.estimated_stepping_batches

    def _step(self, batch: tuple[torch.Tensor, ...], stage: str) -> torch.Tensor:
        inputs, targets, scale, ranks = batch
        estimates, log_weights = self.net.weighted(inputs)
        loss = self._loss(estimates, targets, scale, stage)
        if stage != "train" or self.global_step >= self._rank_until:
            return loss
        if log_weights.dim() == 5:  # sequences: the ranks hold for every step after the warm-up
            log_weights, ranks = log_weights[:, self.skip :], ranks[:, None]
        rank = ranking_loss(log_weights, ranks, self.temperature)
        self.log("train/rank_loss", rank, on_epoch=True, on_step=False, batch_size=len(targets))
        return loss + rank
