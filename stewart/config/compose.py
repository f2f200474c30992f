"""Composing ``conf/`` with Hydra's compose API, and checking a command line's overrides before Hydra runs."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import ConfigCompositionException
from omegaconf import DictConfig
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

from stewart.config import schemas  # noqa: F401 - registers the schemas that compose types against
from stewart.core.paths import CONF_DIR


def check_overrides(
    overrides: Sequence[str],
    config_name: str,
    multirun: bool,
    check: Callable[[DictConfig], object] | None = None,
) -> DictConfig:
    """Compose `overrides` as Hydra would (with ``--multirun``, each sweep value with the others at their first),
    and pass each composed config to `check` (a spec's ``from_config``, say); Hydra's, the schema's or `check`'s
    error if one is bad. ``hydra.*`` overrides are Hydra's own, left to it. Returns the last config composed:
    the run's, without ``--multirun``."""

    parsed = [o for o in OverridesParser.create().parse_overrides(list(overrides)) if not o.is_hydra_override()]
    variants = [tuple(o.input_line for o in parsed)]
    if multirun:
        choices = [
            [f"{o.get_key_element()}={v}" for v in o.sweep_string_iterator()]
            if o.is_sweep_override()
            else [o.input_line]
            for o in parsed
        ]
        first = [values[0] for values in choices]
        spread = {(*first[:k], v, *first[k + 1 :]) for k, values in enumerate(choices) for v in values}
        variants = sorted(spread) or [()]
    for variant in variants:
        cfg = compose(list(variant), config_name)
        if check is not None:
            check(cfg)
    return cfg


def has_hydra_overrides(overrides: Sequence[str]) -> bool:
    """Whether any of `overrides` is Hydra's own (``hydra.run.dir=…``, ``hydra/launcher=joblib``)."""
    return any(o.is_hydra_override() for o in OverridesParser.create().parse_overrides(list(overrides)))


def compose(overrides: Sequence[str] = (), config_name: str = "config") -> DictConfig:
    """The composed ``conf/<config_name>.yaml`` with Hydra command-line style `overrides` (``data=smoke``).

    A value of the wrong type for its key, or a key its group's option lacks (``model.window`` of a pose
    network), is a ValueError naming the key; an unknown config option is Hydra's own error.
    """
    if GlobalHydra.instance().is_initialized():  # inside a command, whose Hydra already searches conf/
        return _compose(overrides, config_name)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="stewart"):
        return _compose(overrides, config_name)


def _compose(overrides: Sequence[str], config_name: str) -> DictConfig:
    try:
        return hydra_compose(config_name=config_name, overrides=list(overrides))
    except ConfigCompositionException as error:
        cause = error.__cause__
        if isinstance(cause, ValidationError):
            raise ValueError(f"{cause.full_key}: {cause.msg.splitlines()[0]}") from error
        kind = getattr(cause, "object_type", None)
        if isinstance(cause, ConfigAttributeError | ConfigKeyError) and dataclasses.is_dataclass(kind):
            known = ", ".join(f.name for f in dataclasses.fields(kind))
            raise ValueError(f"{cause.full_key}: no such key in a {kind.__name__} (its keys: {known})") from error
        raise
