"""``train(cfg)``: one composed config in, one complete MLflow run out."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager

import lightning as L
import mlflow
import torch
from lightning.pytorch.callbacks import Callback
from omegaconf import DictConfig, OmegaConf

from stewart.config.schemas import RunSpec
from stewart.data.loaders import TrajectoryDataModule
from stewart.model.module import ForwardKinematicsModel
from stewart.model.specs import learner_of
from stewart.tracking.names import run_name
from stewart.tracking.runs import tracked_run
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import run_tags
from stewart.training.filter import train_filter
from stewart.training.fitting import StopOnInterrupt, Trained, fit
from stewart.training.interrupts import deferred_interrupts
from stewart.training.rate_gate import train_rate_gate
from stewart.training.record import evaluate_and_log, run_params, stored_run_config


def train(
    cfg: DictConfig,
    callbacks: Sequence[Callback] = (),
    tags: Mapping[str, str] | None = None,
    name: str | None = None,
    on_start: Callable[[str], None] | None = None,
) -> Trained:
    """Train, evaluate the best checkpoint on the test split, log everything to MLflow; return the run's id and
    its test metrics.

    With ``cfg.resume`` set to a run id, the config stored with that run is used
    and training continues from its last checkpoint, in the same run. Extra
    Lightning `callbacks` (a pruner, say) join the trainer's own, and extra
    `tags` (a parent run, say) join the run's. A new run is called `name`, by default
    ``<preset>·<model> s<seed>`` (:func:`stewart.tracking.names.run_name`); `on_start` is given the run's id once
    it is open, before any step (a sweep's trial notes its run so, failed or not). The returned metrics also hold
    ``val/best_loss``, the monitored validation loss of the best checkpoint, and
    ``val/mse/<group>``, its physical validation MSE (comparable across loss weights).
    """
    run_id = str(cfg.resume) if cfg.get("resume") else None
    if run_id:
        cfg = stored_run_config(LoggerSpec.from_config(cfg.logger), run_id)
    spec = RunSpec.from_config(cfg)
    with torch_threads(spec.trainer.threads) as threads:
        # a run's minutes depend on its threads, and a null trainer.threads leaves them to torch (OMP_NUM_THREADS)
        tags = {"torch_threads": str(threads), **(tags or {})}
        name = name or run_name(spec.preset, spec.model.name, spec.seed)
        trainer = TRAINERS[learner_of(spec.model.name).role]
        return trainer(cfg, callbacks, tags, run_id, name, on_start)


@contextmanager
def torch_threads(threads: int | None) -> Iterator[int]:
    """torch's intra-op threads set to `threads` (None: left as they are) for the block, and put back after it, so
    that a training leaves its process as it found it; yields the number the block runs with."""
    before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        yield torch.get_num_threads()
    finally:
        torch.set_num_threads(before)


def _train_network(
    cfg: DictConfig,
    callbacks: Sequence[Callback],
    tags: Mapping[str, str] | None,
    run_id: str | None,
    name: str | None,
    on_start: Callable[[str], None] | None,
) -> Trained:
    spec = RunSpec.from_config(cfg)
    datamodule, model = build(spec)
    params = None if run_id else run_params(cfg)
    all_tags = run_tags(spec.preset) | dict(tags or {})
    with (
        tracked_run(spec.logger, name, params, all_tags, run_id, on_start) as run,
        deferred_interrupts() as ctrl_c,
    ):
        if not run_id:
            mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        stop = StopOnInterrupt(ctrl_c)
        fitted = fit(spec, datamodule, model, run.info.run_id, [*callbacks, stop], resume=bool(run_id))
        ctrl_c.check()
        metrics = evaluate_and_log(spec, datamodule.dataset, fitted, run.info.run_id)
        ctrl_c.check()
        return Trained(run.info.run_id, metrics)


# each learner's role -> what trains it (model/specs.py's LEARNERS says which role a model.name has)
TRAINERS = {"network": _train_network, "filter": train_filter, "rate_gate": train_rate_gate}


def build(spec: RunSpec) -> tuple[TrajectoryDataModule, ForwardKinematicsModel]:
    """Seed everything, then the data (built or loaded from the cache) and the untrained model on its normalisers."""
    L.seed_everything(spec.seed, workers=True, verbose=False)
    datamodule = TrajectoryDataModule(spec.platform, spec.trajectory, spec.data, spec.sensor, spec.seed)
    dataset = datamodule.dataset
    model = ForwardKinematicsModel.create(
        spec.model,
        spec.loss,
        spec.optim,
        dataset.input_normaliser,
        dataset.target_normaliser,
        spec.platform,
        spec.data.inputs,
        spec.sensor,
    )
    return datamodule, model
