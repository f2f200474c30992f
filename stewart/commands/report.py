"""``stewart-report``: the paper's Tables 3, 4 and 7-9 and figures, rebuilt from MLflow runs, beside the paper's.

    stewart-report [--study ablation_arch --study ablation_loss] [--out reports/] [--reference RUN_ID] [overrides …]
    stewart-report --best [--best-run RUN_ID] [--best-lstm RUN_ID] [--register-champion] [--out reports/] [overrides …]
    stewart-report --generalization [--run RUN_ID …] [--out reports/] [overrides …]
    stewart-report --data-scale [--out reports/] [overrides …]
    stewart-report --nr-filter [--out reports/] [overrides …]
    stewart-report --rate-gate [--out reports/] [overrides …]
    stewart-report --rate-gate-curve [--out reports/] [overrides …]

Reads the child runs of each study with ``mlflow.search_runs`` and writes
``ablations.md``, one CSV a table and the PNG figures. With ``--best`` it
writes ``best.md`` instead: the ``experiment=best`` and ``experiment=best_lstm``
runs against their goal (every RMSE row of Tables 7-9 at least 3x better than
the paper's), their cost, and the ``best_ablation`` and ``best_lstm_search``
studies beside them. With ``--data-scale`` it writes ``data_scale.md``: test
RMSE against trajectories from the ``data_scale`` studies, with slopes and cost. With ``--nr-filter`` it writes
``nr_filter.md``: the learned causal filter after NR from the ``nr_filter`` studies, with goals G2 and G3.
With ``--rate-gate`` it writes ``rate_gate.md``: the rate estimator after NR from the ``rate_gate`` study, with
its goals at every resolution, its cost beside NR's and ``stewart-fk``'s wall time; with ``--rate-gate-curve``,
``rate_gate_curve.md``: its learning curve, from the ``rate_gate_curve`` study. With ``--generalization`` it writes
``generalization.md``: the paper, best and mixture runs scored on every family
of the generalization suite (``stewart-evaluate suite=generalization``), beside
Newton-Raphson and the hybrid. The store is the composed config's
(``logger.*`` overrides, ``$MLFLOW_TRACKING_URI``) unless ``--tracking-uri``
names one. The same runs give the same bytes, apart from the date in the header
and the step latencies, which are measured when the report is written. One report a call: a second report's
flag, or an option of another report (``--run`` without ``--generalization``, say), exits 2 naming both.
``--register-champion`` registers the best report's run as ``models:/stewart-fk@champion``
(``stewart-register`` does it for any run).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from stewart.config.compose import compose
from stewart.core.errors import user_errors
from stewart.tracking.spec import LoggerSpec


@user_errors("stewart-report")
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="stewart-report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    kind = parser.add_mutually_exclusive_group()  # one report a call: a second report's flag exits 2, naming both
    kind.add_argument("--study", action="append", help="study names (default: both ablation studies)")
    kind.add_argument("--best", action="store_true", help="write best.md instead, for the latest experiment=best run")
    kind.add_argument(
        "--generalization",
        action="store_true",
        help="write generalization.md instead: the paper, best and mixture runs on every trajectory family",
    )
    kind.add_argument(
        "--data-scale",
        action="store_true",
        help="write data_scale.md instead: RMSE against trajectories from the data_scale studies",
    )
    kind.add_argument(
        "--nr-filter",
        action="store_true",
        help="write nr_filter.md instead: the learned causal filter after NR, from the nr_filter studies",
    )
    kind.add_argument(
        "--rate-gate",
        action="store_true",
        help="write rate_gate.md instead: the rate estimator after NR whose gate remembers, from the rate_gate study",
    )
    kind.add_argument(
        "--rate-gate-curve",
        action="store_true",
        help="write rate_gate_curve.md instead: the rate estimator's learning curve, from the rate_gate_curve study",
    )
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder (default reports/)")
    parser.add_argument(
        "--reference", help="ablations: MLflow run id for Tables 7-9 (default: 3 × 32, B, seed 0 of ablation_arch)"
    )
    parser.add_argument("--best-run", metavar="RUN_ID", help="with --best: this experiment=best run, not the latest")
    parser.add_argument(
        "--best-lstm",
        metavar="RUN_ID",
        help="with --best: the experiment=best_lstm run (default: the latest one, if any)",
    )
    parser.add_argument(
        "--register-champion",
        action="store_true",
        help="with --best: also register the report's run as models:/stewart-fk@champion",
    )
    parser.add_argument(
        "--run",
        action="append",
        default=[],
        help="with --generalization: a run to compare (default: the latest"
        " paper, best and mixture runs with suite scores; the last one named also gives NR and the hybrid)",
    )
    parser.add_argument("--tracking-uri", help="MLflow store (default: the composed logger config's)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. logger.tracking_uri=sqlite:///other.db")
    args = parser.parse_intermixed_args(argv)
    check_options(parser, args)
    logger = LoggerSpec.from_config(compose(args.overrides).logger)
    logger = replace(logger, tracking_uri=args.tracking_uri) if args.tracking_uri else logger
    # the store loads here, once the arguments and overrides are checked: see commands.entry
    import mlflow

    from stewart.tracking.queries import find_run

    mlflow.set_tracking_uri(logger.uri)
    if args.best_run:
        find_run(args.best_run)  # named before the reports' layers (torch) load: see commands.entry
    from stewart.deploy.registry import register_champion
    from stewart.reporting.ablations import STUDIES, build_report
    from stewart.reporting.best import build_best_report, latest_best_run
    from stewart.reporting.data_scale import build_data_scale_report
    from stewart.reporting.generalization import build_generalization_report
    from stewart.reporting.nr_filter import build_nr_filter_report
    from stewart.reporting.rate_gate import build_rate_gate_report
    from stewart.reporting.rate_gate_curve import build_rate_gate_curve_report

    if args.generalization:
        path = build_generalization_report(args.out, logger, args.run)
    elif args.data_scale:
        path = build_data_scale_report(args.out, logger)
    elif args.nr_filter:
        path = build_nr_filter_report(args.out, logger)
    elif args.rate_gate:
        path = build_rate_gate_report(args.out)
    elif args.rate_gate_curve:
        path = build_rate_gate_curve_report(args.out)
    elif args.best:
        path = build_best_report(args.out, logger, args.best_run, args.best_lstm)
        if args.register_champion:
            best = find_run(args.best_run) if args.best_run else latest_best_run()  # the run the report is of
            register_champion(logger, str(best.run_id))
    else:
        path = build_report(args.study or list(STUDIES), args.out, args.reference)
    print(f"wrote {path}")


# besides the ablations
REPORTS = ("--best", "--generalization", "--data-scale", "--nr-filter", "--rate-gate", "--rate-gate-curve")
# the options that belong to one report, and its flag (None: the ablations report, the one with no flag)
OWNERS = {
    "reference": None,
    "best_run": "--best",
    "best_lstm": "--best",
    "register_champion": "--best",
    "run": "--generalization",
}


def check_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit 2 naming both flags where an option of one report comes with another report's flag, or without its
    own, instead of ignoring it."""
    chosen = next((flag for flag in REPORTS if getattr(args, flag[2:].replace("-", "_"))), None)
    for option, owner in OWNERS.items():
        flag = f"--{option.replace('_', '-')}"
        if not getattr(args, option) or owner == chosen:
            continue
        if owner is None:
            parser.error(f"{flag} goes with the ablations report, not with {chosen}")
        parser.error(f"{flag} goes with {owner}, not with {chosen}" if chosen else f"{flag} goes with {owner}: add it")


if __name__ == "__main__":
    main()
