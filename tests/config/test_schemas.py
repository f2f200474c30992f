"""The config: every option of every group composes and validates, each group is typed by its schema, and
every value is defined in exactly one place."""

import dataclasses
import typing
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from stewart.config.compose import compose
from stewart.config.schemas import SCHEMAS, EvaluateSpec, RunSpec
from stewart.core.paths import CONF_DIR
from stewart.core.sensors import SENSORS
from stewart.core.trajectories import FAMILIES

GROUPS = sorted(p.name for p in CONF_DIR.iterdir() if p.is_dir() and p.name != "experiment")


OPTIONS = [(group, path.stem) for group in GROUPS for path in sorted((CONF_DIR / group).glob("*.yaml"))]


PRESETS = sorted(path.stem for path in (CONF_DIR / "experiment").glob("*.yaml"))


def schema_classes() -> set[type]:
    """The root schemas, the trajectory families, the sensor models and every spec dataclass nested in them."""
    found, pending = set(), [*SCHEMAS.values(), *FAMILIES.values(), *SENSORS.values()]
    while pending:
        cls = pending.pop()
        found.add(cls)
        pending += [t for t in typing.get_type_hints(cls).values() if dataclasses.is_dataclass(t) and t not in found]
    return found


def test_every_group_has_options_and_every_preset_is_found():
    assert {"platform", "trajectory", "data", "model", "loss", "optim", "trainer", "logger", "eval"} <= set(GROUPS)
    assert {"paper", "smoke", "best"} <= set(PRESETS)


@pytest.mark.parametrize(("group", "option"), OPTIONS)
def test_every_option_of_every_group_composes_typed_and_validates(group, option):
    """Through each root config that has the group: conf/config.yaml, conf/evaluate.yaml or both."""
    roots = [(RunSpec, "config", []), (EvaluateSpec, "evaluate", ["run=some-run"])]
    used = [(schema, name, extra) for schema, name, extra in roots if group in typing.get_type_hints(schema)]
    if group == "sensor":  # a suite's sensor models: composed into the generalization suite
        cfg = compose(["run=r", "suite=generalization", f"+sensor@suite.sensors.probe={option}"], "evaluate")
        assert type(EvaluateSpec.from_config(cfg).suite.sensors["probe"]).__name__.lower().startswith(option)
        return
    assert used, f"no root config has the group {group}"
    for schema, name, extra in used:
        cfg = compose([f"{group}={option}", *extra], config_name=name)
        hint = typing.get_args(typing.get_type_hints(schema)[group]) or (typing.get_type_hints(schema)[group],)
        assert issubclass(OmegaConf.get_type(cfg[group]), hint[0])  # its schema, or a subclass (a family, say)
        assert dataclasses.is_dataclass(getattr(schema.from_config(cfg), group))


@pytest.mark.parametrize("preset", PRESETS)
def test_every_experiment_preset_composes_and_validates(preset):
    spec = RunSpec.from_config(compose([f"experiment={preset}"]))
    assert spec.preset == preset
    # every value the preset file sets is the value the run gets
    text = (CONF_DIR / "experiment" / f"{preset}.yaml").read_text()
    values = leaves(yaml.safe_load(text))
    assert values, f"experiment={preset} sets nothing of its own"
    composed = OmegaConf.create(dataclasses.asdict(spec))
    for key, value in values.items():
        got = OmegaConf.select(composed, key)
        assert (list(got) if isinstance(value, list) else got) == value, f"experiment={preset}: {key}"


def test_a_spec_is_sealed_once_validated():
    spec = RunSpec.from_config(compose())
    with pytest.raises(dataclasses.FrozenInstanceError, match="hidden_size"):
        spec.model.hidden_size = 64  # type: ignore[misc]
    assert dataclasses.replace(spec.model, hidden_size=64).hidden_size == 64


def test_a_missing_value_is_an_error_naming_the_key():
    with pytest.raises(ValueError, match="run is missing"):
        EvaluateSpec.from_config(compose(config_name="evaluate"))


@pytest.mark.parametrize("schema", sorted(schema_classes(), key=lambda cls: cls.__name__), ids=lambda c: c.__name__)
def test_no_schema_field_has_a_default_of_its_own(schema):
    """Values live in conf/ only: a default in the dataclass would be a second place for them."""
    with_default = [
        f.name
        for f in dataclasses.fields(schema)
        if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
    ]
    assert not with_default


def leaves(mapping: dict, prefix: str = "") -> dict[str, object]:
    """{"data.n_trajectories": 3000, …}: the dotted keys a YAML file sets, defaults lists left out."""
    found: dict[str, object] = {}
    for key, value in mapping.items():
        if key == "defaults":
            continue
        if isinstance(value, dict):
            found |= leaves(value, f"{prefix}{key}.")
        else:
            found[f"{prefix}{key}"] = value
    return found


def parents(path: Path) -> list[str]:
    """The sibling options a group option builds on (its schema and placed members are not options)."""
    entries = (yaml.safe_load(path.read_text()) or {}).get("defaults", [])
    return [e for e in entries if isinstance(e, str) and (path.parent / f"{e}.yaml").is_file()]


def base_of(path: Path) -> tuple[list[str], str]:
    """The overrides that compose what `path` builds on, and where its keys sit in the composed config."""
    group = path.parent.name
    if group == "experiment":  # a preset's base: the preset it extends (or the paper's, which sets only its name),
        # with the groups it swaps in
        entries = yaml.safe_load(path.read_text()).get("defaults", [])
        swaps = [f"{key.split('/')[-1]}={value}" for e in entries if isinstance(e, dict) for key, value in e.items()]
        base = [f"experiment={e}" for e in entries if isinstance(e, str)] or ["experiment=paper", "preset=base"]
        return [*base, *swaps], ""
    (parent,) = parents(path)  # a derived option of its group builds on one sibling option
    return [f"{group}={parent}"], f"{group}."


DERIVED = [path for path in sorted(CONF_DIR.glob("*/*.yaml")) if path.parent.name == "experiment" or parents(path)]


@pytest.mark.parametrize("path", DERIVED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_preset_or_derived_option_sets_only_what_differs_from_its_base(path):
    """A value restated equal to the one it overrides is defined in two places."""
    overrides, prefix = base_of(path)
    base = OmegaConf.to_container(compose(overrides), resolve=True)
    restated = []
    for key, value in leaves(yaml.safe_load(path.read_text())).items():
        node = base
        for part in f"{prefix}{key}".split("."):
            node = node.get(part, KeyError) if isinstance(node, dict) else KeyError  # a key its base lacks is new
        if node == value:
            restated.append(key)
    assert not restated, f"{path.relative_to(CONF_DIR)} restates {restated} unchanged"
