"""``stewart-reports`` (``make reports``): every committed report rebuilt from nothing, into one store, from one
commit; resumable, a line as each step starts and one as it ends.

    stewart-reports [--scale full|smoke] [--store DIR] [--out DIR] [--workers N] [--step NAME ...] [--list]

A rerun skips the steps that finished and goes on from the one that did not. A step that fails stops the
pipeline with its one-line error (exit status 1); its whole output is in ``<store>/logs/<step>.log``. Ctrl-C or
SIGTERM stops it once its step's command has ended its run KILLED, with one line saying how to go on (exit status
130 or 143).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from stewart.core.errors import Stopped, user_errors
from stewart.core.paths import PROJECT_ROOT
from stewart.reporting.pipeline import MINUTES_FILE, StepFailed, measured_minutes, run_pipeline
from stewart.reporting.steps import SCALES, STEPS, Context, Store, chosen_steps
from stewart.training.interrupts import terminate_as_interrupt


def how_to_go_on(_stop: Stopped) -> str:
    """The stop line's second half: what a stopped pipeline kept, and the command that goes on from there."""
    command = shlex.join(["stewart-reports", *sys.argv[1:]])
    return f"the steps it finished are kept; rerun `{command}` (or `make reports`) to go on from the one it stopped in"


@user_errors("stewart-reports", on_stop=how_to_go_on)
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="stewart-reports", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scale", choices=SCALES, default="full", help="full (hours), or smoke (minutes)")
    parser.add_argument("--store", type=Path, help="the pipeline's folder (default .reports/<scale>)")
    parser.add_argument("--out", type=Path, help="where the reports go (default: reports/, at smoke <store>/reports)")
    parser.add_argument("--list", action="store_true", help="print the steps and their estimated minutes, run none")
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="workers a sweep step runs side by side, the cores split among them: more trials an hour where a"
        " training gains little from more threads (stewart-benchmark training says); default 1",
    )
    parser.add_argument(
        "--step",
        action="append",
        default=[],
        dest="steps",
        metavar="NAME",
        help="run only this step (repeat for more; in the pipeline's order, each still once a store), e.g. --step"
        " 'report rate-gate' to rebuild one report from the runs a store already holds; default every step",
    )
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    try:
        steps = chosen_steps(args.steps)
    except ValueError as unknown:
        parser.error(str(unknown))
    store = Store(args.store or PROJECT_ROOT / ".reports" / args.scale)
    out = args.out or (store.folder / "reports" if args.scale == "smoke" else PROJECT_ROOT / "reports")
    if args.list:
        print_steps(PROJECT_ROOT / "reports")
        return
    print(f"make reports: {args.scale} scale, store {store.folder}, reports into {out}")
    try:
        with terminate_as_interrupt():  # a scheduler's SIGTERM stops it as Ctrl-C does
            took = run_pipeline(Context(store, args.scale, out, args.workers), steps)
    except StepFailed as failed:
        print(f"stewart-reports: {failed}", file=sys.stderr)
        sys.exit(1)
    asked = f"all {len(STEPS)} steps" if len(steps) == len(STEPS) else f"the {len(steps)} steps asked for"
    print(f"{len(took)} steps ran now, {sum(took.values()):.1f} min; {asked} are done")


def print_steps(reports: Path) -> None:
    """Each step with the minutes it last took at full scale (the pipeline's own record beside the `reports`),
    and the total of those measured."""
    measured = measured_minutes(reports)
    for k, step in enumerate(STEPS, 1):
        entry = measured.get(step.name)
        took = (
            f"{entry['minutes']:.1f} min at full scale (at {entry['commit'][:7]}, {entry['finished']})"
            if entry
            else "not measured yet"
        )
        print(f"[{k:2d}/{len(STEPS)}] {step.name:<22} {step.kind:<9} {took}")
    total = sum(measured[step.name]["minutes"] for step in STEPS if step.name in measured)
    missing = sum(step.name not in measured for step in STEPS)
    print(f"{total / 60:.1f} h measured in all at full scale on 2 cores; {missing} not measured yet ({MINUTES_FILE})")


if __name__ == "__main__":
    main()
