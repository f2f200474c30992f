"""``train(cfg)``: one composed config in, one complete MLflow run out."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import lightning as L
import mlflow
import torch
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import MLFlowLogger
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from stewart.config.schemas import RunSpec
from stewart.core.paths import PROJECT_ROOT
from stewart.data.loaders import TrajectoryDataModule
from stewart.model.module import ForwardKinematicsModel
from stewart.model.specs import NETWORKS
from stewart.tracking.runs import tracked_run
from stewart.tracking.store import LoggerSpec, run_tags, stored_config
from stewart.training.filter import train_filter
from stewart.training.interrupts import StopOnInterrupt, deferred_interrupts
from stewart.training.record import Fitted, evaluate_and_log, run_params

RUNS_DIR = PROJECT_ROOT / ".cache" / "runs"  # local checkpoints, by MLflow run id, for resuming


def train(
    cfg: DictConfig, callbacks: Sequence[Callback] = (), tags: Mapping[str, str] | None = None
) -> dict[str, float]:
    """Train, evaluate the best checkpoint on the test split, log everything to MLflow; return the test metrics.

    With ``cfg.resume`` set to a run id, the config stored with that run is used
    and training continues from its last checkpoint, in the same run. Extra
    Lightning `callbacks` (a pruner, say) join the trainer's own, and extra
    `tags` (a parent run, say) join the run's. The returned dict also holds
    ``val/best_loss``, the monitored validation loss of the best checkpoint, and
    ``val/mse/<group>``, its physical validation MSE (comparable across loss weights).
    """
    run_id = cfg.get("resume")
    if run_id:
        cfg = stored_config(LoggerSpec.from_config(cfg.logger), str(run_id))
    spec = RunSpec.from_config(cfg)
    if spec.model.name not in NETWORKS:
        if run_id:
            raise ValueError(f"run {run_id} fitted a filter in closed form: there is nothing to resume, fit it again")
        return train_filter(cfg, tags)
    datamodule, model = build(spec)
    params = None if run_id else run_params(cfg)
    all_tags = run_tags(spec.preset) | dict(tags or {})
    with tracked_run(spec.logger, params=params, tags=all_tags, run_id=run_id) as run, deferred_interrupts() as ctrl_c:
        if not run_id:
            mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        stop = StopOnInterrupt(ctrl_c)
        fitted = fit(spec, datamodule, model, run.info.run_id, [*callbacks, stop], resume=bool(run_id))
        ctrl_c.check()
        metrics = evaluate_and_log(spec, datamodule.dataset, fitted, run.info.run_id)
        ctrl_c.check()
        return metrics


def build(spec: RunSpec) -> tuple[TrajectoryDataModule, ForwardKinematicsModel]:
    """Seed everything, then the data (built or loaded from the cache) and the untrained model on its normalisers."""
    if spec.trainer.threads is not None:
        torch.set_num_threads(spec.trainer.threads)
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


def fit(
    spec: RunSpec,
    datamodule: TrajectoryDataModule,
    model: ForwardKinematicsModel,
    run_id: str,
    callbacks: Sequence[Callback] = (),
    resume: bool = False,
) -> Fitted:
    """Fit with Lightning into MLflow run `run_id` (from its last checkpoint if `resume`); log both checkpoints."""
    run_dir = RUNS_DIR / run_id
    last = run_dir / "last.ckpt"
    if resume and not last.exists():
        _fetch_last_checkpoint(run_id, run_dir)
    checkpoints = MlflowCheckpoint(run_id, dirpath=run_dir, filename="best", monitor="val/loss", save_last=True)
    stopping = EarlyStopping(monitor="val/loss", patience=spec.trainer.patience)
    trainer = L.Trainer(
        max_epochs=spec.trainer.max_epochs,
        max_steps=-1 if spec.trainer.max_steps is None else spec.trainer.max_steps,  # -1: no step limit
        gradient_clip_val=spec.trainer.gradient_clip_norm,
        gradient_clip_algorithm="norm",
        val_check_interval=spec.trainer.val_every_n_steps,
        check_val_every_n_epoch=None,  # count validation steps across epochs, as MATLAB does
        num_sanity_val_steps=0,
        callbacks=[checkpoints, stopping, *callbacks],
        logger=MLFlowLogger(tracking_uri=spec.logger.uri, run_id=run_id),
        deterministic=spec.trainer.deterministic,
        enable_progress_bar=spec.trainer.progress_bar,
        enable_model_summary=False,
        log_every_n_steps=1,
        default_root_dir=run_dir,
        accelerator=spec.trainer.accelerator,
        devices=spec.trainer.device_count,
        precision=spec.trainer.precision,
    )
    try:
        trainer.fit(model, datamodule=datamodule, ckpt_path=str(last) if resume else None)
    finally:
        checkpoints.upload()  # whatever was written since the last validation, also when fit raised
    best = checkpoints.best_model_path or str(last)
    score = checkpoints.best_model_score
    return Fitted(Path(best), trainer.current_epoch, float(score) if score is not None else math.nan)


class MlflowCheckpoint(ModelCheckpoint):
    """A ModelCheckpoint that copies each checkpoint into the MLflow run as soon as it is written (at every
    validation), so a run killed on one host resumes from the store on any other."""

    def __init__(self, run_id: str, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.run_id = run_id
        self._sent: dict[str, int] = {}

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        super().on_validation_end(trainer, pl_module)
        self.upload()

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        super().on_train_epoch_end(trainer, pl_module)
        self.upload()

    def upload(self) -> None:
        """Copy into the run every checkpoint file written or rewritten since the last upload."""
        client = mlflow.MlflowClient()
        for path in sorted(Path(str(self.dirpath)).glob("*.ckpt")):
            stamp = path.stat().st_mtime_ns
            if self._sent.get(path.name) != stamp:
                client.log_artifact(self.run_id, str(path), "checkpoints")
                self._sent[path.name] = stamp


def _fetch_last_checkpoint(run_id: str, run_dir: Path) -> None:
    """Bring the run's last checkpoint from MLflow when this machine has none."""
    run_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=run_dir) as download:
        try:
            local = mlflow.artifacts.download_artifacts(
                run_id=run_id, artifact_path="checkpoints/last.ckpt", dst_path=download
            )
        except (MlflowException, OSError) as error:
            raise FileNotFoundError(f"run {run_id} has no last checkpoint to resume from") from error
        Path(local).replace(run_dir / "last.ckpt")
