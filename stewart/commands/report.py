"""``stewart-report <report>``: a report rebuilt from the MLflow runs of its studies, beside the paper's.

    stewart-report ablations [--study ablation_arch --study ablation_loss] [--reference RUN_ID] [options]
    stewart-report best [--best-run RUN_ID] [--best-lstm RUN_ID] [--register-champion] [options]
    stewart-report generalization [--run RUN_ID …] [options]
    stewart-report data-scale | nr-filter | rate-gate | rate-gate-curve [options]

    options: [--out reports/] [--tracking-uri URI] [overrides …]

Each report writes its Markdown (``ablations.md``, ``best.md``, …), one CSV a table and its figures into
``--out``; ``stewart-report --help`` lists them and what each holds, ``stewart-report <report> --help`` its
options. The reports, their options and their builders are declared in :mod:`stewart.reporting.catalog`. The store
is the composed config's (``logger.*`` overrides, ``$MLFLOW_TRACKING_URI``) unless ``--tracking-uri`` names one.
The same runs give the same bytes, apart from the date in the header and the step latencies, which are measured
when the report is written. An option of another report exits 2 naming it, and so does a run id the store does
not hold, before any report loads. ``best --register-champion`` registers the report's run as
``models:/stewart-fk@champion`` (``stewart-register`` does it for any run).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from stewart.config.compose import compose
from stewart.core.errors import user_errors
from stewart.reporting.catalog import REPORTS, Report
from stewart.tracking.spec import LoggerSpec

PROG = "stewart-report"


def reports_parser() -> argparse.ArgumentParser:
    """The command's own parser: the report to write, each one listed with what it holds."""
    listing = "\n".join(f"  {r.name:<16} {r.writes}: {r.help}" for r in REPORTS.values())
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__,
        epilog=f"reports:\n{listing}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("report", choices=list(REPORTS), help="the report to write (listed below)")
    return parser


def report_parser(report: Report) -> argparse.ArgumentParser:
    """The parser of one report: its own options, then the store's and the folder's that every report takes."""
    parser = argparse.ArgumentParser(prog=f"{PROG} {report.name}", description=f"Write {report.writes}: {report.help}.")
    for option in report.options:
        parser.add_argument(*option.flags, **option.settings)
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder (default reports/)")
    parser.add_argument("--tracking-uri", help="MLflow store (default: the composed logger config's)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. logger.tracking_uri=sqlite:///other.db")
    return parser


def owners(flag: str) -> list[str]:
    """The reports that have option `flag`."""
    return [report.name for report in REPORTS.values() if any(flag in option.flags for option in report.options)]


@user_errors(PROG)
def main(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in REPORTS:
        command = reports_parser()
        if argv and argv[0].startswith("--") and argv[0][2:] in REPORTS:
            command.error(f"{argv[0]} is a report now, not a flag: {PROG} {argv[0][2:]}")
        if argv and owners(argv[0]):
            command.error(f"{argv[0]} comes after its report: {PROG} {' or '.join(owners(argv[0]))} {argv[0]} …")
        command.parse_args(argv[:1])  # --help prints the reports; anything else exits 2 naming the choices
    report = REPORTS[argv[0]]
    parser = report_parser(report)
    args, unknown = parser.parse_known_intermixed_args(argv[1:])
    if unknown:
        goes = f": it goes with {PROG} {' or '.join(owners(unknown[0]))}" if owners(unknown[0]) else ""
        parser.error(f"{unknown[0]} is not an option of {report.name}{goes}")
    second = [word for word in args.overrides if word in REPORTS]
    if second:
        parser.error(f"one report a call: {second[0]} is a second one")
    logger = LoggerSpec.from_config(compose(args.overrides).logger)
    logger = replace(logger, tracking_uri=args.tracking_uri) if args.tracking_uri else logger
    # the store loads here, once the arguments and overrides are checked: see commands.entry
    import mlflow

    from stewart.tracking.queries import find_run

    mlflow.set_tracking_uri(logger.uri)
    options = {option.dest: getattr(args, option.dest) for option in report.options}
    for option in report.options:
        if option.run_ids:  # named before the report's layers (torch) load: see commands.entry
            given = options[option.dest]
            for run_id in [given] if isinstance(given, str) else given or []:
                find_run(run_id)
    print(f"wrote {report.build(args.out, logger, options)}")


if __name__ == "__main__":
    main()
