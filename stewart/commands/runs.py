"""``stewart-runs``: the store's runs, a line each, and the stale ones a killed process left RUNNING.

    stewart-runs                       # every run of the experiment, newest first
    stewart-runs --stale               # RUNNING runs whose process is gone (or silent past --grace)
    stewart-runs --stale --kill        # ... and end them KILLED
    stewart-runs logger.tracking_uri=sqlite:///other.db --stale

Resuming a stale run (``stewart-train resume=<id>``) or rerunning its sweep
marks it KILLED on its own; this command is for looking, and for runs nobody
will resume.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import mlflow
import pandas as pd
from mlflow.entities import Run

from stewart.config.compose import compose
from stewart.core.errors import user_errors
from stewart.tracking.heartbeat import PROCESS_TAG, STALE_AFTER_S, Process, last_heartbeat, stale, stale_runs
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id


def table(runs: Sequence[Run], grace_s: float) -> pd.DataFrame:
    """One row a run: id, name, status, preset, study and trial, host and pid, seconds since its heartbeat, stale."""
    now = time.time()
    rows = []
    for run in runs:
        tags = run.data.tags
        process = Process.parse(tags.get(PROCESS_TAG))
        rows.append(
            {
                "run": run.info.run_id,
                "name": run.info.run_name,
                "status": run.info.status,
                "preset": tags.get("experiment_preset", ""),
                "study": tags.get("study", ""),
                "trial": tags.get("trial", ""),
                "host": process.host if process else tags.get("host", ""),
                "pid": process.pid if process else "",
                "silent_s": round(now - last_heartbeat(run)) if run.info.status == "RUNNING" else "",
                "stale": stale(run, grace_s, now),
            }
        )
    return pd.DataFrame(rows)


@user_errors("stewart-runs")
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="stewart-runs", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--stale", action="store_true", help="only RUNNING runs that nothing runs any more")
    parser.add_argument("--kill", action="store_true", help="with --stale: end those runs KILLED")
    parser.add_argument(
        "--grace",
        type=float,
        default=STALE_AFTER_S,
        metavar="S",
        help=f"a run on another host is stale after S seconds without a heartbeat (default {STALE_AFTER_S:.0f})",
    )
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. logger.tracking_uri=sqlite:///other.db")
    args = parser.parse_intermixed_args(argv)
    if args.kill and not args.stale:
        parser.error("--kill ends stale runs only: add --stale")
    if args.grace < 0:
        parser.error(f"--grace must be ≥ 0 seconds, got {args.grace}")
    logger = LoggerSpec.from_config(compose(args.overrides).logger)
    if args.stale:
        runs = stale_runs(logger, args.grace)
    else:
        runs = mlflow.MlflowClient(logger.uri).search_runs(
            [experiment_id(logger)], order_by=["attributes.start_time DESC"]
        )
    found = table(runs, args.grace)
    print(found.to_string(index=False) if len(found) else f"no {'stale ' if args.stale else ''}runs in {logger.uri}")
    if args.kill:
        client = mlflow.MlflowClient(logger.uri)
        for run in runs:
            client.set_terminated(run.info.run_id, "KILLED")
        print(f"ended {len(runs)} stale run(s) KILLED")


if __name__ == "__main__":
    main()
