"""Where runs go: the ``logger`` config group's schema.

The default store is ``sqlite:///<project>/mlflow.db`` with artifacts under ``<project>/mlartifacts`` (MLflow 3
refuses the plain file store). The ``logger`` config group, or ``MLFLOW_TRACKING_URI``, points elsewhere.

This module does not import MLflow, so that every config is composed and checked before the tracking libraries
load: a command's mistake is answered without their start-up."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from stewart.core.paths import PROJECT_ROOT
from stewart.core.spec import Spec


@dataclass
class LoggerSpec(Spec):
    """Where runs go (`logger` config group, conf/logger/mlflow.yaml); None picks the defaults below."""

    group: ClassVar[str] = "logger"

    tracking_uri: str | None
    artifact_location: str | None
    experiment_name: str

    @property
    def uri(self) -> str:
        """The tracking URI in force: the config key, then the environment, then the project's sqlite file."""
        return self.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{PROJECT_ROOT / 'mlflow.db'}"

    @property
    def artifacts(self) -> str:
        """Artifact root URI for experiments this creates."""
        return Path(self.artifact_location or PROJECT_ROOT / "mlartifacts").resolve().as_uri()
