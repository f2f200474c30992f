"""Where the Hydra config tree lives, composing it, and building typed configs from its groups."""

import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from numbers import Real
from pathlib import Path
from typing import Any, ClassVar, Self, TypeVar

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig, OmegaConf

T = TypeVar("T")

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = PROJECT_ROOT / "conf"


def compose(overrides: Sequence[str] = ()) -> DictConfig:
    """The composed ``conf/config.yaml`` with Hydra command-line style `overrides` (``data=smoke``, ``seed=3``)."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="stewart"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def is_number(value: object) -> bool:
    """A finite real number, and not a bool."""
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def check_integer(name: str, value: object, minimum: int) -> None:
    """Raise ValueError naming config key `name` unless `value` is an integer ≥ `minimum`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer ≥ {minimum}, got {value!r}")


def check_number(name: str, value: object, minimum: float | None = None, *, strict: bool = False) -> None:
    """Raise ValueError naming `name` unless `value` is a finite number ≥ `minimum` (> with `strict`)."""
    bound = "" if minimum is None else f" {'>' if strict else '≥'} {minimum}"
    if not is_number(value) or (minimum is not None and (value < minimum or (strict and value == minimum))):
        raise ValueError(f"{name} must be a finite number{bound}, got {value!r}")


class GroupConfig:
    """Mixin for a frozen dataclass that one config group (`group`) builds."""

    group: ClassVar[str]

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | DictConfig) -> Self:
        """Build from the config group; unknown keys and bad values are errors naming the key."""
        return build_from_config(cls, cfg, cls.group)


def build_from_config(cls: type[T], cfg: Mapping[str, Any] | DictConfig, group: str) -> T:
    """Build the frozen dataclass `cls` from one config group; unknown keys are an error naming them.

    YAML lists become tuples, so the dataclass stays hashable and comparable.
    """
    values = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown {group} config key(s) {unknown}; expected a subset of {sorted(known)}")
    return cls(**{k: tuple(v) if isinstance(v, list | tuple) else v for k, v in values.items()})
