"""``stewart-train``: one composed config in, one complete MLflow run out (:func:`stewart.training.train.train`).

stewart-train                                    # the paper's experiment
stewart-train experiment=smoke                   # seconds
stewart-train --multirun model.num_layers=1,2,3,4 model.hidden_size=32,64
stewart-train resume=<run id>                    # continue an interrupted run
"""

from __future__ import annotations

from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from stewart.commands.entry import hydra_command
from stewart.config.schemas import RunSpec
from stewart.core.errors import Stopped


def how_to_resume(stop: Stopped) -> str:
    """The stop line's second half: the run it left KILLED and the command that resumes it."""
    if stop.run_id is None:
        return "no run had started yet"
    return f"run {stop.run_id} is KILLED; resume it with `stewart-train resume={stop.run_id}`"


@hydra_command("stewart-train", config_name="config", spec=RunSpec, on_stop=how_to_resume)
def main(cfg: DictConfig) -> float:
    """Hydra entry point; returns the test position RMSE so Hydra sweepers can read an objective (NaN for the rate
    estimator, whose pose is NR's). SIGTERM (a scheduler's) stops it as Ctrl-C does: the run ends KILLED, and the
    command with one line saying how to resume it, exit status 143 (130 for Ctrl-C)."""
    # the work's layers (torch, Lightning) load here, once the overrides are checked: see commands.entry
    from stewart.tracking.names import run_name
    from stewart.training.interrupts import terminate_as_interrupt
    from stewart.training.train import train

    hydra = HydraConfig.get()
    name = run_name(cfg.preset, cfg.model.name, cfg.seed, hydra.overrides.task)
    tags = None
    if hydra.mode == RunMode.MULTIRUN:  # a job: the child of its multirun's parent run
        from stewart.tracking.multirun import job_tags
        from stewart.tracking.spec import LoggerSpec

        folder = str(Path(hydra.sweep.dir).resolve())
        tags = job_tags(LoggerSpec.from_config(cfg.logger), folder, hydra.job.num, hydra.overrides.task)
    with terminate_as_interrupt():
        return train(cfg, tags=tags, name=name).metrics.get("test/rmse/position", float("nan"))


if __name__ == "__main__":
    main()
