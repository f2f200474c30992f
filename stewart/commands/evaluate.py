"""``stewart-evaluate``: the paper's Tables 7-9 for any run or checkpoint, on any dataset, or its scores on a suite.

    stewart-evaluate run=<mlflow run id, models:/<name>@<alias> or checkpoint path> [dataset=<export .npz>] [out=DIR]
    stewart-evaluate run=<run id> suite=generalization [out=DIR]
    stewart-evaluate run=<filter run id> suite=generalization    # NR + its filter, beside NR + SG and an oracle

Prints the tables; with ``out=DIR`` also writes them as CSV files into DIR.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import EvaluateSpec, RunSpec


@hydra_command("stewart-evaluate", config_name="evaluate", spec=EvaluateSpec)
def main(cfg: DictConfig) -> None:
    """Print (and with out=DIR write as CSV) Tables 7-9 of a run or checkpoint, or its scores on a suite."""
    spec = EvaluateSpec.from_config(cfg)
    # the store and the data load here, once the overrides are checked: see commands.entry
    from stewart.data.dataset import build_dataset, load_export
    from stewart.tracking.store import resolve_reference

    # a registered version is scored, and its suite logged, as its source run
    spec = replace(spec, run=resolve_reference(spec.logger, spec.run))
    export = None if spec.dataset is None else load_export(spec.dataset)
    # the work's layers (torch, Lightning) load here, once what it names is checked: see commands.entry
    from stewart.model.checkpoints import load_model
    from stewart.solvers.learned_filter import LearnedFilterFK, is_filter_run
    from stewart.training.evaluate import (
        comparison_table,
        evaluate_arrays,
        evaluate_split,
        log_suite,
        score_suite,
        suite_summary,
    )
    from stewart.training.record import stored_run_config

    if is_filter_run(spec.run, spec.logger):
        if spec.suite is None:
            raise ValueError(
                f"run={spec.run} is a filter run, scored on its test split when it was fitted: give suite=<name>"
            )
        scored, estimator = LearnedFilterFK.load(spec.run, spec.logger), "newton_raphson_learned_filter"
    else:
        scored, estimator = load_model(spec.run, spec.logger), "model"
    if spec.suite is not None:
        frame = score_suite(scored, spec.suite, spec.eval)
        log_suite(spec, frame)
        print(suite_summary(frame, estimator).to_string(float_format=lambda v: f"{v:.4g}"))
        if spec.out is not None:
            Path(spec.out).mkdir(parents=True, exist_ok=True)
            frame.to_csv(Path(spec.out) / "suite.csv", index=False)
            print(f"wrote {Path(spec.out) / 'suite.csv'}")
        return
    if export is None:  # the test split of the run's own data
        stored = RunSpec.from_config(stored_run_config(spec.logger, spec.run))
        dataset = build_dataset(stored.platform, stored.trajectory, stored.data, stored.seed)
        evaluation = evaluate_split(scored, dataset, "test", spec.eval, stored.sensor)
    else:
        inputs, targets, dt = export
        evaluation = evaluate_arrays(scored, inputs, targets, dt, spec.eval)
    comparison = comparison_table(evaluation.table)
    print(comparison.to_string())
    if spec.out is not None:
        out = Path(spec.out)
        out.mkdir(parents=True, exist_ok=True)
        comparison.to_csv(out / "tables_7_9.csv")
        evaluation.table.to_csv(out / "accuracy.csv")
        print(f"wrote {out / 'tables_7_9.csv'} and {out / 'accuracy.csv'}")


if __name__ == "__main__":
    main()
