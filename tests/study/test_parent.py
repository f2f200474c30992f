"""A study's parent run holds the study: its space and fixed overrides as params, the best value and the trials'
counts as metrics, the best trial and its run as tags, and the trials, the study's comparison table and Optuna's
figures as artifacts, brought up to date as each trial ends."""

import json

import mlflow
import optuna

from stewart.reporting.study_tables import study_table
from stewart.study.parent import space_params
from stewart.study.sweep import run_sweep
from tests.study.test_sweep import tiny_grid


def test_the_parent_run_of_a_finished_study_holds_its_space_counts_best_trial_table_and_figures(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, overrides=["data.n_steps=40"])
    study = run_sweep(spec, storage, extra=store, table=study_table)
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    parent = mlflow.get_run(study.user_attrs["mlflow_parent_run_id"])
    assert parent.data.params["space.model.hidden_size"] == "[4, 6]"
    assert parent.data.params["overrides"] == "data.n_steps=40"
    assert parent.data.params["metric"] == "val/best_loss"
    metrics = parent.data.metrics
    counts = [metrics[f"study/trials_{state}"] for state in ("complete", "failed", "running")]
    assert counts == [2, 0, 0]
    best = study.best_trial
    assert metrics["study/best_value"] == best.value
    assert parent.data.tags["best_trial"] == str(best.number)
    assert parent.data.tags["best_run_id"] == best.user_attrs["mlflow_run_id"]
    history = mlflow.MlflowClient().get_metric_history(parent.info.run_id, "study/trials_complete")
    assert [m.value for m in sorted(history, key=lambda m: m.step)][-1] == 2
    assert len(history) >= 2  # a point as each trial ended, and at the end
    listed = {a.path for a in mlflow.MlflowClient().list_artifacts(parent.info.run_id, "study")}
    figures = {"study/optimization_history.png", "study/param_importances.png", "study/slice.png"}
    assert {"study/trials.csv", "study/table.md", "study/table.csv"} | figures <= listed
    table = mlflow.artifacts.load_text(f"runs:/{parent.info.run_id}/study/table.md")
    assert all(f"tiny #{t.number}: model.hidden_size=" in table for t in study.trials)


def test_the_parents_params_are_the_space_seeds_fixed_overrides_and_metric(tmp_path):
    spec = tiny_grid(tmp_path, seeds=[0, 1])
    params = space_params(spec)
    assert json.loads(params["space.model.hidden_size"]) == [4, 6]
    assert json.loads(params["seeds"]) == [0, 1]
    assert (params["overrides"], params["direction"], params["sampler"]) == ("none", "minimize", "grid")


def test_a_study_whose_parent_cannot_take_the_update_still_finishes(tmp_path, store, monkeypatch, caplog):
    from stewart.study import parent as parent_module

    def broken(*_args, **_kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(parent_module, "summary", broken)
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    study = run_sweep(tiny_grid(tmp_path, overrides=["data.n_steps=40"]), storage, extra=store, max_trials=1)
    assert len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))) == 1
    assert "was not updated: OSError: disk full" in caplog.text
