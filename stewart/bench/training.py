"""The training benchmark: the median epoch time of an experiment, on the CPU and on a GPU when there is one
(``stewart-benchmark training``)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence

import torch

from stewart.bench.table import Row
from stewart.config.compose import compose
from stewart.training.train import train


def training_rows(overrides: Sequence[str], epochs: int) -> list[Row]:
    """The median epoch time of `epochs` epochs of the composed experiment, on the CPU and on the GPU when there
    is one (else a row that says so), each a run in a throwaway MLflow store; the data cache is the config's."""
    with tempfile.TemporaryDirectory() as tmp:
        store = [f"logger.tracking_uri=sqlite:///{tmp}/mlflow.db", f"logger.artifact_location={tmp}/artifacts"]
        budget = [f"trainer.max_epochs={epochs}", "trainer.max_steps=null", "trainer.progress_bar=false"]
        rows = []
        for accelerator in ("cpu", "gpu") if torch.cuda.is_available() else ("cpu",):
            cfg = compose([*overrides, *store, *budget, f"trainer.accelerator={accelerator}"])
            metrics = train(cfg)
            what = f"experiment={cfg.preset}, {epochs} epochs"
            device = "CPU" if accelerator == "cpu" else torch.cuda.get_device_name(0)
            rows.append(Row(f"median epoch on the {device}", "s", metrics["test/median_epoch_time_s"], what, ""))
    if not torch.cuda.is_available():
        rows.append(Row("median epoch on a GPU", "s", math.nan, "not measured: no GPU", ""))
    return rows
