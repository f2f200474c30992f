"""A training run's name says what it is: its preset and model, the overrides that make it differ, its seed; not
where it is stored or how it runs."""

import mlflow

from stewart.config.compose import compose
from stewart.tracking.names import run_name, sweep_name
from stewart.training.train import train
from tests.conftest import NO_FIGURES, logged_runs


def test_a_name_is_preset_model_the_overrides_that_matter_and_seed():
    overrides = ["experiment=paper", "loss=D", "seed=2", "logger.tracking_uri=sqlite:///x.db", "trainer.threads=1"]
    assert run_name("paper", "lstm", 2, overrides) == "paper·lstm loss=D s2"
    launcher = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "data.cache_dir=/tmp/c", "+model.extra=1"]
    assert run_name("smoke", "mlp", 0, launcher) == "smoke·mlp +model.extra=1 s0"


def test_runs_that_differ_only_by_seed_have_different_names_and_a_rerun_the_same(store):
    for seed in (0, 1, 0):
        train(compose(["experiment=smoke", f"seed={seed}", NO_FIGURES, *store]))
    names = list(logged_runs(compose(store))["tags.mlflow.runName"])
    assert names == ["smoke·lstm s0", "smoke·lstm s1", "smoke·lstm s0"]
    assert mlflow.last_active_run().info.run_name == "smoke·lstm s0"


def test_a_multiruns_parent_is_named_for_its_overrides_less_where_it_is_stored_and_how_it_runs():
    given = ["experiment=smoke", "model.hidden_size=4,8", "logger.tracking_uri=sqlite:///x.db", "hydra/launcher=joblib"]
    assert sweep_name(given) == "experiment=smoke model.hidden_size=4,8"
