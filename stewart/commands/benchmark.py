"""``stewart-benchmark``: the benchmarks: ``kinematics``, ``data``, ``filters``, ``training``, ``realtime``, ``house``.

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


@user_errors("stewart-benchmark")
def main(argv: Sequence[str] | None = None) -> None:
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
    house = sub.add_parser("house", help="the code's shape: modules, lines, import layers and circles")
    rt = sub.add_parser("realtime", help="Table 10: FK methods' step latency, throughput, accuracy, cold start")
    rt.add_argument("--lstm", help="run id or models:/ URI of the LSTM (default: the latest experiment=paper run)")
    rt.add_argument("--mlp", help="run id or models:/ URI of the MLP (default: the latest model=mlp run)")
    rt.add_argument("--filter", help="a filter run, models:/ URI or filter.npz: NR + that learned filter, rows more")
    rt.add_argument("--best-lstm", help="run id or models:/ URI of the best LSTM (experiment=best_lstm): one row more")
    for suite in (kin, data, filters, training, house, rt):
        suite.add_argument("--out", type=Path, help="also write the table, with provenance, to this Markdown file")
        suite.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. platform=paper data=paper_100k")
    args = parser.parse_args(argv)

    extra: dict[str, str] = {}
    # each suite imports its own work once the arguments are read (see commands.entry)
    if args.suite == "kinematics":
        from stewart.bench.kinematics import kinematics_rows

        run = RunSpec.from_config(compose(args.overrides))
        table = markdown_table(kinematics_rows(run, args.steps, args.batch, args.repeats))
        title, packages = "Kinematics benchmark", ("numpy", "numba")
    elif args.suite == "filters":
        from stewart.bench.filters import filter_rows

        run = RunSpec.from_config(compose(["sensor=encoder", *args.overrides]))
        table = markdown_table(filter_rows(run, args.resolutions))
        title, packages = "NR and causal filters on encoder lengths", ("numpy", "numba", "scipy")
    elif args.suite == "training":
        from stewart.bench.training import training_rows

        table = markdown_table(training_rows(args.overrides or ["experiment=best"], args.epochs))
        title, packages = "Training benchmark", ("torch", "lightning")
    elif args.suite == "house":
        from stewart.bench.house import house_rows

        table = markdown_table(house_rows())
        title, packages = "The shape of the code", ()
    elif args.suite == "data":
        from stewart.bench.data import data_rows

        table = markdown_table(data_rows(args.overrides or ["data=paper_100k"]))
        title, packages = "Data generation benchmark", ("numpy", "numba", "torch")
    else:
        logger = LoggerSpec.from_config(compose(args.overrides).logger)
        from stewart.tracking.store import resolve_reference

        for named in filter(None, (args.lstm, args.mlp, args.best_lstm, args.filter)):
            resolve_reference(logger, named)
        from stewart.bench.realtime import realtime_markdown, realtime_runs, realtime_table

        lstm, mlp, best_lstm = realtime_runs(logger, args.lstm, args.mlp, args.best_lstm)
        frame = realtime_table(lstm, mlp, logger, best_lstm, args.filter)
        if args.out:
            write_table(frame, args.out.with_suffix(".csv"))
        table = realtime_markdown(frame)
        title, packages = "Real-time FK benchmark (Table 10, extended)", ("numpy", "numba", "torch")
        best = f", best LSTM {best_lstm}" if best_lstm else ""
        extra = {"MLflow_run_ids": f"LSTM {lstm}, MLP {mlp}{best}" + (f", filter {args.filter}" if args.filter else "")}
    print(table)
    if args.out:
        command = " ".join(["stewart-benchmark", *(argv if argv is not None else sys.argv[1:])])
        header = report_header(title, packages=packages, command=f"`{command}`", **extra)
        write_text(args.out, header + "\n" + table)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
