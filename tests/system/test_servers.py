"""The UIs show what the runs stored: an MLflow server and optuna-dashboard, started on 127.0.0.1 over a finished
tiny sweep, read back through their HTTP APIs."""

import json
import shutil
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml

from stewart.core.paper import TABLE_7_9
from stewart.reporting.common import MSE_COLUMNS
from stewart.study.spec import SweepSpec
from stewart.study.sweep import run_sweep

DEADLINE_S = 90


pytestmark = pytest.mark.slow  # real servers: `make test FAST=1` leaves them out


BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> dict[str, str]:
    """A store holding one finished two-point grid sweep of smoke runs: its paths and the study's name."""
    root = tmp_path_factory.mktemp("swept")
    sweep = root / "tiny.yaml"
    raw = {"study": "tiny", "sampler": "grid", "metric": "val/mse/pose", "space": {"model.hidden_size": [4, 6]}}
    sweep.write_text(yaml.safe_dump(raw | {"overrides": ["experiment=smoke"]}))
    store = {"db": f"sqlite:///{root / 'mlflow.db'}", "artifacts": str(root / "artifacts")}
    optuna_db = f"sqlite:///{root / 'optuna.db'}"
    extra = [f"logger.tracking_uri={store['db']}", f"logger.artifact_location={store['artifacts']}"]
    run_sweep(SweepSpec.load(sweep), optuna_db, extra=[*extra, f"data.cache_dir={root / 'cache'}"])
    return store | {"optuna": optuna_db, "study": "tiny"}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextmanager
def serving(argv: Sequence[str], ready: str) -> Iterator[None]:
    """Run a server until the block ends; wait (bounded) until `ready` answers 200 first."""
    server = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + DEADLINE_S
        while True:
            assert server.poll() is None, f"{argv[0]} exited with status {server.returncode}"
            try:
                with urllib.request.urlopen(ready, timeout=5) as answer:
                    if answer.status == 200:
                        break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)
        yield
    finally:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=30) as answer:
        return answer.read()


def post(url: str, body: dict) -> dict:
    request = urllib.request.Request(url, json.dumps(body).encode(), {"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=30) as answer:
        return json.load(answer)


def test_an_mlflow_server_serves_the_study_its_trials_their_metrics_and_a_figure(swept):
    base = f"http://127.0.0.1:{free_port()}"
    port = base.rsplit(":", 1)[1]
    argv = [str(BIN / "mlflow"), "server", "--backend-store-uri", swept["db"], "--host", "127.0.0.1", "--port", port]
    with serving([*argv, "--default-artifact-root", swept["artifacts"], "--workers", "1"], f"{base}/health"):
        experiments = post(f"{base}/api/2.0/mlflow/experiments/search", {"max_results": 10})["experiments"]
        (experiment,) = [e for e in experiments if e["name"] == "stewart"]
        tags = {t["key"]: t["value"] for t in experiment.get("tags", [])}
        assert tags["mlflow.experimentKind"] == "custom_model_development"  # the training view, not GenAI's
        found = post(
            f"{base}/api/2.0/mlflow/runs/search",
            {"experiment_ids": [experiment["experiment_id"]], "filter": "tags.study = 'tiny'"},
        )["runs"]
        tagged = [{t["key"]: t["value"] for t in run["data"].get("tags", [])} for run in found]
        (parent,) = [run["info"]["run_id"] for run, t in zip(found, tagged, strict=True) if "trial" not in t]
        children = [run for run, t in zip(found, tagged, strict=True) if t.get("mlflow.parentRunId") == parent]
        assert len(children) == 2 == len(found) - 1
        assert {run["info"]["status"] for run in found} == {"FINISHED"}
        needed = {column.removeprefix("metrics.") for column in MSE_COLUMNS.values()} | {"val/best_loss"}
        needed |= {f"test/{kind}/{channel}" for kind in ("rmse", "max_error") for channel in TABLE_7_9}
        for child in children:
            assert needed <= {m["key"] for m in child["data"]["metrics"]}
        child = children[0]["info"]["run_id"]
        listed = json.loads(get(f"{base}/api/2.0/mlflow/artifacts/list?run_id={child}"))["files"]
        assert {"loss_curve.png", "pose.png", "config.yaml"} <= {f["path"] for f in listed}
        figure = get(f"{base}/get-artifact?{urllib.parse.urlencode({'path': 'loss_curve.png', 'run_uuid': child})}")
        assert figure.startswith(b"\x89PNG\r\n")


def test_optuna_dashboard_lists_the_study_with_its_named_objective_and_trials(swept):
    base = f"http://127.0.0.1:{free_port()}"
    dashboard = shutil.which("optuna-dashboard", path=str(BIN))
    argv = [dashboard, swept["optuna"], "--host", "127.0.0.1", "--port", base.rsplit(":", 1)[1], "--quiet"]
    with serving(argv, f"{base}/api/meta"):
        studies = json.loads(get(f"{base}/api/studies"))["study_summaries"]
        (study,) = [s for s in studies if s["study_name"] == swept["study"]]
        detail = json.loads(get(f"{base}/api/studies/{study['study_id']}"))
        assert detail["objective_names"] == ["val/mse/pose"]  # not "Objective 0"
        assert [t["state"] for t in detail["trials"]] == ["Complete", "Complete"]
        drawn = [{p["name"]: p["param_external_value"] for p in t["params"]} for t in detail["trials"]]
        assert sorted(d["model.hidden_size"] for d in drawn) == ["4", "6"]
