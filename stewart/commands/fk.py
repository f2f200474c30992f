"""``stewart-fk``: forward kinematics over a user's own log of leg lengths.

    stewart-fk input=legs.csv out=poses.csv                               # NR + the shipped rate estimator
    stewart-fk input=legs.csv out=poses.csv run=<run id | models:/stewart-fk@champion>        # hybrid
    stewart-fk input=legs.parquet out=poses.parquet solver=learned run=<…>
    stewart-fk input=legs.csv out=poses.csv run=<filter run id | filter.npz>  # NR + your own filter

Without ``run=``, NR gives the pose and the rate estimator the package ships for the encoder's resolution its
rates; where none applies (another resolution), the classical filters tuned for the nearest step of the
package's table do (:mod:`stewart.deploy.classical`, 0.5–200 µm at 0.02 s), and where neither does (another
time step), causal Savitzky-Golay over NR's poses; one line on stderr says which and why. That path loads
neither torch nor Lightning. The resolution is read from the log (:func:`stewart.deploy.leg_log.read_encoder`:
its lengths move in whole steps), and printed; a log with no visible step reads as the step its noise would be.
``resolution_um=`` states it instead, and the command exits 2 where the log's own step contradicts it.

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
from stewart.deploy.leg_log import LENGTHS, EncoderReading, check_log, read_encoder, read_log


@hydra_command("stewart-fk", config_name="fk", spec=FKSpec, app=False)  # quick: no Hydra app around a plain run
def main(cfg: DictConfig) -> None:
    """Solve FK over a log; write the table and print a throughput line."""
    spec = FKSpec.from_config(cfg)
    started = time.perf_counter()
    log = read_log(Path(spec.input))
    kept, dt, has_rates = check_log(log, spec.nan)
    if spec.run is None:
        out, solver, said = default_solve(spec, log, kept, dt, has_rates)
    else:
        (out, solver), said = model_solve(spec, log), "a model's rates"
    write_table(out, Path(spec.out))
    if spec.plot:
        from stewart.deploy.fk_plot import plot_log, plot_title  # matplotlib loads only for a plot

        title = plot_title(Path(spec.input), said, solver)
        print(f"stewart-fk: plot {plot_log(out, Path(spec.plot), title, dt, spec.pose_window, spec.pose_order)}")
    seconds = time.perf_counter() - started
    skipped = int(out["skipped"].sum())
    listed = f" (rows {', '.join(map(str, np.flatnonzero(out['skipped'])[:10]))}{'…' if skipped > 10 else ''})"
    print(
        f"{len(out)} rows in {seconds:.2f} s ({len(out) / seconds:.3g} rows/s) with solver={solver} → {spec.out};"
        f" {int(out['fallback'].sum())} fallback, {int(out['warming_up'].sum())} warming up,"
        f" {int(out['guarded'].sum())} guarded,"
        f" {int(out['out_of_stroke'].sum())} out of stroke,"
        f" {skipped} skipped{listed if skipped else ''}; max residual {out['residual'].max():.3g} m"
    )


def default_solve(
    spec: FKSpec, log: pd.DataFrame, kept: np.ndarray, dt: float, has_rates: bool
) -> tuple[pd.DataFrame, str, str]:
    """NR on `spec.platform` and, for a checked log (its `kept` rows, time step `dt` s) without leg rates, the
    shipped rate estimator for the encoder's step (``pose_rates=estimator``), or the classical fallback's filters,
    or savgol where neither applies, saying why on stderr; the solver's name for the summary, and what the log
    said of its encoder."""
    from stewart.deploy.classical import classical_filter
    from stewart.deploy.log_fk import solve_log
    from stewart.deploy.shipped import shipped_estimator

    if spec.solver in ("hybrid", "learned"):
        raise ValueError(f"solver={spec.solver} needs a trained model: run=<run id, models:/… URI or .ckpt>")
    estimator, said = None, "its leg rates given"
    if spec.pose_rates == "estimator" and not has_rates:
        reading = read_encoder(log[LENGTHS].to_numpy(dtype=np.float64), kept)
        resolution = stated_resolution(spec.resolution_um, reading)
        solver = f"newton + rate estimator ({resolution:g} µm)"
        said = reading.describe() + (f"; resolution_um={resolution:g} used" if spec.resolution_um else "")
        print(f"stewart-fk: {said}")
        if warning := reading.warning():
            print(f"stewart-fk: {warning}", file=sys.stderr)
        estimator, reason = shipped_estimator(resolution, dt)
        if estimator is None:
            estimator, named = classical_filter(resolution, dt, spec.platform)
            savgol = (
                f"causal Savitzky-Golay over NR's poses (pose_window={spec.pose_window}, pose_order={spec.pose_order})"
            )
            said_why = (
                f"{reason}: pose rates from {named}"
                if estimator
                else f"{reason}, and {named}: pose rates from {savgol}"
            )
            print(f"stewart-fk: {said_why}", file=sys.stderr)
            solver = "newton + classical filters"
    out = solve_log(spec, log, spec.platform, pose_filter=estimator)
    return out, solver if estimator else "newton", said


def stated_resolution(stated: float | None, reading: EncoderReading) -> float:
    """The encoder's step (µm): `stated`, or the log's own (or its noise's) where none is; ValueError where the log
    moves in steps that contradict the stated one."""
    from stewart.deploy.shipped import STEP_RTOL

    if stated is None:
        return reading.equivalent_step_um
    if reading.step_um is not None and not np.isclose(stated, reading.step_um, rtol=STEP_RTOL, atol=0.0):
        raise ValueError(
            f"resolution_um={stated:g}, but {reading.describe()}: drop resolution_um= to use the log's,"
            " or check the log"
        )
    return stated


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
