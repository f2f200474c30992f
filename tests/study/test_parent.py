"""A study's parent run holds the study: its space and fixed overrides as params, the best value and the trials'
counts as metrics, the best trial and its run as tags, and the trials, the study's comparison table and Optuna's
figures as artifacts, brought up to date as each trial ends."""

import json

import mlflow
import optuna

from stewart.study import parent as parent_module
from stewart.study.parent import space_params
from stewart.study.spec import SweepSpec


def assert_the_parent_holds_the_study(study: optuna.Study, store_uri: str, points: int) -> None:
    """What a finished grid study of `points` points over model.hidden_size leaves on its parent run (the sweep
    tests run one, with two workers, and call this)."""
    mlflow.set_tracking_uri(store_uri)
    parent = mlflow.get_run(study.user_attrs["mlflow_parent_run_id"])
    assert json.loads(parent.data.params["space.model.hidden_size"]) == sorted(
        t.params["model.hidden_size"] for t in study.trials
    )
    assert parent.data.params["metric"] == "val/best_loss"
    metrics = parent.data.metrics
    counts = [metrics[f"study/trials_{state}"] for state in ("complete", "failed", "running")]
    assert counts == [points, 0, 0]
    best = study.best_trial
    assert metrics["study/best_value"] == best.value
    assert parent.data.tags["best_trial"] == str(best.number)
    assert parent.data.tags["best_run_id"] == best.user_attrs["mlflow_run_id"]
    history = mlflow.MlflowClient().get_metric_history(parent.info.run_id, "study/trials_complete")
    assert [m.value for m in sorted(history, key=lambda m: m.step)][-1] == points
    assert len(history) >= points  # a point as each trial ended, and at the end
    listed = {a.path for a in mlflow.MlflowClient().list_artifacts(parent.info.run_id, "study")}
    figures = {"study/optimization_history.png", "study/param_importances.png", "study/slice.png"}
    assert {"study/trials.csv", "study/table.md", "study/table.csv"} | figures <= listed
    table = mlflow.artifacts.load_text(f"runs:/{parent.info.run_id}/study/table.md")
    assert all(f"{study.study_name} #{t.number}: model.hidden_size=" in table for t in study.trials)


def test_the_parents_params_are_the_space_seeds_fixed_overrides_and_metric():
    spec = SweepSpec(study="tiny", sampler="grid", metric="val/best_loss", space={"model.hidden_size": [4, 6]},
                     seeds=(0, 1))  # fmt: skip
    params = space_params(spec)
    assert json.loads(params["space.model.hidden_size"]) == [4, 6]
    assert json.loads(params["seeds"]) == [0, 1]
    assert (params["overrides"], params["direction"], params["sampler"]) == ("none", "minimize", "grid")


def test_a_parent_that_cannot_take_the_update_costs_a_warning_not_the_study(tmp_path, monkeypatch, caplog):
    def broken(*_args, **_kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(parent_module, "record", broken)
    study = optuna.create_study(study_name="s")
    parent_module.update_parent(study, mlflow.MlflowClient(f"sqlite:///{tmp_path / 'unused.db'}"), "parent-id", None)
    assert "[s] the parent run parent-id was not updated: OSError: disk full" in caplog.text
