"""MLflow-native models: each run logs its network as a pyfunc with its dataset; the registry names versions."""

import json
import os
import subprocess
import sys

import mlflow
import numpy as np
import pandas as pd
import pytest
from hydra.core.global_hydra import GlobalHydra

from stewart import registry
from stewart.channels import INPUT_NAMES, TARGET_NAMES
from stewart.data import build_dataset
from stewart.fk import LearnedFK
from stewart.settings import RunSpec, compose
from stewart.tracking import LoggerSpec, source_run
from stewart.train import train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A smoke run in a fresh store: (overrides, logger, run id)."""
    root = tmp_path_factory.mktemp("registry")
    store = [
        "experiment=smoke",
        f"logger.tracking_uri=sqlite:///{root / 'mlflow.db'}",
        f"logger.artifact_location={root / 'artifacts'}",
        f"data.cache_dir={root / 'cache'}",
    ]
    train(compose(store))
    return store, LoggerSpec.from_config(compose(store).logger), mlflow.last_active_run().info.run_id


def test_a_run_logs_its_model_with_a_signature_and_its_dataset_with_fingerprint_and_splits(trained):
    store, logger, run_id = trained
    (model,) = mlflow.search_logged_models(
        experiment_ids=[logger.experiment_id()], filter_string=f"source_run_id = '{run_id}'", output_format="list"
    )
    assert model.name == "model"
    info = mlflow.models.get_model_info(f"runs:/{run_id}/model")
    assert [c.name for c in info.signature.inputs] == list(INPUT_NAMES)
    assert [c.name for c in info.signature.outputs] == list(TARGET_NAMES)
    spec = RunSpec.from_config(compose(store))
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    (logged,) = mlflow.MlflowClient().get_run(run_id).inputs.dataset_inputs
    assert logged.dataset.digest == dataset.fingerprint
    assert json.loads(json.loads(logged.dataset.source)["tags"]["seed"]) == spec.seed
    sizes = {t.key: t.value for t in logged.tags}
    assert [sizes[f"{s}_trajectories"] for s in ("train", "val", "test")] == ["8", "2", "2"]
    experiment = mlflow.MlflowClient().get_experiment(model.experiment_id)
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"  # the UI's model-training view


def test_the_pyfunc_predicts_in_a_fresh_process_what_the_learned_solver_predicts(trained, tmp_path):
    _, logger, run_id = trained
    rng = np.random.default_rng(0)
    lengths = 1.0 + 0.01 * rng.standard_normal((1, 30, 6))
    rates, accels = 0.01 * rng.standard_normal((2, 1, 30, 6))
    frame = pd.DataFrame(np.concatenate([lengths, rates, accels], axis=-1)[0], columns=list(INPUT_NAMES))
    frame.to_csv(tmp_path / "inputs.csv", index=False)
    script = (
        "import sys, mlflow, pandas as pd\n"
        "model = mlflow.pyfunc.load_model(sys.argv[1])\n"
        "model.predict(pd.read_csv(sys.argv[2])).to_csv(sys.argv[3], index=False)\n"
    )
    environment = os.environ | {"MLFLOW_TRACKING_URI": logger.uri}
    uri = f"runs:/{run_id}/model"
    subprocess.run(
        [sys.executable, "-c", script, uri, tmp_path / "inputs.csv", tmp_path / "out.csv"],
        env=environment, check=True, timeout=120, capture_output=True,
    )  # fmt: skip
    served = pd.read_csv(tmp_path / "out.csv")
    assert list(served.columns) == list(TARGET_NAMES)
    expected = np.concatenate(LearnedFK.load(run_id, logger).predict(lengths, rates, accels), axis=-1)[0]
    np.testing.assert_allclose(served.to_numpy(), expected, rtol=1e-6, atol=1e-9)


def test_the_pyfunc_names_missing_channels_and_non_finite_rows(trained):
    _, _, run_id = trained
    model = mlflow.pyfunc.load_model(f"runs:/{run_id}/model")
    frame = pd.DataFrame(np.ones((3, 18)), columns=list(INPUT_NAMES))
    with pytest.raises(Exception, match="dL1"):
        model.predict(frame.drop(columns=["dL1"]))
    frame.iloc[2, 4] = np.nan
    with pytest.raises(ValueError, match="row 2"):
        registry.predict_frame(model.unwrap_python_model().fk, frame)


def test_registering_moves_the_alias_to_each_new_version_and_loads_by_registry_uri(trained, capsys, monkeypatch):
    store, logger, run_id = trained
    first = registry.register(logger, run_id, "stewart-fk", "champion")
    monkeypatch.setattr(sys, "argv", ["stewart-register", f"run={run_id}", "alias=candidate", *store[1:2]])
    try:
        registry.main()
    finally:
        GlobalHydra.instance().clear()
    assert "version 2: models:/stewart-fk@candidate" in capsys.readouterr().out
    client = mlflow.MlflowClient(logger.uri)
    assert str(client.get_model_version_by_alias("stewart-fk", "champion").version) == str(first.version) == "1"
    assert source_run(logger, "models:/stewart-fk@candidate") == source_run(logger, "models:/stewart-fk/1") == run_id
    x = 1.0 + np.zeros((1, 5, 6))
    by_uri = LearnedFK.load("models:/stewart-fk@champion", logger).predict(x, 0 * x, 0 * x)
    np.testing.assert_array_equal(by_uri[0], LearnedFK.load(run_id, logger).predict(x, 0 * x, 0 * x)[0])


def test_a_missing_registered_model_or_a_run_without_a_model_is_named(trained):
    _, logger, _ = trained
    with pytest.raises(LookupError, match="no registered model models:/nowhere@champion"):
        source_run(logger, "models:/nowhere@champion")
    bare = mlflow.MlflowClient(logger.uri).create_run(logger.experiment_id()).info.run_id
    with pytest.raises(LookupError, match=f"run {bare} has no MLflow model"):
        registry.register(logger, bare, "stewart-fk", None)
