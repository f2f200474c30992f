"""The training benchmark times epochs on the CPU with one thread and with every core, and says when there is no
GPU."""

import numpy as np
import torch

from stewart.bench import training
from stewart.bench.training import training_rows


def test_the_training_benchmark_times_epochs_on_one_and_every_core_and_says_when_there_is_no_gpu(tmp_path, monkeypatch):
    threads = []
    train = training.train
    monkeypatch.setattr(training, "usable_cores", lambda: 2)
    monkeypatch.setattr(training, "train", lambda cfg: threads.append(cfg.trainer.threads) or train(cfg))
    rows = training_rows(["experiment=smoke", f"data.cache_dir={tmp_path}", "eval.figures=false"], epochs=2)
    assert threads[:2] == [1, 2]
    assert [row.measurement for row in rows[:3]] == [
        "median epoch on the CPU, 1 thread",
        "median epoch on the CPU, 2 threads",
        "speed-up of 2 threads over 1",
    ]
    assert min(rows[0].value, rows[1].value) > 0
    assert rows[2].value == rows[0].value / rows[1].value
    assert rows[0].reference == "experiment=smoke, 2 epochs"
    if not torch.cuda.is_available():
        assert (rows[-1].reference, np.isnan(rows[-1].value)) == ("not measured: no GPU", True)
