"""The composed configs as typed, validated specs, and their schemas in Hydra's ConfigStore.

``conf/config.yaml`` (training, data, benchmarks, sweeps) is typed by
:class:`RunSpec` and ``conf/evaluate.yaml`` by :class:`EvaluateSpec`: each file's
defaults list starts with its schema, so Hydra checks every group's keys and
types as it composes, and :meth:`Spec.from_config` builds the validated specs.
The `trajectory`, `sensor` and `model` groups are polymorphic: each option's file
starts from its class's schema (``sine_schema``, ``encoder_schema``, ``lstm_schema``, …).
Importing this module registers the schemas; :mod:`stewart.config.compose` does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from hydra.core.config_store import ConfigStore

from stewart.core.kinematics import PlatformSpec
from stewart.core.metrics import EvalSpec
from stewart.core.sensors import SENSORS, SensorSpec, check_estimator
from stewart.core.spec import Spec, check_choice, check_integer, check_number
from stewart.core.trajectories import FAMILIES, TrajectorySpec
from stewart.data.spec import DataSpec
from stewart.data.suite import SuiteSpec
from stewart.model.specs import LEARNERS, LossSpec, ModelSpec, OptimSpec
from stewart.tracking.spec import LoggerSpec

ACCELERATORS = ("auto", "cpu", "gpu", "cuda", "mps")


PRECISIONS = ("32-true", "16-mixed", "bf16-mixed", "16-true", "bf16-true", "64-true")


@dataclass
class TrainerSpec(Spec):
    """How Lightning trains (`trainer` config group, conf/trainer/)."""

    group: ClassVar[str] = "trainer"

    max_epochs: int
    max_steps: int | None
    gradient_clip_norm: float
    val_every_n_steps: int
    patience: int
    deterministic: bool
    progress_bar: bool
    threads: int | None
    accelerator: str
    devices: str  # "auto" or a count
    precision: str | None

    @property
    def device_count(self) -> int | str:
        """`devices` as Lightning takes it."""
        return int(self.devices) if self.devices.isdigit() else self.devices

    def check(self) -> None:
        for key in ("max_epochs", "val_every_n_steps", "patience"):
            check_integer(f"trainer.{key}", getattr(self, key), 1)
        check_choice("trainer.accelerator", self.accelerator, ACCELERATORS)
        if self.devices != "auto" and not (self.devices.isdigit() and int(self.devices) >= 1):
            raise ValueError(f"trainer.devices must be auto or a count ≥ 1, got {self.devices!r}")
        if self.precision is not None:
            check_choice("trainer.precision", self.precision, PRECISIONS)
        check_number("trainer.gradient_clip_norm", self.gradient_clip_norm, 0.0, strict=True)
        if self.threads is not None:
            check_integer("trainer.threads", self.threads, 1)
        if self.max_steps is not None:
            check_integer("trainer.max_steps", self.max_steps, 1)


@dataclass
class RunSpec(Spec):
    """Everything one run is made of (conf/config.yaml): one field a config group, the seed and the preset."""

    platform: PlatformSpec
    trajectory: TrajectorySpec
    data: DataSpec
    sensor: SensorSpec
    model: ModelSpec
    loss: LossSpec
    optim: OptimSpec
    trainer: TrainerSpec
    logger: LoggerSpec
    eval: EvalSpec
    seed: int
    preset: str
    resume: str | None

    def check(self) -> None:
        check_integer("seed", self.seed, 0)
        self.trajectory.check_duration((self.data.n_steps - 1) * self.data.dt)
        self.sensor.check_steps(self.data.n_steps)


@dataclass
class EvaluateSpec(Spec):
    """What ``stewart-evaluate`` scores and where it writes (conf/evaluate.yaml)."""

    eval: EvalSpec
    logger: LoggerSpec
    run: str
    dataset: str | None
    out: str | None
    suite: SuiteSpec | None


@dataclass
class RegisterSpec(Spec):
    """Which run's model ``stewart-register`` registers, under which name and alias (conf/register.yaml)."""

    logger: LoggerSpec
    run: str
    name: str
    alias: str | None


@dataclass
class ExportSpec(Spec):
    """Which network ``stewart-export`` writes as ONNX, and where (conf/export.yaml)."""

    logger: LoggerSpec
    run: str
    out: str


SOLVERS = ("auto", "hybrid", "learned", "newton")
POSE_RATES = ("estimator", "savgol")


@dataclass
class FKSpec(Spec):
    """What ``stewart-fk`` solves, with which solver, and how it treats the log (conf/fk.yaml)."""

    logger: LoggerSpec
    platform: PlatformSpec
    input: str
    out: str
    solver: str
    run: str | None
    nan: str
    rates: str
    window: int
    order: int
    pose_window: int
    pose_order: int
    pose_rates: str
    resolution_um: float | None
    plot: str | None

    def check(self) -> None:
        check_choice("solver", self.solver, SOLVERS)
        check_choice("pose_rates", self.pose_rates, POSE_RATES)
        if self.resolution_um is not None:
            check_number("resolution_um", self.resolution_um, 0.0, strict=True)
        check_choice("nan", self.nan, ("stop", "skip"))
        check_estimator("", self.rates, self.window, self.order)
        check_estimator("pose_", self.rates, self.pose_window, self.pose_order)


SCHEMAS = {
    "run_schema": RunSpec,
    "evaluate_schema": EvaluateSpec,
    "register_schema": RegisterSpec,
    "export_schema": ExportSpec,
    "fk_schema": FKSpec,
}


for _name, _schema in SCHEMAS.items():
    ConfigStore.instance().store(name=_name, node=_schema)


# The trajectory, sensor and model groups are polymorphic: each option's YAML starts from its class's schema.
for _group, _classes in (("trajectory", FAMILIES), ("sensor", SENSORS), ("model", LEARNERS)):
    for _name, _spec in _classes.items():
        ConfigStore.instance().store(group=_group, name=f"{_name}_schema", node=_spec)
