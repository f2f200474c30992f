"""The store: where runs go by default, and the UI link that opens them in the Model training view."""

from stewart.config.compose import compose
from stewart.core.paths import PROJECT_ROOT
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import flatten, ui_link


def test_the_default_store_is_the_sqlite_file_in_the_checkout(monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    logger = LoggerSpec.from_config(compose().logger)
    assert logger.uri == f"sqlite:///{PROJECT_ROOT / 'mlflow.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "sqlite:///elsewhere.db")
    assert logger.uri == "sqlite:///elsewhere.db"


def test_the_ui_link_asks_for_the_model_training_view():
    assert ui_link("7") == "http://127.0.0.1:5000/#/experiments/7/runs?workflowType=machine_learning"
    assert ui_link("7", "http://host:8080").startswith("http://host:8080/#/experiments/7/")


def test_a_nested_config_flattens_to_dotted_string_params():
    assert flatten({"model": {"hidden_size": 32, "skip": False}, "seed": 0}) == {
        "model.hidden_size": "32",
        "model.skip": "False",
        "seed": "0",
    }
