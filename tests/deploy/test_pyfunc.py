"""The MLflow model: each run logs its network as a pyfunc from code, with its dataset; old models still load."""

import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.channels import INPUT_NAMES, TARGET_NAMES
from stewart.data.dataset import build_dataset
from stewart.deploy.pyfunc import MODEL_CODE, predict_frame
from stewart.model.checkpoints import load_checkpoint
from stewart.solvers.learned import LearnedFK
from stewart.tracking.store import experiment_id


def test_a_run_logs_its_model_with_a_signature_and_its_dataset_with_fingerprint_and_splits(trained):
    store, logger, run_id = trained
    (model,) = mlflow.search_logged_models(
        experiment_ids=[experiment_id(logger)], filter_string=f"source_run_id = '{run_id}'", output_format="list"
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
        predict_frame(model.unwrap_python_model().fk, frame)


def test_a_model_is_logged_from_code_not_as_a_pickled_class(trained):
    _, _, run_id = trained
    flavor = mlflow.models.get_model_info(f"runs:/{run_id}/model").flavors["python_function"]
    assert flavor["loader_module"] == "mlflow.pyfunc.loaders.code_model"
    assert Path(flavor["model_code_path"]).name == MODEL_CODE.name
    assert "python_model" not in flavor  # no pickle of a class to break when the class moves


LEGACY = Path(__file__).parent / "data" / "model_logged_at_9f0d575"  # logged by stewart at 9f0d575, a pickle


def test_a_model_logged_before_models_from_code_still_loads_and_predicts():
    assert (LEGACY / "python_model.pkl").exists()
    model = mlflow.pyfunc.load_model(str(LEGACY))
    example = pd.read_json(LEGACY / "input_example.json", orient="split")
    served = model.predict(example)
    fk = LearnedFK(load_checkpoint(LEGACY / "artifacts" / "best.ckpt"))
    expected = np.concatenate(fk.predict(*np.split(example.to_numpy()[None], 3, axis=-1)), axis=-1)[0]
    np.testing.assert_allclose(served.to_numpy(), expected, rtol=1e-6, atol=1e-9)
