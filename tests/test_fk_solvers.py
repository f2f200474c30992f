"""FK solvers: the stepper equals the sequence prediction, the fast path equals torch, NR tracks exactly,
the hybrid is exact from a learned estimate, cold-start statistics are right, and the MLP trains."""

from dataclasses import replace

import mlflow
import numpy as np
import pytest

from stewart import benchmark, channels
from stewart.benchmark import TestSplit, latest_run, realtime_table
from stewart.data import build_dataset, split_indices
from stewart.fk import HybridFK, LearnedFK, NewtonFK, cold_start
from stewart.kinematics import leg_rates
from stewart.model import ForwardKinematicsModel
from stewart.settings import RunSpec, compose
from stewart.tracking import LoggerSpec
from stewart.train import train


@pytest.fixture(scope="module")
def smoke_dataset(tmp_path_factory):
    cfg = compose(["experiment=smoke", f"data.cache_dir={tmp_path_factory.mktemp('cache')}"])
    settings = RunSpec.from_config(cfg)
    return settings, build_dataset(settings.platform, settings.trajectory, settings.data, settings.seed)


def untrained(smoke_dataset, **model):
    settings, dataset = smoke_dataset
    spec = replace(settings.model, **model)
    return ForwardKinematicsModel.create(
        spec,
        settings.loss,
        settings.optim,
        dataset.input_normaliser,
        dataset.target_normaliser,
        settings.platform,
        settings.data.inputs,
        settings.sensor,
    )


def test_input_channels_are_checked(platform):
    stepper = NewtonFK(platform).stream()
    with pytest.raises(ValueError, match="NaN or inf"):
        stepper.step(np.full(6, np.nan), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match=r"\(\.\.\., 6\)"):
        NewtonFK(platform).stream().step(np.zeros(5), np.zeros(6), np.zeros(6))


@pytest.mark.parametrize(
    "model",
    [
        {"name": "lstm", "num_layers": 3, "hidden_size": 8},
        {"name": "lstm", "num_layers": 2, "hidden_size": 8, "skip": True},
        {"name": "lstm", "num_layers": 2, "hidden_size": 8, "initial_state": "learned"},
        {"name": "mlp", "num_layers": 2, "hidden_size": 16},
        {"name": "mlp", "num_layers": 3, "hidden_size": 16, "activation": "silu", "skip": True},
    ],
)
def test_streaming_steps_equal_the_sequence_prediction_and_torch(smoke_dataset, model):
    _, dataset = smoke_dataset
    learned = LearnedFK(untrained(smoke_dataset, **model))
    inputs, _ = dataset.fetch(dataset.splits["test"][:1])
    legs = (inputs[0, :, :6], inputs[0, :, 6:12], inputs[0, :, 12:])
    whole = np.concatenate(learned.predict(*(x[None] for x in legs)), axis=-1)[0]
    for fast in (True, False):
        stepper = learned.stream(fast=fast)
        steps = np.stack([np.concatenate(stepper.step(*(x[k] for x in legs))) for k in range(len(inputs[0]))])
        np.testing.assert_allclose(steps, whole, rtol=0, atol=1e-5 * np.abs(whole).max())


def test_a_learned_initial_state_is_a_function_of_the_first_input_and_restarts_on_reset(smoke_dataset):
    _, dataset = smoke_dataset
    model = untrained(smoke_dataset, name="lstm", num_layers=2, hidden_size=8, initial_state="learned")
    inputs, _ = dataset.fetch(dataset.splits["test"][:2])
    later = inputs.copy()
    later[:, 1:] = inputs[::-1, 1:]  # the same first step, then another trajectory's
    first = model.predict_physical(inputs)[:, 0]
    np.testing.assert_allclose(model.predict_physical(later)[:, 0], first, rtol=1e-6)
    zero = untrained(smoke_dataset, name="lstm", num_layers=2, hidden_size=8)
    zero.network.lstm.load_state_dict(model.network.lstm.state_dict())
    zero.network.head.load_state_dict(model.network.head.state_dict())
    assert np.abs(zero.predict_physical(inputs)[:, 0] - first).max() > 1e-3  # the state, not the input, differs
    stepper = LearnedFK(model).stream()
    legs = [channels.split(inputs[0, k]) for k in range(3)]
    run = [np.concatenate(stepper.step(*leg)) for leg in legs]
    stepper.reset()
    np.testing.assert_allclose(np.concatenate(stepper.step(*legs[0])), run[0], rtol=1e-12)


def test_newton_tracking_recovers_ground_truth(platform):
    t = np.arange(300)[:, None] * 0.02
    amplitude = np.array([0.1, 0.1, 0.1, *np.deg2rad([15.0] * 3)])
    w = 2 * np.pi * 0.07
    truth = platform.home_pose + amplitude * np.sin(w * t + np.arange(6))
    rate, accel = amplitude * w * np.cos(w * t + np.arange(6)), -amplitude * w**2 * np.sin(w * t + np.arange(6))
    legs = leg_rates(platform, truth, rate, accel)
    stepper = NewtonFK(platform, initial_pose=truth[0], tol=1e-12).stream()
    out = [stepper.step(*(x[k] for x in legs)) for k in range(len(truth))]
    for got, want in zip((np.stack([o[i] for o in out]) for i in range(3)), (truth, rate, accel), strict=True):
        assert np.abs(got - want).max() <= 1e-9


def test_newton_says_when_it_cannot_converge(platform):
    stepper = NewtonFK(platform).stream()
    with pytest.raises(ValueError, match="did not converge"):
        stepper.step(np.full(6, 0.01), np.zeros(6), np.zeros(6))
    assert not stepper.converged


def test_the_hybrid_is_exact_from_the_learned_estimate(tmp_path, smoke_dataset):
    store = [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]
    cfg = compose(["experiment=smoke", *store, f"data.cache_dir={tmp_path / 'cache'}"])
    train(cfg)
    run_id = mlflow.last_active_run().info.run_id
    learned = LearnedFK.load(run_id, LoggerSpec.from_config(cfg.logger))
    _, dataset = smoke_dataset
    inputs, targets = dataset.fetch(dataset.splits["test"][:1])
    hybrid = HybridFK(learned, tol=1e-10, max_iter=3).stream()
    steps, fallback = [], []
    for k in range(inputs.shape[1]):
        steps.append(hybrid.step(inputs[0, k, :6], inputs[0, k, 6:12], inputs[0, k, 12:]))
        fallback.append(hybrid.fallback)
    exact = ~np.array(fallback)
    assert exact.mean() >= 0.8  # a barely trained network: only its start-up transient is too far off
    pose = np.stack([s[0] for s in steps])
    assert np.abs(pose[exact] - targets[0, exact, :6]).max() <= 1e-8
    learned_pose = learned.predict(inputs[..., :6], inputs[..., 6:12], inputs[..., 12:])[0][0]
    assert np.abs(learned_pose - targets[0, :, :6]).max() > 1e-4  # the network alone is far from exact


def test_the_hybrid_falls_back_and_flags_it_when_nr_fails(smoke_dataset):
    learned = LearnedFK(untrained(smoke_dataset))
    stepper = HybridFK(learned, max_iter=1, tol=1e-14).stream()
    pose, _, _ = stepper.step(np.full(6, 2.2), np.zeros(6), np.zeros(6))
    assert stepper.fallback
    assert pose.shape == (6,)


def test_cold_start_statistics_on_a_case_with_a_known_answer(platform):
    home = platform.home_pose
    near = home + np.array([0.01, 0, 0, 0, 0, 0])
    # far below the base: NR from home converges to the mirror image above it, a wrong solution
    mirror = home * np.array([1, 1, -1, 1, 1, 1])
    stats = cold_start(platform, np.stack([near, near, mirror, home]), tol=1e-10)
    assert stats.samples == 4
    assert stats.converged_rate == 1.0
    assert stats.wrong_solution_rate == pytest.approx(0.25)


def test_the_mlp_baseline_trains_on_the_smoke_experiment(tmp_path):
    store = [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]
    metrics = train(compose(["experiment=smoke", "model=mlp", *store, f"data.cache_dir={tmp_path / 'cache'}"]))
    assert np.isfinite(metrics["test/rmse/x"])


def test_the_realtime_benchmark_measures_every_method(tmp_path, monkeypatch):
    store = [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]
    cache = f"data.cache_dir={tmp_path / 'cache'}"
    for model in ("lstm", "mlp"):
        train(compose(["experiment=smoke", f"model={model}", *store, cache]))
    best = ["experiment=smoke", "preset=best_lstm", "model.initial_state=learned", "data.n_trajectories=40"]
    train(compose([*best, *store, cache]))
    logger = LoggerSpec.from_config(compose(store).logger)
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
    assert TestSplit.held_out([*runs, best_lstm], logger).truth.shape[0] == len(unseen)
    table = realtime_table(*runs, logger, best_lstm)
    if benchmark.onnx_export is None:  # without the onnx extra: no onnxruntime rows, and the table says so
        assert len(table) == 6
        assert "not measured" in table.attrs["onnx"]
    else:
        assert len(table) == 8
        assert list(table["method"][6:]) == ["LSTM, onnxruntime step", "MLP (static), onnxruntime step"]
        accuracy = table.set_index("method")["position RMSE / Max after warm-up (mm)"]
        assert accuracy["MLP (static), onnxruntime step"] == accuracy["MLP (static), compiled step"]  # 3 figures
    assert table.loc[4, "method"] == "best LSTM, compiled step"
    assert "a learned initial state" in table.loc[4, "cold start"]
    assert table.loc[0, "initial value"] == "yes"
    assert (table["initial value"][1:] == "no").all()
    assert all(float(v) > 0 for v in table["median step (µs)"])
    # with no logger given, a run id is looked up in the composed config's store ($MLFLOW_TRACKING_URI here)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", logger.uri)
    assert LearnedFK.load(latest_run(logger, "params.model.name = 'mlp'")).model.spec.name == "mlp"


def test_nr_with_a_tuned_causal_filter_estimates_rates_from_encoder_lengths(platform):
    from stewart import channels
    from stewart.data import samples
    from stewart.fk import FilteredNewtonFK
    from stewart.sensors import EncoderSpec, backward_differences
    from stewart.trajectories import draw

    process = RunSpec.from_config(compose()).trajectory
    encoder = EncoderSpec(name="encoder", resolution_um=10.0, noise_um=0.5, rates="backward", window=3, order=2)

    def encoder_set(first, seed):
        params = draw(platform, process, 400, 0.02, 7, np.arange(first, first + 4)).parameters
        inputs, truth = samples(platform, process, params, 400, 0.02)
        return encoder.measure(channels.split(inputs), 0.02, np.random.default_rng(seed))[0], truth

    (val_lengths, val_truth), (lengths, truth) = encoder_set(0, 1), encoder_set(10, 2)
    tuned = FilteredNewtonFK.tuned(platform, 0.02, val_lengths, val_truth, (5, 15, 41))
    assert tuned.window == 15  # short windows pass the counts' noise, long ones lag
    pose, _, accel = tuned.track(lengths, truth[:, 0, :6])
    assert np.abs(pose - truth[..., :6]).max() < 1e-4  # NR on 10 µm counts: the pose to tens of µm
    differenced = backward_differences(pose, 0.02)[1]
    error, naive = (np.sqrt(np.mean((a[:, 25:] - truth[:, 25:, 12:]) ** 2)) for a in (accel, differenced))
    assert error < naive / 20
