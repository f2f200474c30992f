"""``train(cfg)`` and the ``stewart-train`` command: one composed config in, one complete MLflow run out.

stewart-train                                    # the paper's experiment
stewart-train experiment=smoke                   # seconds
stewart-train --multirun model.num_layers=1,2,3,4 model.hidden_size=32,64
stewart-train resume=<run id>                    # continue an interrupted run
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import hydra
import lightning as L
import mlflow
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import MLFlowLogger
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from stewart.config import CONF_DIR, PROJECT_ROOT
from stewart.data import TrajectoryDataModule
from stewart.evaluate import comparison_table, evaluate_split
from stewart.figures import save_figures
from stewart.model import ForwardKinematicsModel
from stewart.settings import Settings
from stewart.tracking import LoggerSpec, flatten, run_tags, stored_config, tracked_run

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
    settings = Settings.from_config(cfg)
    if settings.trainer.threads is not None:
        torch.set_num_threads(settings.trainer.threads)
    L.seed_everything(settings.seed, workers=True, verbose=False)
    datamodule = TrajectoryDataModule(settings.platform, settings.trajectory, settings.data, settings.seed)
    dataset = datamodule.dataset
    model = ForwardKinematicsModel.create(
        settings.model,
        settings.loss,
        settings.optim,
        dataset.input_normaliser,
        dataset.target_normaliser,
        settings.platform,
    )
    resolved = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(resolved, dict)
    params = None if run_id else flatten({k: v for k, v in resolved.items() if k != "resume"})
    all_tags = run_tags(settings.preset) | dict(tags or {})
    with tracked_run(settings.logger, params=params, tags=all_tags, run_id=run_id) as run:
        run_dir = RUNS_DIR / run.info.run_id
        last = run_dir / "last.ckpt"
        if run_id and not last.exists():
            _fetch_last_checkpoint(run_id, run_dir)
        checkpoints = ModelCheckpoint(dirpath=run_dir, filename="best", monitor="val/loss", save_last=True)
        trainer = L.Trainer(
            max_epochs=settings.trainer.max_epochs,
            gradient_clip_val=settings.trainer.gradient_clip_norm,
            gradient_clip_algorithm="norm",
            val_check_interval=settings.trainer.val_every_n_steps,
            check_val_every_n_epoch=None,  # count validation steps across epochs, as MATLAB does
            num_sanity_val_steps=0,
            callbacks=[checkpoints, EarlyStopping(monitor="val/loss", patience=settings.trainer.patience), *callbacks],
            logger=MLFlowLogger(tracking_uri=settings.logger.uri, run_id=run.info.run_id),
            deterministic=settings.trainer.deterministic,
            enable_progress_bar=settings.trainer.progress_bar,
            enable_model_summary=False,
            log_every_n_steps=1,
            default_root_dir=run_dir,
            accelerator="cpu",
        )
        if not run_id:
            mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        try:
            trainer.fit(model, datamodule=datamodule, ckpt_path=str(last) if run_id else None)
        finally:
            if last.exists():
                mlflow.log_artifact(str(last), "checkpoints")
        best_path = checkpoints.best_model_path or str(last)
        mlflow.log_artifact(best_path, "checkpoints")
        best = ForwardKinematicsModel.load_from_checkpoint(best_path, map_location="cpu")
        evaluation = evaluate_split(best, dataset, "test", settings.eval)
        validation = evaluate_split(best, dataset, "val", settings.eval)
        epoch_times = [m.value for m in mlflow.MlflowClient().get_metric_history(run.info.run_id, "epoch_time_s")]
        best_score = checkpoints.best_model_score
        metrics = {
            **evaluation.metrics,
            "val/best_loss": float(best_score) if best_score is not None else math.nan,
            **{f"val/mse/{group}": value for group, value in validation.mse.items()},
            "test/epochs": float(trainer.current_epoch),
            "test/median_epoch_time_s": float(np.median(epoch_times)) if epoch_times else math.nan,
        }
        mlflow.log_metrics({k: v for k, v in metrics.items() if math.isfinite(v)})
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            (folder / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
            evaluation.table.to_csv(folder / "accuracy.csv")
            save_figures(folder, run.info.run_id, evaluation, settings.data.dt)
            mlflow.log_artifacts(str(folder))
        print(f"\nMLflow run {run.info.run_id} ({settings.logger.uri})")
        print(comparison_table(evaluation.table).to_string())
    return metrics


def _fetch_last_checkpoint(run_id: str, run_dir: Path) -> None:
    """Bring the run's last checkpoint from MLflow when this machine has none."""
    try:
        mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path="checkpoints/last.ckpt", dst_path=str(run_dir))
    except (MlflowException, OSError) as error:
        raise FileNotFoundError(f"run {run_id} has no last checkpoint to resume from") from error
    (run_dir / "checkpoints" / "last.ckpt").replace(run_dir / "last.ckpt")


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    """Hydra entry point; returns the test position RMSE so Hydra sweepers can read an objective."""
    return train(cfg)["test/rmse/position"]


if __name__ == "__main__":
    main()
