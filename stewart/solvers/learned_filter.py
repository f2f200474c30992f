"""NR + a learned causal filter: the pose from Newton-Raphson on the measured lengths, the pose rate and
acceleration from a filter fitted to motion over NR's last W poses (docs/evaluation.md, "Where learning pays").

The estimator for a platform that measures its leg lengths alone: NR gives the pose to the encoder's
resolution, and the filter turns its history into rates. ``track`` works on whole sequences; ``stream()``
keeps the last W poses in a ring buffer and, until it holds W, estimates with the filter's Savitzky-Golay
fallback and says so (``warming_up``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import mlflow
import numpy as np

from stewart.core.channels import Motion
from stewart.core.kinematics import NR_MAX_ITER, NR_TOL, PlatformSpec, forward_kinematics
from stewart.core.sampling import DT_RTOL
from stewart.core.window_filter import WindowStepper
from stewart.model.pose_filters import LSTMStepper, PoseFilter, read_pose_filter
from stewart.model.specs import NETWORKS
from stewart.solvers.newton import NewtonFK
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import get_run, is_checkpoint, source_run

FILTER_ARTIFACT = "filter/filter.npz"  # where a filter run keeps its filter


@dataclass
class LearnedFilterFK:
    """NR tracking of length sequences and `filter` (a window filter or a pose LSTM) on its poses; every
    estimate uses past samples only."""

    platform: PlatformSpec
    filter: PoseFilter
    tol: float = NR_TOL
    max_iter: int = NR_MAX_ITER

    @property
    def dt(self) -> float:
        """The sample interval (s) the filter was fitted at: it applies at this one only."""
        return self.filter.dt

    def check_dt(self, dt: float, key: str = "data.dt") -> None:
        """ValueError naming `key` unless `dt` is the filter's sample interval."""
        if not np.isclose(dt, self.dt, rtol=DT_RTOL, atol=0.0):
            raise ValueError(f"{key}={dt:g} s, but the filter was fitted at {self.dt:g} s: refit it at this rate")

    def track(self, lengths: np.ndarray, initial_pose: np.ndarray) -> Motion:
        """Length sequences (N, T, 6), NR's first step from `initial_pose` (N, 6) -> pose, rate, acceleration
        (N, T, 6) each, causally; a window filter's first W - 1 steps' rates from its Savitzky-Golay fallback."""
        pose = NewtonFK(self.platform, initial_pose=initial_pose, tol=self.tol, max_iter=self.max_iter).poses(lengths)
        return (pose, *self.filter.apply(pose))

    def stream(self, initial_pose: np.ndarray | None = None) -> FilterStepper:
        """A stepper whose first NR step starts from `initial_pose` (6,), home if not given."""
        start = self.platform.home_pose if initial_pose is None else np.asarray(initial_pose, dtype=np.float64)
        return FilterStepper(self, start.copy())

    def save(self, path: Path) -> Path:
        """The filter and the platform it was fitted on, to `path` (.npz)."""
        return self.filter.save(path, platform=asdict(self.platform))

    @classmethod
    def read(cls, path: Path) -> LearnedFilterFK:
        """What :meth:`save` wrote."""
        pose_filter, meta = read_pose_filter(path)
        return cls(PlatformSpec.from_config(meta["platform"]), pose_filter)

    @classmethod
    def load(cls, reference: str, logger: LoggerSpec) -> LearnedFilterFK:
        """From a saved filter (.npz), a filter run's id, or a registry URI naming one (``models:/name@alias``)."""
        if reference.endswith(".npz") or Path(reference).is_file():
            if not Path(reference).is_file():
                raise FileNotFoundError(f"no filter file {reference}")
            return cls.read(Path(reference))
        run_id = source_run(logger, reference)
        run = get_run(logger, run_id)
        if run.data.params.get("model.name", "lstm") in NETWORKS:
            raise ValueError(
                f"run {run_id} trained a pose network (model={run.data.params['model.name']}), not a filter"
            )
        try:
            local = mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=FILTER_ARTIFACT)
        except Exception as error:
            raise LookupError(f"run {run_id} holds no filter ({FILTER_ARTIFACT}): it is not a filter run") from error
        return cls.read(Path(local))


@dataclass
class FilterStepper:
    """One servo tick at a time: NR from the previous pose, then the filter's own stepper on NR's pose (a
    ring buffer of the last W poses, or the LSTM's state)."""

    fk: LearnedFilterFK
    pose: np.ndarray
    converged: bool = True
    filter_stepper: WindowStepper | LSTMStepper = field(init=False)

    def __post_init__(self) -> None:
        self.filter_stepper = self.fk.filter.stepper()

    @property
    def warming_up(self) -> bool:
        """Whether the last estimate came from the Savitzky-Golay fallback: fewer than W poses so far."""
        return self.filter_stepper.warming_up

    def step(self, lengths: np.ndarray) -> Motion:
        """Leg lengths (6,) -> pose, rate, acceleration (6,) each."""
        fk = self.fk
        result = forward_kinematics(fk.platform, lengths, self.pose, fk.tol, fk.max_iter)
        self.pose, self.converged = result.pose, bool(result.converged)  # a failed step keeps its last iterate
        return (self.pose.copy(), *self.filter_stepper.push(self.pose))


def is_filter_run(reference: str, logger: LoggerSpec) -> bool:
    """Whether `reference` names a causal filter (a saved .npz, or a run that fitted one) rather than a network."""
    if reference.endswith(".npz"):
        return True
    if is_checkpoint(reference):
        return False
    return get_run(logger, source_run(logger, reference)).data.params.get("model.name") not in NETWORKS
