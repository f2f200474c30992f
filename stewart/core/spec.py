"""Where the Hydra config tree lives, and typed, validated specs built from it.

A config group's values live only in its YAML files under ``conf/``. Its
dataclass (a :class:`Spec`) carries the types and the validation and no default
of its own: every field is required, so a value can come from ``conf/`` alone.
The composed config is typed against these dataclasses (:mod:`stewart.config.schemas`
registers them with Hydra), and :func:`load_spec` turns any mapping into one.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from numbers import Real
from typing import Any, ClassVar, Self, TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, MissingMandatoryValue, ValidationError

S = TypeVar("S", bound="Spec")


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


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    """Raise ValueError naming `name` unless `value` is one of `choices`."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")


class Spec:
    """Base of the dataclasses that configs build: one a config group (`group`), or a root config.

    Sequences are stored as tuples, then :meth:`check` validates, naming the
    offending key, and the spec is sealed: assigning a field afterwards raises
    FrozenInstanceError (``dataclasses.replace`` makes a changed copy). The
    dataclasses are not ``frozen=True`` because OmegaConf makes a frozen
    dataclass a read-only schema, into which Hydra cannot merge the YAML values.
    """

    group: ClassVar[str]

    def __post_init__(self) -> None:
        for item in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, item.name)
            if isinstance(value, list):
                setattr(self, item.name, tuple(value))
        self.check()
        object.__setattr__(self, "_sealed", True)

    def __setattr__(self, name: str, value: Any) -> None:
        if getattr(self, "_sealed", False):
            raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r} of a {type(self).__name__}")
        super().__setattr__(name, value)

    def check(self) -> None:
        """Raise ValueError naming the key of the first bad value."""

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | DictConfig) -> Self:
        """Build from a config group (typed or plain); unknown keys and bad values are errors naming the key."""
        return load_spec(cls, cfg)

    @classmethod
    def concrete(cls, cfg: Mapping[str, Any]) -> type[Spec]:
        """The class that builds `cfg`: this one, or for a polymorphic group the subclass `cfg` names."""
        return cls


class Polymorphic(Spec):
    """A spec whose config group holds several classes: the `name` key picks the one whose `kind` it is.

    The group's base dataclass declares `name` and a `registry` dict; each concrete subclass that sets
    `kind` is entered in it.
    """

    kind: ClassVar[str]
    registry: ClassVar[dict[str, type[Polymorphic]]]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "kind" in vars(cls):
            cls.registry[cls.kind] = cls

    def check(self) -> None:
        name = getattr(self, "name", None)
        if name != self.kind:
            raise ValueError(f"{self.group}.name {name!r} does not name this class ({self.kind!r})")

    @classmethod
    def concrete(cls, cfg: Mapping[str, Any]) -> type[Spec]:
        """The class that `cfg["name"]` picks; ValueError naming the key for an unknown name."""
        if hasattr(cls, "kind"):
            return cls
        name = cfg.get("name")
        if name not in cls.registry:
            raise ValueError(f"{cls.group}.name must be one of {tuple(cls.registry)}, got {name!r}")
        return cls.registry[name]


def load_spec(cls: type[S], cfg: Mapping[str, Any] | DictConfig, what: str | None = None) -> S:
    """The spec `cls` of the mapping `cfg`, typed against `cls` on the way.

    Raises ValueError naming the key for an unknown key, a missing one, or a
    value of the wrong type or out of range; `what` names the mapping in the
    unknown-key message (default: "<group> config").
    """
    group = getattr(cls, "group", "")
    try:
        typed = OmegaConf.merge(schema(cls, cfg), cfg)
        return OmegaConf.to_object(typed)  # type: ignore[return-value]
    except ConfigKeyError as error:
        known = sorted(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
        where = what or (f"{group} config" if group else "config")
        raise ValueError(f"unknown {where} key(s) [{_key('', error)!r}]; expected a subset of {known}") from None
    except MissingMandatoryValue as error:
        raise ValueError(f"{_key(group, error)} is missing: give it a value") from None
    except ValidationError as error:
        raise ValueError(f"{_key(group, error)}: {error.msg.splitlines()[0]}") from None


def schema(cls: type[Spec], cfg: Mapping[str, Any] | DictConfig) -> DictConfig:
    """The structured schema of `cls` for `cfg`: each polymorphic field, alone or as the values of a
    dict, typed by the subclass its value names (a trajectory family, say)."""
    cls = cls.concrete(cfg)
    node = OmegaConf.structured(cls)
    hints = typing.get_type_hints(cls)
    for name in (f.name for f in dataclasses.fields(cls)):  # type: ignore[arg-type]
        hint, value = hints[name], cfg.get(name)
        if not isinstance(value, Mapping | DictConfig):
            continue
        if _is_spec(hint):
            node[name] = schema(hint, value)
        elif typing.get_origin(hint) is dict and _is_spec(typing.get_args(hint)[1]):
            node[name] = {key: schema(typing.get_args(hint)[1], item) for key, item in value.items()}
    return node


def _is_spec(hint: object) -> bool:
    return isinstance(hint, type) and issubclass(hint, Spec)


def _key(group: str, error: ConfigKeyError | MissingMandatoryValue | ValidationError) -> str:
    """The dotted config key an OmegaConf error is about."""
    key = str(error.full_key or error.key or "")
    return f"{group}.{key}" if group and key else group or key
