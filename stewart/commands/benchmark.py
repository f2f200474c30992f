"""``stewart-benchmark``: the benchmarks: ``kinematics``, ``data``, ``filters``, ``training``, ``guard``, ``realtime``,
``house``.

Kinematics figures are medians over repeats on this machine, and ratios compare
methods measured in the same run; the data figures come from one full run.
Pass ``--out reports/<suite>.md`` to write the table with its provenance header.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from stewart.bench.table import markdown_table
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.atomic import write_table, write_text
from stewart.core.errors import user_errors
from stewart.core.provenance import report_header
from stewart.tracking.spec import LoggerSpec


def benchmark_parser() -> argparse.ArgumentParser:
    """The command's parser: a subcommand a suite, each with its own options, then --out and overrides."""
    parser = argparse.ArgumentParser(prog="stewart-benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="suite", required=True)
    kin = sub.add_parser("kinematics", help="NR forward kinematics and IK + leg rates")
    kin.add_argument("--steps", type=int, default=1000, help="tracking steps timed one at a time")
    kin.add_argument("--batch", type=int, default=1_000_000, help="samples in each batched call")
    kin.add_argument("--repeats", type=int, default=7, help="repeats behind each median")
    data = sub.add_parser("data", help="dataset generation: time, steps/s, peak memory")
    filters = sub.add_parser("filters", help="NR on encoder lengths: pose error, differenced and filtered rates")
    filters.add_argument("--resolutions", type=float, nargs="+", default=[1.0, 10.0, 100.0], help="encoder µm")
    training = sub.add_parser("training", help="median epoch time of an experiment on the CPU and on a GPU")
    training.add_argument("--epochs", type=int, default=3, help="epochs timed (default 3)")
    guard = sub.add_parser("guard", help="the shipped rate estimator's guard on the design and generalization suites")
    guard.add_argument("--resolution", type=float, default=10.0, help="the shipped estimator's encoder step, µm")
    guard.add_argument("--trajectories", type=int, default=3, help="trajectories of each family scored")
    guard.add_argument("--estimators", type=Path, help="the shipped estimators' folder (default the package's)")
    house = sub.add_parser("house", help="the code's shape: modules, lines, import layers and circles")
    rt = sub.add_parser("realtime", help="Table 10: FK methods' step latency, throughput, accuracy, cold start")
    rt.add_argument("--lstm", help="run id or models:/ URI of the LSTM (default: the latest experiment=paper run)")
    rt.add_argument("--mlp", help="run id or models:/ URI of the MLP (default: the latest model=mlp run)")
    rt.add_argument("--filter", help="a filter run, models:/ URI or filter.npz: NR + that learned filter, rows more")
    rt.add_argument("--best-lstm", help="run id or models:/ URI of the best LSTM (experiment=best_lstm): one row more")
    for suite in (kin, data, filters, training, guard, house, rt):
        suite.add_argument("--out", type=Path, help="also write the table, with provenance, to this Markdown file")
        suite.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. platform=paper data=paper_100k")
    return parser


@user_errors("stewart-benchmark")
def main(argv: Sequence[str] | None = None) -> None:
    args = benchmark_parser().parse_args(argv)
    table, title, packages, extra = suite_table(args)
    print(table)
    if args.out:
        command = " ".join(["stewart-benchmark", *(argv if argv is not None else sys.argv[1:])])
        header = report_header(title, packages=packages, command=f"`{command}`", **extra)
        write_text(args.out, header + "\n" + table)
        print(f"wrote {args.out}")


def suite_table(args: argparse.Namespace) -> tuple[str, str, tuple[str, ...], dict[str, str]]:
    """The suite's table as Markdown, its title, the packages it times and any provenance beside them; each suite
    imports its own work once the arguments are read (see commands.entry)."""
    if args.suite == "realtime":
        return realtime_suite(args)
    if args.suite == "kinematics":
        from stewart.bench.kinematics import kinematics_rows

        run = RunSpec.from_config(compose(args.overrides))
        table = markdown_table(kinematics_rows(run, args.steps, args.batch, args.repeats))
        return table, "Kinematics benchmark", ("numpy", "numba"), {}
    if args.suite == "filters":
        from stewart.bench.filters import filter_rows

        run = RunSpec.from_config(compose(["sensor=encoder", *args.overrides]))
        table = markdown_table(filter_rows(run, args.resolutions))
        return table, "NR and causal filters on encoder lengths", ("numpy", "numba", "scipy"), {}
    if args.suite == "training":
        from stewart.bench.training import training_rows

        table = markdown_table(training_rows(args.overrides or ["experiment=best"], args.epochs))
        return table, "Training benchmark", ("torch", "lightning"), {}
    if args.suite == "guard":
        from stewart.bench.guard import guard_rows

        run = RunSpec.from_config(compose(args.overrides))
        if args.trajectories < 1:
            raise ValueError(f"--trajectories must be at least 1, got {args.trajectories}")
        table = markdown_table(guard_rows(run, args.resolution, args.trajectories, args.estimators))
        return table, f"The rate estimator's guard at {args.resolution:g} µm", ("numpy", "numba"), {}
    if args.suite == "house":
        from stewart.bench.house import house_rows

        table = markdown_table(house_rows())
        return table, "The shape of the code", (), {}
    from stewart.bench.data import data_rows

    table = markdown_table(data_rows(args.overrides or ["data=paper_100k"]))
    return table, "Data generation benchmark", ("numpy", "numba", "torch"), {}


def realtime_suite(args: argparse.Namespace) -> tuple[str, str, tuple[str, ...], dict[str, str]]:
    """Table 10's suite (:func:`suite_table`), the runs it names checked against the store before torch loads."""
    logger = LoggerSpec.from_config(compose(args.overrides).logger)
    from stewart.tracking.store import resolve_reference

    for named in filter(None, (args.lstm, args.mlp, args.best_lstm, args.filter)):
        resolve_reference(logger, named)
    from stewart.bench.realtime import realtime_markdown, realtime_runs, realtime_table

    lstm, mlp, best_lstm = realtime_runs(logger, args.lstm, args.mlp, args.best_lstm)
    frame = realtime_table(lstm, mlp, logger, best_lstm, args.filter)
    if args.out:
        write_table(frame, args.out.with_suffix(".csv"))
    best = f", best LSTM {best_lstm}" if best_lstm else ""
    runs = f"LSTM {lstm}, MLP {mlp}{best}" + (f", filter {args.filter}" if args.filter else "")
    title = "Real-time FK benchmark (Table 10, extended)"
    return realtime_markdown(frame), title, ("numpy", "numba", "torch"), {"MLflow_run_ids": runs}


if __name__ == "__main__":
    main()
