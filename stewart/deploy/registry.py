"""The MLflow model registry: a run's logged model as a new version of a registered model, with an alias."""

from __future__ import annotations

import mlflow
from mlflow.entities.model_registry import ModelVersion
from mlflow.exceptions import MlflowException

from stewart.config.compose import compose
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import MODEL_NAME, get_run


def register(logger: LoggerSpec, run_id: str, name: str, alias: str | None) -> ModelVersion:
    """Register run `run_id`'s MLflow model as a new version of `name`, and point `alias` at it."""
    experiment = get_run(logger, run_id).info.experiment_id
    client = mlflow.MlflowClient(logger.uri)
    logged = client.search_logged_models([experiment], filter_string=f"source_run_id = '{run_id}'")
    if not any(m.name == MODEL_NAME for m in logged):
        raise LookupError(
            f"run {run_id} has no MLflow model (it was trained before runs logged one): train it again, or"
            f" register a newer run"
        )
    version = mlflow.register_model(f"runs:/{run_id}/{MODEL_NAME}", name)
    if alias:
        point_alias(client, name, alias, version.version)
    return version


def point_alias(client: mlflow.MlflowClient, name: str, alias: str, version: str) -> None:
    """Point `alias` of `name` at `version`. MLflow inserts a new alias after a select, with no lock, so two
    registrations at once can collide on the insert; the one that lost finds the alias there and updates it."""
    try:
        client.set_registered_model_alias(name, alias, version)
    except MlflowException:
        client.get_model_version_by_alias(name, alias)  # raises if it is not there: the error was another
        client.set_registered_model_alias(name, alias, version)


def model_uri(name: str, alias: str | None, version: ModelVersion) -> str:
    """The registry URI of `version`: by its alias, else by its number."""
    return f"models:/{name}@{alias}" if alias else f"models:/{name}/{version.version}"


def register_champion(logger: LoggerSpec, run_id: str) -> None:
    """Register the best run's model under conf/register.yaml's name and alias; say so, or why not."""
    cfg = compose([f"run={run_id}"], config_name="register")
    try:
        version = register(logger, run_id, cfg.name, cfg.alias)
    except LookupError as error:
        print(f"not registered: {error}")
        return
    print(f"registered run {run_id} as {model_uri(cfg.name, cfg.alias, version)}")
