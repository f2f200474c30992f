"""``stewart-fk``: forward kinematics over a user's own log of leg lengths.

    stewart-fk input=legs.csv out=poses.csv run=<run id | models:/stewart-fk@champion>        # hybrid
    stewart-fk input=legs.parquet out=poses.parquet solver=learned run=<…>
    stewart-fk input=legs.csv out=poses.csv solver=newton platform=paper                         # no model

The log's columns: :mod:`stewart.deploy.leg_log`; the output's: :mod:`stewart.deploy.log_fk`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import FKSpec
from stewart.core.atomic import write_table
from stewart.deploy.leg_log import check_log, read_log


@hydra_command("stewart-fk", config_name="fk", spec=FKSpec)
def main(cfg: DictConfig) -> None:
    """Solve FK over a log; write the table and print a throughput line."""
    spec = FKSpec.from_config(cfg)
    started = time.perf_counter()
    log = read_log(Path(spec.input))
    check_log(log, spec.nan)
    # the work's layers (torch, Lightning) load here, once the overrides, the spec and the log are checked
    from stewart.deploy.log_fk import solve_log
    from stewart.model.checkpoints import load_model
    from stewart.solvers.learned import LearnedFK
    from stewart.solvers.learned_filter import LearnedFilterFK, is_filter_run

    learned = filtered = None
    if spec.run is not None and is_filter_run(spec.run, spec.logger):  # NR's pose, the filter's rates
        filtered = LearnedFilterFK.load(spec.run, spec.logger)
    elif spec.solver != "newton":
        if spec.run is None:
            raise ValueError(f"solver={spec.solver} needs a trained model: run=<run id, models:/… URI or .ckpt>")
        learned = LearnedFK(load_model(spec.run, spec.logger))
    platform = learned.platform if learned else filtered.platform if filtered else spec.platform
    out = solve_log(spec, log, platform, learned, filtered)
    write_table(out, Path(spec.out))
    seconds = time.perf_counter() - started
    skipped = int(out["skipped"].sum())
    solver = "filter" if filtered else spec.solver
    listed = f" (rows {', '.join(map(str, np.flatnonzero(out['skipped'])[:10]))}{'…' if skipped > 10 else ''})"
    print(
        f"{len(out)} rows in {seconds:.2f} s ({len(out) / seconds:.3g} rows/s) with solver={solver} → {spec.out};"
        f" {int(out['fallback'].sum())} fallback, {int(out['out_of_stroke'].sum())} out of stroke,"
        f" {skipped} skipped{listed if skipped else ''}; max residual {out['residual'].max():.3g} m"
    )


if __name__ == "__main__":
    main()
