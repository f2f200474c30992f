"""``stewart-sweep``: Optuna studies over Hydra overrides, each trial one ``train(cfg)`` and one MLflow child run.

    stewart-sweep sweeps/ablation_arch.yaml [--storage URL] [--workers N] [Hydra overrides …]
    stewart-sweep sweeps/ablation_arch.yaml --storage postgresql://… --submit N [--cluster slurm|local] [--slurm K=V …]

The first runs the study's workers on this host; the second submits N workers as jobs through submitit, to Slurm
or to local processes, all sharing the study at --storage, and waits for them.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

import optuna

import stewart.study
from stewart.config.compose import compose
from stewart.core.errors import Stopped, user_errors
from stewart.study.cluster import CLUSTERS, submit_workers
from stewart.study.spec import DEFAULT_STORAGE, PARENT_RUN_ATTR, SweepSpec, first_point, overrides_of
from stewart.study.storage import GRACE_BEATS, TRIAL_HEARTBEAT_S
from stewart.tracking.store import experiment_id, ui_link

# --help says how a study runs, from the package that runs it
HOW_IT_RUNS = "\n" + (stewart.study.__doc__ or "").split("\n\n", 1)[-1]


def how_to_rerun(_stop: Stopped) -> str:
    """The stop line's second half: what a stopped sweep kept, and the command that runs the rest."""
    return f"its finished trials are kept; rerun `{shlex.join(['stewart-sweep', *sys.argv[1:]])}` for the rest"


def sweep_parser() -> argparse.ArgumentParser:
    """The command's parser: the sweep file, how it runs, and the overrides for every trial."""
    parser = argparse.ArgumentParser(
        prog="stewart-sweep",
        description=__doc__ + HOW_IT_RUNS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("sweep", type=Path, help="a sweep file, e.g. sweeps/ablation_arch.yaml")
    parser.add_argument("--storage", default=DEFAULT_STORAGE, help=f"Optuna storage URL (default {DEFAULT_STORAGE})")
    parser.add_argument("--workers", type=int, default=1, help="worker processes on this host")
    parser.add_argument(
        "--heartbeat",
        type=int,
        default=TRIAL_HEARTBEAT_S,
        metavar="S",
        help=f"trial heartbeat in seconds; a worker silent for {GRACE_BEATS} is dead (default {TRIAL_HEARTBEAT_S})",
    )
    parser.add_argument(
        "--submit", type=int, metavar="N", help="submit N workers as jobs through submitit instead (the cluster extra)"
    )
    parser.add_argument("--cluster", default="slurm", choices=CLUSTERS, help="with --submit: where (default slurm)")
    parser.add_argument(
        "--slurm",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="with --submit: a submitit executor parameter, e.g. slurm_partition=gpu or timeout_min=600",
    )
    parser.add_argument(
        "--trials", type=int, metavar="N", help="run at most N trials now, the rest on a later run (default: all)"
    )
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for every trial, e.g. trainer.max_epochs=50")
    return parser


@user_errors("stewart-sweep", on_stop=how_to_rerun)
def main(argv: Sequence[str] | None = None) -> None:
    parser = sweep_parser()
    args = parser.parse_intermixed_args(argv)  # options may follow the overrides
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    if args.heartbeat < 1:
        parser.error("--heartbeat must be at least 1 second")
    if args.trials is not None and args.trials < 1:
        parser.error("--trials must be at least 1")
    if args.trials is not None and args.submit is not None:
        parser.error("--trials caps the workers on this host: it does not go with --submit")
    spec = SweepSpec.load(args.sweep)
    compose(overrides_of(spec, first_point(spec), args.overrides))  # a bad override or space key, as prepare would
    # the trials' layers (torch, Lightning, the trainer) load here, once the sweep is checked: see commands.entry
    from stewart.reporting.study_tables import study_table
    from stewart.study.parent import summary
    from stewart.study.prepare import study_logger
    from stewart.study.sweep import done, failed_trials, run_sweep

    if args.submit is not None:
        submit(args, spec)
        return
    failed_before = failed_trials(spec, args.storage) if args.trials else 0
    study = run_sweep(spec, args.storage, args.workers, args.overrides, args.heartbeat, args.trials, study_table)
    print(summary(study).to_string())
    logger = study_logger(spec, args.overrides)  # the sweep file's overrides too, as every trial's
    print(f"optuna-dashboard {args.storage}  # browse the study; MLflow parent run {study.user_attrs[PARENT_RUN_ATTR]}")
    print(f"browse its runs: {ui_link(experiment_id(logger))} (mlflow ui --backend-store-uri {logger.uri})")
    if done(study, spec):
        return
    if args.trials is None or failed_trials(spec, args.storage) > failed_before:
        sys.exit(1)
    print(f"stopped after --trials {args.trials}: rerun the command for the rest")


def submit(args: argparse.Namespace, spec: SweepSpec) -> None:
    """Create the study here, submit the workers, wait for them; exit 1 unless the study is then done."""
    from stewart.study.parent import summary
    from stewart.study.prepare import prepare
    from stewart.study.sweep import done

    if args.submit < 1:
        raise ValueError("--submit must be at least 1")
    parameters = dict(item.split("=", 1) for item in args.slurm if "=" in item)
    if len(parameters) != len(args.slurm):
        raise ValueError(f"--slurm takes KEY=VALUE, got {[s for s in args.slurm if '=' not in s]}")
    prepare(spec, args.storage, args.overrides, args.heartbeat)  # one host creates the study, then the workers share it
    folder = Path("submitit") / spec.study
    jobs = submit_workers(args.sweep, args.storage, args.submit, args.overrides, folder, args.cluster, parameters)
    ids = ", ".join(str(job.job_id) for job in jobs)
    print(f"submitted {len(jobs)} workers ({args.cluster}): jobs {ids}; logs in {folder}")
    for job in jobs:
        job.wait()
    study = optuna.load_study(study_name=spec.study, storage=args.storage)
    print(summary(study).to_string())
    if not done(study, spec):
        sys.exit(1)


if __name__ == "__main__":
    main()
