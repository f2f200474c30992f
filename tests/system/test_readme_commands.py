"""Every command of the shell blocks of the README and of the guides in docs/ works as written.

Each command runs in a scratch folder whose store holds a smoke LSTM run (tagged as the paper's preset, for
the commands that look up "the latest paper run") and a smoke MLP run, which stand in for ``<run id>``.
What a command does decides how far it runs:

- quick ones run as they are (smoke trainings, datasets, evaluations, registering, exporting, ``stewart-fk``
  on a smoke trajectory's log, ``stewart-runs``);
- a Hydra command that would train for minutes composes its config and prints it (``--cfg job``), and a
  ``--multirun`` gets smoke overrides appended;
- an argparse command that would run for minutes parses its arguments, loads its files and runs, up to the
  call of the function that does the work (a sweep, a report, a benchmark), which is stopped there;
- other programs (MLflow's UI, optuna-dashboard) answer ``--help``; ``make`` targets run dry (``make -n``).

A command this file does not know fails, so a new README command cannot go untested."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest
from hydra.core.global_hydra import GlobalHydra

from stewart.bench import data as bench_data
from stewart.bench import filters as bench_filters
from stewart.bench import guard as bench_guard
from stewart.bench import house as bench_house
from stewart.bench import kinematics as bench_kinematics
from stewart.bench import realtime as bench_realtime
from stewart.bench import training as bench_training
from stewart.commands import benchmark, evaluate, export, fk, register, report, reports, runs, ship, sweep, train
from stewart.commands import data as generate
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.channels import INPUT_NAMES
from stewart.core.paths import PROJECT_ROOT
from stewart.core.trajectories import draw
from stewart.core.window_filter import FIRFilter
from stewart.data.samples import samples
from stewart.deploy import ship as deploy_ship
from stewart.deploy.registry import register as register_model
from stewart.reporting import ablations, best, data_scale, generalization, nr_filter, rate_gate, rate_gate_curve
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.study import sweep as study_sweep
from stewart.tracking import spec as tracking_spec
from stewart.training.train import train as train_run
from tests.conftest import NO_FIGURES

ROOT = PROJECT_ROOT


PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [block for page in PAGES for block in re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.DOTALL)]


LINES = [re.sub(r"\s+#.*", "", line).strip() for block in BLOCKS for line in block.splitlines()]  # comments off


COMMANDS = [line for line in LINES if line]


# tens of trainings, datasets and evaluations: `make test FAST=1` leaves them out; one xdist worker shares the
# workspace among them all
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("readme_commands")]


HYDRA = {
    "stewart-train": train.main,
    "stewart-data": generate.main,
    "stewart-evaluate": evaluate.main,
    "stewart-register": register.main,
    "stewart-export": export.main,
    "stewart-fk": fk.main,
}


QUICK = ("stewart-data", "stewart-register", "stewart-export", "stewart-fk")  # run as they are


# argparse commands, and the functions where their work begins (where the command imports them from)
ARGPARSE = {
    "stewart-sweep": (sweep.main, [(study_sweep, "run_sweep"), (sweep, "submit")]),
    "stewart-report": (
        report.main,
        [
            (ablations, "build_report"),
            (best, "build_best_report"),
            (data_scale, "build_data_scale_report"),
            (nr_filter, "build_nr_filter_report"),
            (generalization, "build_generalization_report"),
            (rate_gate, "build_rate_gate_report"),
            (rate_gate_curve, "build_rate_gate_curve_report"),
        ],
    ),
    "stewart-ship": (ship.main, [(deploy_ship, "ship")]),
    "stewart-reports": (reports.main, [(reports, "run_pipeline")]),
    "stewart-runs": (runs.main, []),
    "stewart-benchmark": (
        benchmark.main,
        [
            (bench_kinematics, "kinematics_rows"),
            (bench_filters, "filter_rows"),
            (bench_guard, "guard_rows"),
            (bench_data, "data_rows"),
            (bench_training, "training_rows"),
            (bench_realtime, "realtime_table"),
            (bench_house, "house_rows"),
        ],
    ),
}


HELP = ("mlflow", "optuna-dashboard")


SMOKE = ("experiment=smoke", "trainer.max_epochs=1", NO_FIGURES)


class Reached(Exception):
    """Raised where a long command's work would begin: the command got that far."""


def stop_here(*_args: object, **_kwargs: object) -> None:
    raise Reached


def program(command: str) -> tuple[str, list[str]]:
    """The program a README line names and its arguments (`.venv/bin/` dropped)."""
    words = shlex.split(command.replace("<run id or .ckpt path>", "RUN").replace("<run id>", "RUN"))
    words[0] = words[0].removeprefix(".venv/bin/")
    return words[0], words[1:]


def test_the_readme_has_commands_and_this_file_knows_each_program():
    assert len(COMMANDS) > 20
    known = {*HYDRA, *ARGPARSE, *HELP, "make"}
    assert {program(c)[0] for c in COMMANDS} <= known


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A scratch folder (the working directory) with the repo's sweeps/, a default store holding a smoke LSTM
    ('paper' preset, registered as models:/stewart-fk@champion) and MLP run, the smoke dataset exported to
    exported/, a smoke trajectory's legs as legs.csv and legs.parquet, and a saved (all-zero) FIR filter as
    filter.npz; the LSTM's run id."""
    root = tmp_path_factory.mktemp("readme")
    (root / "sweeps").symlink_to(ROOT / "sweeps")
    patch = pytest.MonkeyPatch()
    patch.chdir(root)
    patch.delenv("MLFLOW_TRACKING_URI", raising=False)  # an earlier test's mlflow.set_tracking_uri sets it
    patch.setattr(tracking_spec, "PROJECT_ROOT", root)  # the default store and artifacts: sqlite:///<root>/mlflow.db
    patch.setattr(sweep, "DEFAULT_STORAGE", f"sqlite:///{root / 'optuna.db'}")
    train_run(compose(["experiment=smoke", "preset=paper", NO_FIGURES]))
    lstm = mlflow.last_active_run().info.run_id
    train_run(compose(["experiment=smoke", "model=mlp", "data.window=1", NO_FIGURES]))
    run_hydra(generate.main, ["data=smoke", "data.export_dir=exported/"], patch)
    register_model(tracking_spec.LoggerSpec.from_config(compose().logger), lstm, "stewart-fk", "champion")
    smoke = RunSpec.from_config(compose(["experiment=smoke"]))
    params = draw(smoke.platform, smoke.trajectory, smoke.data.n_steps, smoke.data.dt, 0, np.arange(1)).parameters
    legs = samples(smoke.platform, smoke.trajectory, params, smoke.data.n_steps, smoke.data.dt)[0][0]
    log = pd.DataFrame(legs, columns=list(INPUT_NAMES)).assign(t=smoke.data.dt * np.arange(len(legs)))
    log.to_csv(root / "legs.csv", index=False)
    log.to_parquet(root / "legs.parquet")
    untrained = FIRFilter(smoke.data.dt, 5, 3, rate_weights=np.zeros((6, 9)), accel_weights=np.zeros((6, 9)))
    LearnedFilterFK(smoke.platform, untrained).save(root / "filter.npz")
    yield lstm
    patch.undo()


def run_hydra(main, argv: list[str], monkeypatch) -> None:
    monkeypatch.setattr(sys, "argv", ["prog", *argv])
    status: object = 0
    try:
        main()
    except SystemExit as stop:  # Hydra's --cfg and a multirun may end this way
        status = stop.code or 0
    finally:
        GlobalHydra.instance().clear()
    assert status == 0, f"exit status {status}"


@pytest.mark.parametrize("command", COMMANDS)
def test_the_readme_command_works_as_written(command, workspace, monkeypatch, capsys):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)  # mlflow.set_tracking_uri sets it: a new process has none
    name, argv = program(command)
    argv = [workspace if a == "RUN" else a.replace("=RUN", f"={workspace}") for a in argv]
    if name == "make":
        subprocess.run(["make", "-n", *argv], cwd=ROOT, check=True, capture_output=True, timeout=60)
    elif name in HELP:
        executable = str(Path(sys.executable).parent / name)
        subprocess.run([executable, *argv, "--help"], check=True, capture_output=True, timeout=120)
    elif name in HYDRA:
        quick = any(a in ("experiment=smoke", "data=smoke") for a in argv) or name in QUICK
        quick |= name == "stewart-evaluate" and not any(a.startswith("suite=") for a in argv)
        if "--multirun" in argv:  # its jobs may run in processes of their own (joblib), out of this module's patch
            root = tracking_spec.PROJECT_ROOT
            store = [f"logger.tracking_uri=sqlite:///{root / 'mlflow.db'}", f"logger.artifact_location={root / 'a'}"]
            argv = [*argv, *SMOKE, *store]
        elif not quick:
            argv = [*argv, "--cfg", "job"]
        run_hydra(HYDRA[name], argv, monkeypatch)
    else:
        main, work = ARGPARSE[name]
        for module, function in work:
            monkeypatch.setattr(module, function, stop_here)
        if work and "--list" not in argv:  # --list only prints
            with pytest.raises(Reached):
                main(argv)
        else:
            main(argv)
    assert "Traceback" not in capsys.readouterr().err
