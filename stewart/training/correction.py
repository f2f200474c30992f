"""The rate estimator's nonlinear correction, trained on its own once the gate is (step 3 of
:mod:`stewart.training.rate_gate`).

The gate trains on a few thousand batches of gate steps; the correction, a small MLP over a second of poses,
needs tens of thousands to learn point-to-point's move starts and stops. So it trains apart, over what the
stream gives it: the bare estimator's gated rate and acceleration at every step of the training split (a noise
draw of its own), with the offsets of the last C poses from the newest, for ``model.correction_steps`` Adam
steps, each error divided by SG's RMSE of its channel on its trajectory's family, as the gate's are.
"""

from __future__ import annotations

from collections.abc import Sequence

import lightning as L
import mlflow
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback
from torch.utils.data import BatchSampler, DataLoader, RandomSampler

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.rate_gate import RateGate
from stewart.core.spec import check_integer
from stewart.core.window_filter import windows
from stewart.model.rate_gate import Correction
from stewart.training.filter_data import RATES, WindowBatches

CORRECTION_BATCH = 256  # steps a batch, each DOF a row of the correction's MLP
LOG_EVERY = 500  # steps: how often its loss goes into the run (correction/loss)
MOMENT_STRIDE = 5  # every 5th step's inputs enter the standardisation: as many as the gate's


class CorrectionBatches(WindowBatches):
    """:class:`WindowBatches` of the correction's window, each position with the bare estimator's gated rate and
    acceleration at its newest pose (B, 12) first and the older poses' offsets (B, 6, C - 1) after."""

    def __init__(
        self, poses: np.ndarray, gated: np.ndarray, targets: np.ndarray, scale: np.ndarray, window: int
    ) -> None:
        super().__init__(poses, targets, scale, window)
        self.gated = torch.from_numpy(gated).float()

    def __getitem__(self, positions: list[int]) -> tuple[torch.Tensor, ...]:
        offsets, targets, scale = super().__getitem__(positions)
        return self.gated[self.locate(positions)], offsets[..., :-1], targets, scale


class CorrectionLearner(L.LightningModule):
    """Trains `correction` alone: the mean square of its errors over their scale, Adam at `lr` on a one-cycle
    schedule over `steps`."""

    def __init__(self, correction: Correction, lr: float, steps: int) -> None:
        super().__init__()
        self.correction, self.lr, self.steps = correction, lr, steps

    def training_step(self, batch: tuple[torch.Tensor, ...], batch_idx: int) -> torch.Tensor:
        gated, offsets, targets, scale = batch
        error = (self.correction(gated, offsets, torch.ones(len(gated))) - targets) / scale
        return error.square().mean()

    def configure_optimizers(self) -> dict[str, object]:
        optimizer = torch.optim.Adam(self.correction.parameters(), lr=self.lr)
        schedule = torch.optim.lr_scheduler.OneCycleLR(optimizer, self.lr, total_steps=self.steps)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}


class LogLoss(Callback):
    """The training loss into MLflow run `run_id` every LOG_EVERY steps, and at the last (correction/loss)."""

    def __init__(self, run_id: str) -> None:
        self.run_id, self.client = run_id, mlflow.tracking.MlflowClient()

    def on_train_batch_end(self, trainer: L.Trainer, module: L.LightningModule, outputs: object, *_: object) -> None:
        step = trainer.global_step
        if step % LOG_EVERY == 0 or step == trainer.max_steps:
            self.client.log_metric(self.run_id, "correction/loss", float(outputs["loss"]), step=step)


def correction_moments(poses: np.ndarray, truth: np.ndarray, window: int, first: int) -> tuple[np.ndarray, ...]:
    """Mean and spread (6, window + 1) of the correction's inputs, each DOF's pose offsets (from pose sequences
    (N, T, 6), from step `first` on) and its exact rate and acceleration (N, T, 18) for the gated ones: the
    correction's standardisation."""
    steps = np.arange(max(first, window - 1), poses.shape[1], MOMENT_STRIDE)
    offsets = windows(poses, window)[:, steps - window + 1, :, :-1].reshape(-1, 6, window - 1)  # the older poses'
    rates = np.stack([truth[:, steps][..., channels.RATE], truth[:, steps][..., channels.ACCELERATION]], axis=-1)
    rates = rates.reshape(-1, 6, 2)
    mean = np.concatenate([offsets.mean(axis=0), rates.mean(axis=0)], axis=-1)
    std = np.concatenate([offsets.std(axis=0), rates.std(axis=0)], axis=-1) + 1e-9
    return mean, std


def blank_correction(spec: RunSpec) -> dict[str, np.ndarray]:
    """The arrays of a correction of the configured size that changes nothing ({} for none); ValueError if it
    would train for no step."""
    window = spec.model.correction_window
    if not window:
        return {}
    check_integer("model.correction_steps", spec.model.correction_steps, 1)
    ones = np.ones((6, window + 1))
    return Correction(window, spec.model.correction_hidden, 0 * ones, ones, np.ones((2, 6))).arrays()


def train_correction(
    spec: RunSpec,
    bare: RateGate,
    poses: np.ndarray,
    truth: np.ndarray,
    scale: np.ndarray,
    first: int,
    callbacks: Sequence[Callback] = (),
) -> Correction:
    """The correction ``model.correction_window`` and ``model.correction_hidden`` ask for, trained for
    ``model.correction_steps`` on pose sequences (N, T, 6) through the `bare` estimator, their exact targets
    (N, T, 18) and each sequence's SG scale (N, 12), standardised from step `first` on; its outputs in units of
    that scale averaged over the sequences; `callbacks` join the trainer's (:class:`LogLoss`, say)."""
    model = spec.model
    window, steps = model.correction_window, model.correction_steps
    moments = correction_moments(poses[::4], truth[::4], window, first)
    correction = Correction(window, model.correction_hidden, *moments, scale.mean(axis=0).reshape(2, 6))
    gated = np.concatenate(bare.apply(poses), axis=-1)
    batches = CorrectionBatches(poses, gated, truth[..., RATES], scale, window)
    order = RandomSampler(batches, generator=torch.Generator().manual_seed(spec.seed))
    loader = DataLoader(batches, sampler=BatchSampler(order, CORRECTION_BATCH, drop_last=True), batch_size=None)
    trainer = L.Trainer(
        max_steps=steps,
        max_epochs=-1,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=list(callbacks),
        deterministic=True,
    )
    trainer.fit(CorrectionLearner(correction, spec.optim.lr, steps), loader)
    return correction
