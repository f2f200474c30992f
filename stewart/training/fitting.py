"""Fitting a Lightning module into an MLflow run: checkpoints copied into the run as they are written, early
stopping on the validation loss, and resuming from the run's last checkpoint on any host."""

from __future__ import annotations

import math
import signal
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import mlflow
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import MLFlowLogger
from lightning.pytorch.utilities.exceptions import SIGTERMException
from mlflow.exceptions import MlflowException

from stewart.config.schemas import RunSpec
from stewart.core.errors import Stopped, stopped
from stewart.core.paths import PROJECT_ROOT
from stewart.tracking.store import BEST, CHECKPOINTS, LAST
from stewart.training.interrupts import Interrupt

RUNS_DIR = PROJECT_ROOT / ".cache" / "runs"  # local checkpoints, by MLflow run id, for resuming


class RunLogger(MLFlowLogger):
    """Lightning's MLflow logger into an open run, which it leaves open when fitting ends: the run's own context
    (:func:`~stewart.tracking.runs.tracked_run`) ends it once the scores and artifacts that follow are in, so a
    run killed while scoring is never FINISHED without them."""

    def finalize(self, status: str = "success") -> None:
        """Nothing to do: checkpoints reach the run as they are written (MlflowCheckpoint), the status later."""


@dataclass(frozen=True)
class Fitted:
    """What training left: the best checkpoint, the epochs run and the monitored validation loss of the best."""

    best_checkpoint: Path
    epochs: int
    best_score: float  # val/loss (normalised); NaN if never validated


@dataclass(frozen=True)
class Trained:
    """What a training gives back: its MLflow run's id, and the metrics it logged (the test split's, and the
    best checkpoint's validation loss)."""

    run_id: str
    metrics: dict[str, float]


def fit(
    spec: RunSpec,
    datamodule: L.LightningDataModule,
    model: L.LightningModule,
    run_id: str,
    callbacks: Sequence[Callback] = (),
    resume: bool = False,
    reload_every_epoch: bool = False,
) -> Fitted:
    """Fit with Lightning into MLflow run `run_id` (from its last checkpoint if `resume`); log both checkpoints.
    With `reload_every_epoch` the training loader is asked for again each epoch (fresh noise, say)."""
    run_dir = RUNS_DIR / run_id
    last = run_dir / LAST
    if resume:
        _fetch_checkpoints(run_id, run_dir)
    checkpoints = MlflowCheckpoint(
        run_id, dirpath=run_dir, filename=Path(BEST).stem, monitor="val/loss", save_last=True
    )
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
        logger=RunLogger(tracking_uri=spec.logger.uri, run_id=run_id),
        deterministic=spec.trainer.deterministic,
        enable_progress_bar=spec.trainer.progress_bar,
        enable_model_summary=False,
        log_every_n_steps=1,
        default_root_dir=run_dir,
        accelerator=spec.trainer.accelerator,
        devices=spec.trainer.device_count,
        precision=spec.trainer.precision,
        reload_dataloaders_every_n_epochs=int(reload_every_epoch),
    )
    try:
        trainer.fit(model, datamodule=datamodule, ckpt_path=str(last) if resume else None)
    except SIGTERMException:  # Lightning's own answer to SIGTERM: taken as Ctrl-C is, the run ends KILLED
        raise Stopped(signal.SIGTERM) from None
    except SystemExit as leaving:  # Lightning's answer to a Ctrl-C raised inside a step (a second one): exit(1)
        if isinstance(leaving.__context__, KeyboardInterrupt):
            raise stopped(leaving.__context__) from None
        raise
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

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """The state a checkpoint saved, its files' paths moved into this callback's folder. A run resumed on
        another host, or after its local folder was lost, finds them there (fit fetches them); Lightning would
        otherwise keep the old host's best path, or drop the rest of the state when the folder differs."""
        here = Path(str(self.dirpath))

        def moved(path: str) -> str:
            return str(here / Path(path).name) if path else path

        super().load_state_dict(
            state_dict
            | {
                "dirpath": self.dirpath,
                "best_model_path": moved(state_dict["best_model_path"]),
                "kth_best_model_path": moved(state_dict.get("kth_best_model_path", "")),
                "last_model_path": moved(state_dict.get("last_model_path", "")),
                "best_k_models": {moved(path): score for path, score in state_dict.get("best_k_models", {}).items()},
            }
        )

    def upload(self) -> None:
        """Copy into the run every checkpoint file written or rewritten since the last upload."""
        client = mlflow.MlflowClient()
        for path in sorted(Path(str(self.dirpath)).glob("*.ckpt")):
            stamp = path.stat().st_mtime_ns
            if self._sent.get(path.name) != stamp:
                client.log_artifact(self.run_id, str(path), CHECKPOINTS)
                self._sent[path.name] = stamp


def _fetch_checkpoints(run_id: str, run_dir: Path) -> None:
    """Bring from MLflow the run's last checkpoint, and its best, where this machine has none of its own."""
    run_dir.mkdir(parents=True, exist_ok=True)
    for name, required in ((LAST, True), (BEST, False)):
        if (run_dir / name).exists():
            continue
        with tempfile.TemporaryDirectory(dir=run_dir) as download:
            try:
                local = mlflow.artifacts.download_artifacts(
                    run_id=run_id, artifact_path=f"{CHECKPOINTS}/{name}", dst_path=download
                )
            except (MlflowException, OSError) as error:
                if required:
                    raise FileNotFoundError(f"run {run_id} has no last checkpoint to resume from") from error
                continue  # never validated: no best yet
            Path(local).replace(run_dir / name)


class StopOnInterrupt(Callback):
    """Ends training at the next batch once Ctrl-C was pressed; `train` then raises :class:`Stopped`. (Lightning adds
    its own SIGTERM handler beside the deferred one, and raises SIGTERMException, which `fit` turns into
    Stopped.)"""

    def __init__(self, interrupt: Interrupt) -> None:
        self.interrupt = interrupt

    def on_train_batch_end(self, trainer: L.Trainer, *_args: object) -> None:
        if self.interrupt.requested:
            trainer.should_stop = True
