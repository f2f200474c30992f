"""The training benchmark: the median epoch time of an experiment on the CPU, with one thread and with every
usable core, and on a GPU when there is one (``stewart-benchmark training``).

The two CPU rows say whether a sweep should run its trials one after the other with every core each, or side
by side with one core each (``stewart-sweep --workers N`` gives each of N workers ``cores // N`` threads): a
training whose epoch hardly shrinks with more threads leaves the other cores idle.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence

import torch

from stewart.bench.table import Row
from stewart.config.compose import compose
from stewart.core.provenance import usable_cores
from stewart.training.train import train


def training_rows(overrides: Sequence[str], epochs: int) -> list[Row]:
    """The median epoch time (s) of `epochs` epochs of the composed experiment on the CPU with 1 thread and with
    every usable core (and their ratio), and on the GPU when there is one (else a row that says so); each a run
    in a throwaway MLflow store, the data cache the config's."""
    with tempfile.TemporaryDirectory() as tmp:
        store = [f"logger.tracking_uri=sqlite:///{tmp}/mlflow.db", f"logger.artifact_location={tmp}/artifacts"]
        budget = [f"trainer.max_epochs={epochs}", "trainer.max_steps=null", "trainer.progress_bar=false"]

        def median_epoch_s(*setting: str) -> tuple[float, str]:
            cfg = compose([*overrides, *store, *budget, *setting])
            # none for a filter fitted in closed form
            seconds = train(cfg).metrics.get("test/median_epoch_time_s", math.nan)
            return seconds, f"experiment={cfg.preset}, {epochs} epochs"

        cores = usable_cores()
        rows = []
        for threads in (1, cores) if cores > 1 else (1,):
            seconds, what = median_epoch_s("trainer.accelerator=cpu", f"trainer.threads={threads}")
            rows.append(Row(f"median epoch on the CPU, {threads} thread{'s' * (threads > 1)}", "s", seconds, what, ""))
        if cores > 1:
            speedup = rows[0].value / rows[1].value
            use = f"below {cores}: --workers {cores} sweeps more trials an hour"
            rows.append(Row(f"speed-up of {cores} threads over 1", "x", speedup, use, ""))
        if torch.cuda.is_available():
            seconds, what = median_epoch_s("trainer.accelerator=gpu")
            rows.append(Row(f"median epoch on the {torch.cuda.get_device_name(0)}", "s", seconds, what, ""))
        else:
            rows.append(Row("median epoch on a GPU", "s", math.nan, "not measured: no GPU", ""))
    return rows
