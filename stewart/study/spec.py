"""A sweep file of ``sweeps/`` (:class:`SweepSpec`): what a study varies, what it optimises, on top of which
overrides; and what its trials' configs and Optuna distributions are. It loads without the trainer, so a command
checks a sweep before torch loads."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution, IntDistribution

from stewart.core.paths import PROJECT_ROOT
from stewart.core.spec import Spec, load_spec

SAMPLERS = ("grid", "tpe")
DEFAULT_STORAGE = f"sqlite:///{PROJECT_ROOT / 'optuna.db'}"
PARENT_RUN_ATTR = "mlflow_parent_run_id"  # the study's MLflow parent run, among its user attributes
TRIAL_RUN_ATTR = "mlflow_run_id"  # a trial's MLflow run, among its user attributes


@dataclass
class SweepSpec(Spec):
    """One sweep file of sweeps/: what to vary, what to optimise, on top of which overrides.

    `space` maps an override key to a list of values (grid) or to {low, high,
    log, int} (TPE). The defaults below are the sweep file format's: a file may
    leave those keys out.
    """

    study: str
    sampler: str
    metric: str
    direction: str = "minimize"
    space: dict[str, Any] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()
    seeds: tuple[int, ...] = (0,)
    n_trials: int | None = None  # TPE only
    pruning: bool = False  # TPE only: median pruner on the metric monitored by Lightning
    prune_monitor: str = "val/loss_pose"  # normalised pose MSE: comparable across loss weights

    def check(self) -> None:
        if self.sampler not in SAMPLERS:
            raise ValueError(f"sweep sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.direction not in ("minimize", "maximize"):
            raise ValueError(f"sweep direction must be minimize or maximize, got {self.direction!r}")
        if not self.space:
            raise ValueError("sweep space is empty: name at least one override to vary")
        if self.sampler == "grid":
            for key, values in self.space.items():
                if not isinstance(values, list | tuple) or not values:
                    raise ValueError(f"grid sweep space {key!r} must be a non-empty list of values, got {values!r}")
        elif not isinstance(self.n_trials, int) or self.n_trials < 1:
            raise ValueError(f"a tpe sweep needs n_trials ≥ 1, got {self.n_trials!r}")

    @classmethod
    def load(cls, path: str | Path) -> SweepSpec:
        """Read a sweep YAML file; an unknown key, a missing one or a bad value is an error naming it."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no sweep file {path}")
        raw = yaml.safe_load(path.read_text())
        if not isinstance(raw, dict):
            raise ValueError(f"{path} must hold a mapping")
        try:
            return load_spec(cls, raw, what="sweep")
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None

    def grid(self) -> list[dict[str, Any]]:
        """Every grid point, seed included, in a fixed order."""
        keys = list(self.space)
        points = itertools.product(*(self.space[k] for k in keys), self.seeds)
        return [dict(zip([*keys, "seed"], values, strict=True)) for values in points]


def overrides_of(spec: SweepSpec, params: Mapping[str, Any], extra: Sequence[str]) -> list[str]:
    """Hydra overrides of one trial: the sweep's base, the command line's, then the trial's own values."""
    return [*spec.overrides, *extra, *(f"{key}={value}" for key, value in params.items())]


def distributions(spec: SweepSpec) -> dict[str, BaseDistribution]:
    """The Optuna distribution of every parameter the sweep varies, the seed included."""
    space: dict[str, BaseDistribution] = {}
    for key, dist in spec.space.items():
        if isinstance(dist, list | tuple):
            space[key] = CategoricalDistribution(list(dist))
        elif dist.get("int"):
            space[key] = IntDistribution(dist["low"], dist["high"], log=dist.get("log", False))
        else:
            space[key] = FloatDistribution(dist["low"], dist["high"], log=dist.get("log", False))
    return space | {"seed": CategoricalDistribution(list(spec.seeds))}


def first_point(spec: SweepSpec) -> dict[str, Any]:
    """A point the sweep can draw, the seed included: each parameter's first choice, or its low end."""
    return {
        key: dist.choices[0] if isinstance(dist, CategoricalDistribution) else dist.low
        for key, dist in distributions(spec).items()
    }
