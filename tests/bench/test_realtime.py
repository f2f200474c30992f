"""The real-time benchmark measures every FK method on trajectories none of the models saw."""

import numpy as np
import pytest

from stewart.bench import realtime as benchmark
from stewart.bench.realtime import HeldOutSplit, realtime_table
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.window_filter import FIRFilter
from stewart.data.spec import split_indices
from stewart.solvers.learned import LearnedFK
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.tracking.queries import latest_run
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import train


def test_the_realtime_benchmark_measures_every_method(tmp_path, monkeypatch, live_store):
    cache = f"data.cache_dir={tmp_path / 'cache'}"
    for model in ("lstm", "mlp"):
        train(compose(["experiment=smoke", f"model={model}", *live_store, cache]))
    best = ["experiment=smoke", "preset=best_lstm", "model.initial_state=learned", "data.n_trajectories=40"]
    train(compose([*best, *live_store, cache]))
    logger = LoggerSpec.from_config(compose(live_store).logger)
    with pytest.raises(LookupError, match="no finished run"):
        latest_run(logger, "params.model.name = 'gru'")
    runs = [
        latest_run(logger, f"params.model.name = '{m}' and params.data.n_trajectories = '12'") for m in ("lstm", "mlp")
    ]
    best_lstm = latest_run(logger, "tags.experiment_preset = 'best_lstm'")
    # the 40-trajectory run's test split, less what the 12-trajectory runs trained or validated on
    seen = split_indices(12, (0.7, 0.15, 0.15), 0)
    unseen = np.setdiff1d(split_indices(40, (0.7, 0.15, 0.15), 0)["test"], np.concatenate([seen["train"], seen["val"]]))
    assert 0 < len(unseen) < 6
    assert HeldOutSplit.held_out([*runs, best_lstm], logger).truth.shape[0] == len(unseen)
    spec = RunSpec.from_config(compose(["experiment=smoke"]))
    fir = FIRFilter(spec.data.dt, 5, 3, rate_weights=np.zeros((6, 9)), accel_weights=np.zeros((6, 9)))
    saved = LearnedFilterFK(spec.platform, fir).save(tmp_path / "filter.npz")
    table = realtime_table(*runs, logger, best_lstm, str(saved))
    newton = table.loc[0, "position RMSE / Max after warm-up (mm)"]
    filtered = table[table["method"].str.startswith("NR + learned filter (fir, W = 9)")]
    assert (filtered["position RMSE / Max after warm-up (mm)"] == newton).all()  # NR's pose
    shipped = table[table["method"].str.startswith("NR + shipped rate estimator (10 µm)")]
    assert (shipped["position RMSE / Max after warm-up (mm)"] == newton).all()  # NR's pose too
    if benchmark.onnx_export is None:  # without the onnx extra: no onnxruntime rows, and the table says so
        assert len(table) == 8
        assert len(shipped) == 1
        assert "not measured" in table.attrs["onnx"]
    else:
        assert len(table) == 12
        assert list(shipped["method"]) == [
            "NR + shipped rate estimator (10 µm), step",
            "NR + shipped rate estimator (10 µm), onnxruntime filter step",
        ]
        assert list(table["method"][6:8]) == ["LSTM, onnxruntime step", "MLP (static), onnxruntime step"]
        assert list(filtered["method"]) == [
            "NR + learned filter (fir, W = 9), step",
            "NR + learned filter (fir, W = 9), onnxruntime filter step",
        ]
        accuracy = table.set_index("method")["position RMSE / Max after warm-up (mm)"]
        assert accuracy["MLP (static), onnxruntime step"] == accuracy["MLP (static), compiled step"]  # 3 figures
    assert table.loc[4, "method"] == "best LSTM, compiled step"
    assert "a learned initial state" in table.loc[4, "cold start"]
    assert table.loc[0, "initial value"] == "yes"
    learned = ~table["method"].str.startswith(("NR + learned filter", "NR + shipped rate estimator"))
    assert (table["initial value"][1:][learned[1:]] == "no").all()
    assert (filtered["initial value"] == "yes").all()  # NR tracks from the previous pose
    assert (shipped["initial value"] == "yes").all()
    assert all(float(v) > 0 for v in table["median step (µs)"])
    # with no logger given, a run id is looked up in the composed config's store ($MLFLOW_TRACKING_URI here)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", logger.uri)
    assert LearnedFK.load(latest_run(logger, "params.model.name = 'mlp'")).model.spec.name == "mlp"
