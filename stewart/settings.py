"""The composed config as typed, validated settings: one frozen dataclass a config group."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from omegaconf import DictConfig

from stewart.config import GroupConfig, check_integer, check_number
from stewart.data import DataSpec
from stewart.kinematics import Platform
from stewart.metrics import EvalSpec
from stewart.model import LossWeights, ModelSpec, OptimSpec
from stewart.tracking import LoggerSpec
from stewart.trajectories import SineTrajectories


@dataclass(frozen=True)
class TrainerSpec(GroupConfig):
    """How Lightning trains (`trainer` config group)."""

    group: ClassVar[str] = "trainer"

    max_epochs: int = 150  # Table 2
    gradient_clip_norm: float = 1.0  # Table 2: gradient threshold, L2 norm
    val_every_n_steps: int = 20  # Table 2: validation frequency, iterations
    patience: int = 30  # validations without improvement before stopping (MATLAB ValidationPatience; paper 20-50)
    deterministic: bool = True
    progress_bar: bool = True
    threads: int | None = None  # torch intra-op threads; None: torch's default

    def __post_init__(self) -> None:
        for key in ("max_epochs", "val_every_n_steps", "patience"):
            check_integer(f"trainer.{key}", getattr(self, key), 1)
        check_number("trainer.gradient_clip_norm", self.gradient_clip_norm, 0.0, strict=True)
        if self.threads is not None:
            check_integer("trainer.threads", self.threads, 1)


@dataclass(frozen=True)
class Settings:
    """The composed config, typed and validated, one field a config group."""

    platform: Platform
    trajectory: SineTrajectories
    data: DataSpec
    model: ModelSpec
    loss: LossWeights
    optim: OptimSpec
    trainer: TrainerSpec
    logger: LoggerSpec
    eval: EvalSpec
    seed: int
    preset: str

    @classmethod
    def from_config(cls, cfg: DictConfig) -> Settings:
        seed = cfg.seed
        check_integer("seed", seed, 0)
        return cls(
            Platform.from_config(cfg.platform),
            SineTrajectories.from_config(cfg.trajectory),
            DataSpec.from_config(cfg.data),
            ModelSpec.from_config(cfg.model),
            LossWeights.from_config(cfg.loss),
            OptimSpec.from_config(cfg.optim),
            TrainerSpec.from_config(cfg.trainer),
            LoggerSpec.from_config(cfg.logger),
            EvalSpec.from_config(cfg.eval),
            seed,
            str(cfg.preset),
        )
