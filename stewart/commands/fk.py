"""``stewart-fk``: forward kinematics over a user's own log of leg lengths.

    stewart-fk input=legs.csv out=poses.csv resolution_um=10              # NR + the shipped rate estimator
    stewart-fk input=legs.csv out=poses.csv run=<run id | models:/stewart-fk@champion>        # hybrid
    stewart-fk input=legs.parquet out=poses.parquet solver=learned run=<…>
    stewart-fk input=legs.csv out=poses.csv run=<filter run id | filter.npz>  # NR + your own filter

Without ``run=``, NR gives the pose and the rate estimator the package ships for the encoder's resolution its
rates; where none applies (another time step, another resolution), causal Savitzky-Golay over NR's poses does,
and one line on stderr says why. That path loads neither torch nor Lightning.

The log's columns: :mod:`stewart.deploy.leg_log`; the output's: :mod:`stewart.deploy.log_fk`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import FKSpec
from stewart.core.atomic import write_table
from stewart.deploy.leg_log import check_log, read_log


@hydra_command("stewart-fk", config_name="fk", spec=FKSpec, app=False)  # quick: no Hydra app around a plain run
def main(cfg: DictConfig) -> None:
    """Solve FK over a log; write the table and print a throughput line."""
    spec = FKSpec.from_config(cfg)
    started = time.perf_counter()
    log = read_log(Path(spec.input))
    _, dt, has_rates = check_log(log, spec.nan)
    if spec.run is None:
        out, solver = default_solve(spec, log, dt, has_rates)
    else:
        out, solver = model_solve(spec, log)
    write_table(out, Path(spec.out))
    seconds = time.perf_counter() - started
    skipped = int(out["skipped"].sum())
    listed = f" (rows {', '.join(map(str, np.flatnonzero(out['skipped'])[:10]))}{'…' if skipped > 10 else ''})"
    print(
        f"{len(out)} rows in {seconds:.2f} s ({len(out) / seconds:.3g} rows/s) with solver={solver} → {spec.out};"
        f" {int(out['fallback'].sum())} fallback, {int(out['warming_up'].sum())} warming up,"
        f" {int(out['out_of_stroke'].sum())} out of stroke,"
        f" {skipped} skipped{listed if skipped else ''}; max residual {out['residual'].max():.3g} m"
    )


def default_solve(spec: FKSpec, log: pd.DataFrame, dt: float, has_rates: bool) -> tuple[pd.DataFrame, str]:
    """NR on `spec.platform` and, for a log (time step `dt` s) without leg rates, the shipped rate estimator for
    `spec.resolution_um` (``pose_rates=estimator``), or savgol where it does not apply, saying why on stderr; and
    the solver's name for the summary."""
    from stewart.deploy.log_fk import solve_log
    from stewart.deploy.shipped import shipped_estimator

    if spec.solver in ("hybrid", "learned"):
        raise ValueError(f"solver={spec.solver} needs a trained model: run=<run id, models:/… URI or .ckpt>")
    estimator = None
    if spec.pose_rates == "estimator" and not has_rates:
        estimator, reason = shipped_estimator(spec.resolution_um, dt)
        if estimator is None:
            print(
                f"stewart-fk: {reason}: pose rates from causal Savitzky-Golay over NR's poses"
                f" (pose_window={spec.pose_window}, pose_order={spec.pose_order})",
                file=sys.stderr,
            )
    out = solve_log(spec, log, spec.platform, pose_filter=estimator)
    return out, f"newton + rate estimator ({spec.resolution_um:g} µm)" if estimator else "newton"


def model_solve(spec: FKSpec, log: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The model `spec.run` names: a network (hybrid or learned) or a filter run (NR + its rates)."""
    # the work's layers (torch, Lightning) load here, once the overrides, the spec and the log are checked
    from stewart.deploy.log_fk import solve_log
    from stewart.model.checkpoints import load_model
    from stewart.solvers.learned import LearnedFK
    from stewart.solvers.learned_filter import LearnedFilterFK, is_filter_run

    if is_filter_run(spec.run, spec.logger):  # NR's pose, the filter's rates
        filtered = LearnedFilterFK.load(spec.run, spec.logger)
        return solve_log(spec, log, filtered.platform, pose_filter=filtered.filter), "filter"
    if spec.solver == "newton":
        raise ValueError(f"solver=newton reads no network, but run={spec.run} names one: drop run=, or use hybrid")
    learned = LearnedFK(load_model(spec.run, spec.logger))
    return solve_log(spec, log, learned.platform, learned=learned), "hybrid" if spec.solver == "auto" else spec.solver


if __name__ == "__main__":
    main()
