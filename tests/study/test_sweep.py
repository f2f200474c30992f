"""Sweeps: sweep files, exactly-once grid points with several workers, resume, failures, MLflow nesting, TPE."""

import contextlib
import json
import multiprocessing
import os
import signal
import time
from dataclasses import replace

import mlflow
import optuna
import pytest
import yaml
from lightning.pytorch.callbacks import Callback
from optuna.distributions import CategoricalDistribution
from optuna.trial import TrialState

from stewart.commands import sweep as sweep_command
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.paths import PROJECT_ROOT
from stewart.reporting.study_tables import study_table
from stewart.study import sweep as sweep_module
from stewart.study import trial as trial_module
from stewart.study import worker as worker_module
from stewart.study.prepare import prepare
from stewart.study.spec import SweepSpec, distributions, overrides_of
from stewart.study.storage import open_storage
from stewart.study.sweep import run_sweep
from stewart.tracking.runs import tracked_run
from stewart.tracking.spec import LoggerSpec
from stewart.training.fitting import Trained
from tests.conftest import NO_FIGURES, copy_of, forked_context
from tests.study.claims import claim_all
from tests.study.test_parent import assert_the_parent_holds_the_study

SWEEPS = PROJECT_ROOT / "sweeps"


@pytest.fixture
def store(tmp_path, blank_store):
    return [
        "experiment=smoke",
        f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'mlflow.db')}",
        f"logger.artifact_location={tmp_path / 'artifacts'}",
        f"data.cache_dir={tmp_path / 'cache'}",
        NO_FIGURES,
    ]


def tiny_grid(tmp_path, **changes):
    raw = {
        "study": "tiny",
        "sampler": "grid",
        "metric": "val/best_loss",
        "space": {"model.hidden_size": [4, 6]},
        "seeds": [0],
    } | changes
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(raw))
    return SweepSpec.load(path)


def trials(storage, name="tiny"):
    return optuna.load_study(study_name=name, storage=open_storage(storage)).get_trials()


def test_racing_workers_never_claim_one_queued_trial_twice(tmp_path):
    # Before sqlite transactions began IMMEDIATE, two workers took ~5 % of 200 queued trials twice.
    url = f"sqlite:///{tmp_path / 'optuna.db'}"
    study = optuna.create_study(study_name="race", storage=open_storage(url))
    for x in range(200):
        study.enqueue_trial({"x": x})
    context = forked_context()
    claimed = context.Queue()
    workers = [context.Process(target=claim_all, args=(url, "race", claimed)) for _ in range(2)]
    for worker in workers:
        worker.start()
    numbers = [n for _ in workers for n in claimed.get(timeout=120)]
    for worker in workers:
        worker.join()
    assert sorted(numbers) == list(range(200))


def test_committed_sweep_files_load_with_the_papers_grids():
    arch = SweepSpec.load(SWEEPS / "ablation_arch.yaml")
    assert len(arch.grid()) == 4 * 2 * 3
    loss = SweepSpec.load(SWEEPS / "ablation_loss.yaml")
    assert {p["loss"] for p in loss.grid()} == {"A", "B", "C", "D"}
    assert len(loss.grid()) == 12
    search = SweepSpec.load(SWEEPS / "search.yaml")
    assert search.sampler == "tpe"
    assert search.pruning


GRIDS = [path for path in sorted(SWEEPS.glob("*.yaml")) if SweepSpec.load(path).sampler == "grid"]


@pytest.mark.parametrize("path", GRIDS, ids=lambda p: p.stem)
def test_every_value_of_a_committed_sweeps_grid_composes_a_valid_run(path):
    """Each value of each key, the others at their first (a grid point a typo would break fails here, not
    hours into a study)."""
    spec = SweepSpec.load(path)
    first = spec.grid()[0]
    points = [first | {key: value} for key, values in spec.space.items() for value in values]
    for point in points:
        RunSpec.from_config(compose(overrides_of(spec, point, [])))


def test_a_command_line_key_of_the_sweep_files_model_alone_reaches_every_step_of_the_command(tmp_path, store, capsys):
    """model.window is the FIR's, which the sweep file chooses: composed without the file, it is no key at all."""
    fir = ["experiment=smoke", "model=fir", "sensor=encoder", "sensor.window=9"]
    tiny_grid(tmp_path, overrides=fir, space={"seed": [0]}, seeds=[0], metric="test/rmse_after_warmup/acceleration")
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    sweep_command.main([str(tmp_path / "tiny.yaml"), "--storage", storage, *store, "model.window=9"])
    assert "browse its runs" in capsys.readouterr().out


def test_the_bank_sweep_spans_bank_memory_data_and_resolution():
    points = SweepSpec.load(SWEEPS / "rate_gate_bank.yaml").grid()
    assert len(points) == 3 * 2 * 2 * 3
    spec = RunSpec.from_config(compose(overrides_of(SweepSpec.load(SWEEPS / "rate_gate_bank.yaml"), points[0], [])))
    assert (spec.model.bank_windows, spec.model.name) == ((51, 101, 251, 501), "rate_gate")


def test_the_encoder_resolution_sweep_trains_each_encoder_preset_at_each_resolution():
    points = SweepSpec.load(SWEEPS / "encoder_resolution.yaml").grid()
    assert len(points) == 3 * 3
    for point in points:
        spec = RunSpec.from_config(compose([f"{key}={value}" for key, value in point.items()]))
        assert spec.preset == point["experiment"]
        assert spec.sensor.resolution_um == point["sensor.resolution_um"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"sampler": "random"}, "sampler"),
        ({"space": {}}, "space is empty"),
        ({"space": {"model.hidden_size": 4}}, "non-empty list"),
        ({"colour": "red"}, "unknown sweep key"),
        ({"sampler": "tpe"}, "n_trials"),
    ],
)
def test_bad_sweep_files_are_rejected(tmp_path, changes, message):
    with pytest.raises(ValueError, match=message):
        tiny_grid(tmp_path, **changes)


def test_two_workers_run_every_grid_point_exactly_once_as_mlflow_children_and_the_parent_holds_the_study(
    tmp_path, store
):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"model.hidden_size": [4, 5, 6]})
    study = run_sweep(spec, storage, workers=2, extra=store, table=study_table)
    assert_the_parent_holds_the_study(study, f"sqlite:///{tmp_path / 'mlflow.db'}", points=3)
    done = [t for t in trials(storage) if t.state == TrialState.COMPLETE]
    assert sorted(t.params["model.hidden_size"] for t in done) == [4, 5, 6]
    assert len(trials(storage)) == 3
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    parent = study.user_attrs["mlflow_parent_run_id"]
    children = mlflow.search_runs(experiment_names=["stewart"], filter_string=f"tags.mlflow.parentRunId = '{parent}'")
    assert sorted(children["tags.trial"].astype(int)) == [t.number for t in done]
    assert set(children["tags.study"]) == {"tiny"}
    assert {t.user_attrs["mlflow_run_id"] for t in done} == set(children.run_id)
    names = dict(zip(children["tags.trial"].astype(int), children["tags.mlflow.runName"], strict=True))
    assert names == {
        t.number: f"tiny #{t.number}: model.hidden_size={t.params['model.hidden_size']} seed=0" for t in done
    }
    assert mlflow.get_run(parent).info.status == "FINISHED"
    assert mlflow.get_run(parent).info.run_name == "tiny"


def test_a_stopping_host_sends_sigterm_only_to_the_workers_still_running_after_the_grace(monkeypatch):
    # A terminal's Ctrl-C reaches the workers too; a SIGTERM from the host on top of it was a second signal, which
    # stops a worker at once, in the middle of a write to the store (runs left RUNNING, "database is locked").
    monkeypatch.setattr(sweep_module, "STOP_GRACE_S", 2.0)
    context = multiprocessing.get_context("spawn")
    stopping = context.Process(target=time.sleep, args=(0.5,))  # took the signal itself: it ends its trial
    deaf = context.Process(target=time.sleep, args=(60,))  # the signal was the host's alone (kill <pid>)
    for worker in (stopping, deaf):
        worker.start()
    sweep_module._stop([stopping, deaf])
    assert stopping.exitcode == 0
    assert deaf.exitcode == -signal.SIGTERM


def test_a_worker_with_nothing_queued_waits_for_a_dead_workers_trial_and_runs_its_point(tmp_path, store, monkeypatch):
    # A worker used to look for stale trials once, when its queue ran dry, and leave: a point whose worker had
    # died less than the grace period before was left undone (a flake of the SIGKILL fault test).
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"model.hidden_size": [4, 5]})
    prepare(spec, storage, store, heartbeat_s=1)
    rdb = open_storage(storage, heartbeat_s=1)
    dead = worker_module._claim(optuna.load_study(study_name="tiny", storage=rdb), rdb)  # it claims 4, never beats
    ran = []

    def objective(trial, *_):
        ran.append(trial.suggest_int("model.hidden_size", 4, 6))
        return 0.0

    monkeypatch.setattr(trial_module, "objective", objective)
    worker_module.work(spec, storage, store, heartbeat_s=1)
    assert ran == [5, 4]
    assert [t.state for t in trials(storage)] == [TrialState.FAIL, TrialState.COMPLETE, TrialState.COMPLETE]
    assert trials(storage)[dead.number].state == TrialState.FAIL


def parent_status(tmp_path, storage):
    parent = optuna.load_study(study_name="tiny", storage=storage).user_attrs["mlflow_parent_run_id"]
    return mlflow.MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}").get_run(parent).info.status


@pytest.mark.parametrize(
    ("stop", "status"),
    [("cap", "KILLED"), (KeyboardInterrupt, "KILLED"), (ValueError, "FAILED")],
    ids=["--trials", "ctrl-c", "a trial raises"],
)
def test_the_parent_run_is_running_while_its_sweep_works_and_ends_saying_how_it_stopped(
    tmp_path, store, monkeypatch, stop, status
):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"model.hidden_size": [4, 5, 6]})
    seen, stopping = [], [stop]

    def objective(trial, spec, extra, parent):
        point = trial_module._suggest(trial, spec)["model.hidden_size"]
        seen.append((point, mlflow.MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}").get_run(parent).info.status))
        if point == 5 and stopping[0] not in ("cap", None):
            raise stopping[0]("stopped")
        return 0.0

    monkeypatch.setattr(trial_module, "objective", objective)
    with pytest.raises(KeyboardInterrupt) if stop is KeyboardInterrupt else contextlib.nullcontext():
        run_sweep(spec, storage, extra=store, max_trials=2)
    assert parent_status(tmp_path, storage) == status
    stopping[0] = None
    run_sweep(spec, storage, extra=store)  # a rerun reopens the parent and does the rest
    assert parent_status(tmp_path, storage) == "FINISHED"
    assert {during for _, during in seen} == {"RUNNING"}  # the parent, while each trial ran
    assert sorted({point for point, _ in seen}) == [4, 5, 6]


def test_a_host_that_stops_while_another_hosts_trial_runs_leaves_the_parent_running_for_that_host(
    tmp_path, store, monkeypatch
):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"model.hidden_size": [4, 5, 6]})
    prepare(spec, storage, store)
    rdb = open_storage(storage)
    study = optuna.load_study(study_name="tiny", storage=rdb)
    other = worker_module._claim(study, rdb)  # another host's trial, its heartbeat fresh
    monkeypatch.setattr(trial_module, "objective", lambda trial, spec, *_: trial_module._suggest(trial, spec) and 0.0)
    run_sweep(spec, storage, extra=store, max_trials=1)
    assert parent_status(tmp_path, storage) == "RUNNING"
    trial_module._suggest(other, spec)
    study.tell(other, 0.0)  # the other host is done: the last host to stop ends the parent
    run_sweep(spec, storage, extra=store)
    assert parent_status(tmp_path, storage) == "FINISHED"


def test_rerunning_resumes_and_failed_points_run_again(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"model.hidden_size": [4, 0]})  # 0 is invalid: that trial fails
    run_sweep(spec, storage, extra=store)
    first = trials(storage)
    assert sorted(t.state.name for t in first) == ["COMPLETE", "FAIL"]
    run_sweep(spec, storage, extra=store)
    second = trials(storage)
    assert len(second) == 3  # only the failed point ran again
    assert [t.params["model.hidden_size"] for t in second if t.state == TrialState.COMPLETE] == [4]
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = mlflow.search_runs(
        experiment_names=["stewart"], filter_string="tags.study = 'tiny' and tags.experiment_preset = 'smoke'"
    )
    assert len(runs) == 1  # the invalid config never started a child run


def test_trials_caps_a_run_which_exits_0_and_a_rerun_does_the_rest(tmp_path, store, capsys):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    tiny_grid(tmp_path, space={"model.hidden_size": [4, 5, 6]})
    sweep_command.main([str(tmp_path / "tiny.yaml"), "--trials", "2", "--storage", storage, *store])  # no exit 1
    assert "stopped after --trials 2" in capsys.readouterr().out
    assert [t.params["model.hidden_size"] for t in trials(storage) if t.state == TrialState.COMPLETE] == [4, 5]
    sweep_command.main([str(tmp_path / "tiny.yaml"), "--storage", storage, *store])
    assert sorted(t.params["model.hidden_size"] for t in trials(storage) if t.state == TrialState.COMPLETE) == [4, 5, 6]


def test_a_capped_run_whose_trial_fails_exits_1(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    tiny_grid(tmp_path, space={"model.hidden_size": [0, 4]})  # 0 is invalid: that trial fails
    with pytest.raises(SystemExit) as exit_info:
        sweep_command.main([str(tmp_path / "tiny.yaml"), "--trials", "1", "--storage", storage, *store])
    assert exit_info.value.code == 1


def test_a_study_whose_space_changed_is_refused_before_any_trial(tmp_path, store, capsys):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    study = optuna.create_study(study_name="tiny", storage=open_storage(storage))
    drawn = {"model.hidden_size": CategoricalDistribution([4, 6]), "seed": CategoricalDistribution([0])}
    study.add_trial(optuna.trial.create_trial(params={"model.hidden_size": 4, "seed": 0}, distributions=drawn, value=1))
    spec = tiny_grid(tmp_path, seeds=[0, 1])  # one seed more than the study was made with
    with pytest.raises(ValueError, match=r"'seed' from .* a study's space is fixed by its first trial"):
        run_sweep(spec, storage, extra=store)
    assert len(trials(storage)) == 1
    with pytest.raises(SystemExit) as exit_info:
        sweep_command.main([str(tmp_path / "tiny.yaml"), *store, "--storage", storage])  # options after overrides
    assert exit_info.value.code == 2
    assert "Give the sweep a new study name" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [{"overrides": ["model.hiden_size=3"]}, {"space": {"model.hiden_size": [3, 4]}}])
def test_a_bad_override_or_space_key_stops_the_sweep_before_it_writes_anything(tmp_path, bad):
    storage, runs = tmp_path / "optuna.db", tmp_path / "mlflow.db"
    store = ["experiment=smoke", f"logger.tracking_uri=sqlite:///{runs}", f"data.cache_dir={tmp_path / 'cache'}"]
    with pytest.raises(ValueError, match=r"model\.hiden_size: no such key"):
        run_sweep(tiny_grid(tmp_path, **bad), f"sqlite:///{storage}", extra=store)
    assert not storage.exists()
    assert not runs.exists()


def test_a_trial_that_raises_in_training_is_failed_in_optuna_and_mlflow(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    spec = tiny_grid(tmp_path, space={"trainer.max_epochs": [2]}, metric="no/such/metric")
    run_sweep(spec, storage, extra=store)
    (trial,) = trials(storage)
    assert trial.state == TrialState.FAIL
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert mlflow.get_run(trial.user_attrs["mlflow_run_id"]).info.status == "FINISHED"  # training itself worked


def test_a_trial_whose_training_raises_is_failed_in_optuna_and_mlflow(tmp_path, store, monkeypatch):
    class Explode(Callback):
        def on_train_epoch_start(self, trainer, pl_module):
            raise RuntimeError("boom")

    real_train = trial_module.train
    monkeypatch.setattr(
        trial_module,
        "train",
        lambda cfg, callbacks, tags, name, on_start: real_train(cfg, [*callbacks, Explode()], tags, name, on_start),
    )
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    run_sweep(tiny_grid(tmp_path, space={"model.hidden_size": [4, 5]}), storage, extra=store)
    found = trials(storage)
    assert [t.state for t in found] == [TrialState.FAIL, TrialState.FAIL]  # the sweep went on after the first
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert {mlflow.get_run(t.user_attrs["mlflow_run_id"]).info.status for t in found} == {"FAILED"}


def test_tpe_with_pruning_runs_the_configured_number_of_trials(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    path = tmp_path / "tpe.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "study": "tpe",
                "sampler": "tpe",
                "metric": "val/mse/pose",
                "n_trials": 2,
                "pruning": True,
                "space": {
                    "model.hidden_size": {"low": 4, "high": 8, "int": True},
                    "optim.lr": {"low": 1e-3, "high": 1e-2, "log": True},
                },
            }
        )
    )
    run_sweep(SweepSpec.load(path), storage, extra=store)
    finished = [t for t in trials(storage, "tpe") if t.state in (TrialState.COMPLETE, TrialState.PRUNED)]
    assert len(finished) == 2


def test_a_trial_worse_than_the_median_is_pruned_and_its_run_says_so(tmp_path, store):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    space = {"optim.lr": {"low": 1e-3, "high": 1e-2, "log": True}}
    spec = SweepSpec(study="prune", sampler="tpe", metric="val/mse/pose", n_trials=6, pruning=True, space=space)
    study = prepare(spec, storage, store)
    for _ in range(5):  # the median pruner's start-up trials, far better than a smoke run can be
        good = optuna.trial.create_trial(
            params={"optim.lr": 0.005, "seed": 0},
            distributions=distributions(spec),
            value=1e-12,
            intermediate_values=dict.fromkeys(range(10), 1e-12),
        )
        study.add_trial(good)
    worker_module.work(spec, storage, store)
    trained = trials(storage, "prune")[-1]
    assert trained.state == TrialState.PRUNED
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    run = mlflow.get_run(trained.user_attrs["mlflow_run_id"])
    assert run.info.status == "KILLED"
    assert run.data.tags["pruned"] == "true"
    assert max(m.step for m in mlflow.MlflowClient().get_metric_history(run.info.run_id, "epoch")) < 3


def test_tpe_workers_and_resumed_studies_draw_new_trials_not_anothers_again(tmp_path, store, monkeypatch):
    def instant_train(cfg, callbacks, tags, name, on_start):  # an MLflow run, no training: only the draws matter
        with tracked_run(LoggerSpec.from_config(cfg.logger), name, tags=tags, on_start=on_start) as run:
            return Trained(run.info.run_id, {"val/mse/pose": cfg.optim.lr})

    monkeypatch.setattr(trial_module, "train", instant_train)
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    space = {"optim.lr": {"low": 1e-3, "high": 1e-2, "log": True}, "model.hidden_size": [4, 5, 6, 7, 8, 9]}
    spec = SweepSpec(study="tpe", sampler="tpe", metric="val/mse/pose", n_trials=2, space=space)
    prepare(spec, storage, store)
    # worker 1 starts on the empty study, worker 0 after worker 1's first trial: the order a race can give
    worker_module.work(replace(spec, n_trials=1), storage, store, worker=1)
    worker_module.work(spec, storage, store, worker=0)
    run_sweep(replace(spec, n_trials=4), storage, extra=store)  # resumed, with a larger budget
    drawn = [json.dumps(t.params, sort_keys=True) for t in trials(storage, "tpe")]
    assert optuna.load_study(study_name="tpe", storage=storage).metric_names == ["val/mse/pose"]
    assert [t.state for t in trials(storage, "tpe")] == [TrialState.COMPLETE] * 4
    assert len(set(drawn)) == 4


def test_two_workers_share_one_study_on_postgresql_and_run_each_point_once(tmp_path, store, postgres_url):
    url = postgres_url
    spec = tiny_grid(tmp_path, study=f"pg_{os.getpid()}_{tmp_path.name}", space={"model.hidden_size": [4, 5, 6, 7]})
    try:
        run_sweep(spec, url, workers=2, extra=store)
        found = trials(url, spec.study)
        assert sorted(t.params["model.hidden_size"] for t in found) == [4, 5, 6, 7]
        assert all(t.state == TrialState.COMPLETE for t in found)
    finally:
        optuna.delete_study(study_name=spec.study, storage=url)


@pytest.mark.slow
def test_workers_submitted_through_submitit_share_one_study_on_postgresql(tmp_path, store, postgres_url, monkeypatch):
    from stewart.commands import sweep as sweep_command

    spec = tiny_grid(tmp_path, study=f"submit_{os.getpid()}_{tmp_path.name}", space={"model.hidden_size": [4, 5, 6]})
    monkeypatch.chdir(tmp_path)  # the jobs' files go to ./submitit/<study>
    try:
        argv = [str(tmp_path / "tiny.yaml"), "--storage", postgres_url, "--submit", "2", "--cluster", "local", *store]
        sweep_command.main(argv)
        found = trials(postgres_url, spec.study)
        assert sorted(t.params["model.hidden_size"] for t in found) == [4, 5, 6]  # each point once
        assert all(t.state == TrialState.COMPLETE for t in found)
        assert len(list((tmp_path / "submitit" / spec.study).glob("*_log.out"))) == 2  # two jobs ran
    finally:
        optuna.delete_study(study_name=spec.study, storage=postgres_url)
