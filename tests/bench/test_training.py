"""The training benchmark times epochs on the CPU, and says when there is no GPU."""

import numpy as np
import torch

from stewart.bench.training import training_rows


def test_the_training_benchmark_times_epochs_on_the_cpu_and_says_when_there_is_no_gpu(tmp_path):
    rows = training_rows(["experiment=smoke", f"data.cache_dir={tmp_path}"], epochs=2)
    assert rows[0].measurement == "median epoch on the CPU"
    assert rows[0].value > 0
    assert rows[0].reference == "experiment=smoke, 2 epochs"
    if not torch.cuda.is_available():
        assert (rows[-1].reference, np.isnan(rows[-1].value)) == ("not measured: no GPU", True)
