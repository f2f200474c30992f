"""Where the Hydra config tree lives, composing it, and building typed configs from its groups."""

from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeVar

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
