"""Every command answers a user's mistake in one line on stderr, with exit status 2 and no traceback: in this
process, as ``main()`` with the command line in ``sys.argv``, and in a fresh interpreter as its user starts it."""

import importlib
import os
import subprocess
import sys

import pytest
import torch
from hydra.core.global_hydra import GlobalHydra

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.paths import PROJECT_ROOT
from stewart.training.train import build
from tests.conftest import copy_of

TIMEOUT_S = 120


def start(*argv: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """A command as its user starts it (``-m stewart.commands.<name> …``), in a fresh interpreter."""
    environment = {key: value for key, value in os.environ.items() if key != "HYDRA_FULL_ERROR"} | (env or {})
    return subprocess.run(
        [sys.executable, *argv], capture_output=True, text=True, timeout=TIMEOUT_S, env=environment, check=False
    )


@pytest.fixture
def command(monkeypatch, capsys):
    """``command("stewart.commands.<name>", *argv)``: that command's ``main()`` in this process, with the
    command line in ``sys.argv`` and HYDRA_FULL_ERROR unset; its exit status and stderr."""

    def in_process(module: str, *argv: str) -> subprocess.CompletedProcess:
        command = importlib.import_module(module)
        monkeypatch.setattr(sys, "argv", [module, *argv])
        monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
        capsys.readouterr()
        try:
            command.main()
            code = 0
        except SystemExit as exit_:
            code = exit_.code
        finally:
            GlobalHydra.instance().clear()
        return subprocess.CompletedProcess([module, *argv], code, "", capsys.readouterr().err)

    return in_process


def assert_one_line(result: subprocess.CompletedProcess, command: str, message: str) -> None:
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert "Traceback" not in result.stderr
    assert lines[-1].startswith(f"{command}: "), lines
    assert message in lines[-1]
    assert "search path" not in lines[-1]  # where Hydra looked for a missing option: noise beside the options
    assert sum(line.startswith(f"{command}: ") for line in lines) == 1


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A whole checkpoint of an untrained smoke model, as training writes one."""
    _, model = build(RunSpec.from_config(compose(["experiment=smoke", "data.cache_dir=null"])))
    path = tmp_path_factory.mktemp("ckpt") / "model.ckpt"
    whole = {"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams)}
    torch.save(whole | {"pytorch-lightning_version": "2.6"}, path)
    return path


@pytest.mark.slow  # fresh interpreters: `make test FAST=1` leaves them out
def test_a_missing_run_is_named_by_evaluate_and_the_benchmark_started_as_their_user_starts_them(tmp_path, blank_store):
    store = f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'mlflow.db')}"
    assert_one_line(
        start("-m", "stewart.commands.evaluate", "run=nope", store), "stewart-evaluate", "no MLflow run 'nope'"
    )
    benchmark = start("-m", "stewart.commands.benchmark", "realtime", "--lstm", "nope", "--mlp", "nope", store)
    assert_one_line(benchmark, "stewart-benchmark", "no MLflow run 'nope'")


def test_a_missing_or_truncated_checkpoint_is_named(tmp_path, checkpoint, command):
    missing = command("stewart.commands.evaluate", f"run={tmp_path / 'gone.ckpt'}")
    assert_one_line(missing, "stewart-evaluate", "no checkpoint file")
    truncated = tmp_path / "truncated.ckpt"
    truncated.write_bytes(checkpoint.read_bytes()[:2000])
    result = command("stewart.commands.evaluate", f"run={truncated}")
    assert_one_line(result, "stewart-evaluate", f"{truncated} is not a readable checkpoint")


@pytest.mark.parametrize("content", [b"not a zip file at all", b"PK\x03\x04 truncated"], ids=["garbage", "truncated"])
def test_a_corrupt_dataset_file_is_named(tmp_path, checkpoint, content, command):
    export = tmp_path / "test.npz"
    export.write_bytes(content)
    result = command("stewart.commands.evaluate", f"run={checkpoint}", f"dataset={export}")
    assert_one_line(result, "stewart-evaluate", str(export))


def test_a_bad_config_value_is_named_by_train_and_data(tmp_path, command):
    train = command("stewart.commands.train", "experiment=smoke", "model.hidden_size=0", f"data.cache_dir={tmp_path}")
    assert_one_line(train, "stewart-train", "model.hidden_size")
    data = command("stewart.commands.data", "data=smoke", "data.n_trajectories=0", f"data.cache_dir={tmp_path}")
    assert_one_line(data, "stewart-data", "data.n_trajectories")


def test_a_bad_override_is_named_by_the_benchmark(tmp_path, command):
    result = command("stewart.commands.benchmark", "kinematics", "platform=nowhere")
    assert_one_line(result, "stewart-benchmark", "nowhere")


@pytest.mark.parametrize(
    ("argv", "program", "message"),
    [
        (("stewart.commands.train", "model.hiden_size=3"), "stewart-train", "model.hiden_size"),
        (("stewart.commands.train", "--multirun", "model.num_layers=1,x"), "stewart-train", "model.num_layers"),
        (("stewart.commands.data", "data=nowhere"), "stewart-data", "Could not find 'data/nowhere' Available options"),
        (("stewart.commands.evaluate", "run=x", "suite=nowhere"), "stewart-evaluate", "suite/nowhere"),
        (("stewart.commands.sweep", "sweeps/none.yaml"), "stewart-sweep", "no sweep file sweeps/none.yaml"),
        (("stewart.commands.sweep", "sweeps/search.yaml", "model.hiden_size=3"), "stewart-sweep", "model.hiden_size"),
        (
            ("stewart.commands.report", "best", "--best-run", "nope", "logger.tracking_uri=sqlite:///{tmp}/m.db"),
            "stewart-report",
            "nope",
        ),
        (("stewart.commands.runs", "logger.nowhere=1"), "stewart-runs", "logger.nowhere"),
        (("stewart.commands.fk", "input=none.csv", "out=x.csv", "solver=newton"), "stewart-fk", "no log file none.csv"),
        (("stewart.commands.fk", "input=none.csv", "out=x.csv", "solver=fast"), "stewart-fk", "solver must be one of"),
        (
            ("stewart.commands.export", "run=nope", "out={tmp}/x", "logger.tracking_uri=sqlite:///{tmp}/m.db"),
            "stewart-export",
            "no MLflow run 'nope'",
        ),
        (
            ("stewart.commands.register", "run=nope", "logger.tracking_uri=sqlite:///{tmp}/m.db"),
            "stewart-register",
            "no MLflow run 'nope'",
        ),
    ],
    ids=[
        "train",
        "train-multirun",
        "data",
        "evaluate",
        "sweep-file",
        "sweep-override",
        "report",
        "runs",
        "fk-missing-log",
        "fk-bad-solver",
        "export",
        "register",
    ],
)
def test_a_bad_override_or_argument_is_named_by_every_command(tmp_path, blank_store, command, argv, program, message):
    copy_of(blank_store, tmp_path / "m.db")  # the store some of them name
    assert_one_line(command(*(a.format(tmp=tmp_path) for a in argv)), program, message)


@pytest.mark.slow
def test_the_whole_trace_is_still_there_on_request(tmp_path, blank_store):
    store = f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'm.db')}"
    result = start("-m", "stewart.commands.evaluate", "run=nope", store, env={"HYDRA_FULL_ERROR": "1"})
    assert result.returncode != 0
    assert "Traceback" in result.stderr


COMMANDS = sorted(
    path.stem for path in (PROJECT_ROOT / "stewart" / "commands").glob("*.py") if path.stem not in ("__init__", "entry")
)


@pytest.mark.slow
@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_runs_as_a_module_as_make_reports_starts_it(name):
    """``python -m stewart.commands.<name> --help`` prints its usage: a module without its ``__main__`` guard
    would exit 0 having done nothing, and a pipeline step with it would pass having written nothing."""
    done = start("-m", f"stewart.commands.{name}", "--help")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip(), f"stewart.commands.{name} printed nothing"
