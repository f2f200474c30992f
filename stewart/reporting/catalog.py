"""The reports ``stewart-report`` writes, one :class:`Report` each: its subcommand, what it writes, its options
and its builder, named here and loaded only once its arguments are checked.

The declarations import nothing of the reports themselves (they load mlflow and torch): so ``stewart-report``
answers a mistake in its arguments, or a run id its store does not hold, in a fraction of a second, and
``stewart-report --help`` lists the reports without loading any. A builder takes its report's folder as
``out``, the store as ``logger`` if it reads it beyond the active run, and each option by its ``dest``.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Option:
    """One option of a report: argparse's `flags` and `settings` (its ``dest`` the builder's parameter); with
    `run_ids`, its values are MLflow run ids, checked against the store before the report loads."""

    flags: tuple[str, ...]
    settings: Mapping[str, Any] = field(default_factory=dict)
    run_ids: bool = False

    @property
    def dest(self) -> str:
        return self.settings.get("dest", self.flags[0].removeprefix("--").replace("-", "_"))


@dataclass(frozen=True)
class Report:
    """A report: ``stewart-report <name>`` writes `writes` (and its CSVs and figures) from the store, by
    `builder` (``module:function``)."""

    name: str
    writes: str
    help: str
    builder: str
    options: tuple[Option, ...] = ()

    def load(self) -> Callable[..., Path]:
        """The builder, its module imported now."""
        module, function = self.builder.split(":")
        return getattr(importlib.import_module(module), function)

    def build(self, out: Path, logger: object, options: Mapping[str, Any]) -> Path:
        """Write the report into `out`: its builder given `out`, `logger` and its `options` by name, each only if
        the builder takes it."""
        builder = self.load()
        given = {"out": out, "logger": logger, **options}
        return builder(**{name: given[name] for name in inspect.signature(builder).parameters if name in given})


_RUN = {"metavar": "RUN_ID"}
REPORTS = {
    report.name: report
    for report in (
        Report(
            "ablations",
            "ablations.md",
            "Tables 3 and 4 and Tables 7-9 of the reference run, from the ablation studies, beside the paper's",
            "stewart.reporting.ablations:build_report",
            (
                Option(("--study",), {"action": "append", "dest": "studies", "help": "a study (default: both)"}),
                Option(("--reference",), _RUN | {"help": "the run for Tables 7-9 (default: 3 × 32, B, seed 0)"}, True),
            ),
        ),
        Report(
            "best",
            "best.md",
            "experiment=best and best_lstm against the goal (every RMSE row of Tables 7-9 ≥ 3× the paper's), their"
            " cost and the studies that chose them",
            "stewart.reporting.best:build_best_report",
            (
                Option(("--best-run",), _RUN | {"help": "this experiment=best run, not the latest"}, True),
                Option(("--best-lstm",), _RUN | {"help": "the experiment=best_lstm run (default: the latest)"}, True),
                Option(
                    ("--register-champion",),
                    {"action": "store_true", "dest": "champion", "help": "also register its run as the champion"},
                ),
            ),
        ),
        Report(
            "generalization",
            "generalization.md",
            "the paper, best and mixture runs on every family of the generalization suite, beside NR and the hybrid",
            "stewart.reporting.generalization:build_generalization_report",
            (
                Option(
                    ("--run",),
                    _RUN | {"action": "append", "dest": "run_ids", "default": [], "help": "a run to compare"},
                    True,
                ),
            ),
        ),
        Report(
            "data-scale",
            "data_scale.md",
            "test RMSE against training trajectories, from the data_scale studies",
            "stewart.reporting.data_scale:build_data_scale_report",
        ),
        Report(
            "nr-filter",
            "nr_filter.md",
            "the learned causal filter after NR, from the nr_filter studies, with goals G2 and G3",
            "stewart.reporting.nr_filter:build_nr_filter_report",
        ),
        Report(
            "rate-gate",
            "rate_gate.md",
            "the rate estimator after NR whose gate remembers, from the rate_gate study: its goals at every"
            " resolution, its cost beside NR's and stewart-fk's wall time",
            "stewart.reporting.rate_gate:build_rate_gate_report",
        ),
        Report(
            "rate-gate-curve",
            "rate_gate_curve.md",
            "the rate estimator's learning curve, from the rate_gate_curve study",
            "stewart.reporting.rate_gate_curve:build_rate_gate_curve_report",
        ),
    )
}
