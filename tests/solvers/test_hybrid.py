"""The hybrid: exact from the learned estimate, and the network's answer, flagged, where NR fails."""

import mlflow
import numpy as np

from stewart.config.compose import compose
from stewart.core import channels
from stewart.core.kinematics import inverse_kinematics
from stewart.solvers.hybrid import HybridFK
from stewart.solvers.learned import LearnedFK
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import train
from tests.solvers.conftest import untrained


def test_the_hybrid_is_exact_from_the_learned_estimate(tmp_path, smoke_dataset, live_store):
    cfg = compose(["experiment=smoke", *live_store, f"data.cache_dir={tmp_path / 'cache'}"])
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


def test_the_hybrid_falls_back_to_the_networks_answer_and_flags_it_when_nr_fails(smoke_dataset, platform):
    learned = LearnedFK(untrained(smoke_dataset))
    unreachable = (np.full(6, 2.2), np.zeros(6), np.zeros(6))
    stepper = HybridFK(learned, max_iter=1, tol=1e-14).stream()
    pose, _, _ = stepper.step(*unreachable)
    assert stepper.fallback
    network, _, _ = learned.stream().step(*unreachable)
    np.testing.assert_allclose(pose, network, rtol=1e-6, atol=1e-9)  # the network's estimate stands
    assert 1.5 < pose[2] < 2.5  # an estimate of the height, not a placeholder
    target = platform.home_pose + np.array([0.01, 0.0, 0.02, 0.0, 0.01, 0.0])
    solving = HybridFK(learned, max_iter=50).stream()
    refined, _, _ = solving.step(inverse_kinematics(platform, target), np.zeros(6), np.zeros(6))
    assert not solving.fallback  # NR converged from the estimate: the flag is down
    np.testing.assert_allclose(refined, target, atol=1e-8)


def test_a_hybrid_with_learned_rates_refines_the_pose_and_keeps_the_networks_rates(lengths_only):
    _, mlp, legs, truth = lengths_only
    learned = LearnedFK(mlp)
    network = learned.predict(*legs)
    exact = HybridFK(learned, max_iter=50).predict(*legs)
    kept = HybridFK(learned, max_iter=50, learned_rates=True).predict(*legs)
    np.testing.assert_allclose(exact[0], truth[..., channels.POSE], atol=1e-9)  # NR's pose of the lengths
    np.testing.assert_array_equal(kept[0], exact[0])
    np.testing.assert_array_equal(kept[1], network[1])
    np.testing.assert_array_equal(kept[2], network[2])
    assert not np.allclose(exact[1], network[1])  # the exact pose rates are another answer
    step = HybridFK(learned, max_iter=50, learned_rates=True).stream().step(*(x[0, 0] for x in legs))
    np.testing.assert_allclose(np.concatenate(step), np.concatenate([x[0, 0] for x in kept]), rtol=1e-4, atol=1e-6)
