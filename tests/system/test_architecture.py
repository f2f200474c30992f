"""The house: subpackages by layer, each importing only from below, no circle, no oversized module, and a core
that runs without torch."""

import subprocess
import sys

from stewart.bench.house import (
    LEGACY_ALIASES,
    MAX_FMT_SKIPS,
    MAX_FUNCTION_LINES,
    MAX_LINES,
    MAX_PARAMETERS,
    RANK,
    House,
)
from tests.conftest import copy_of


def test_every_subpackage_has_a_rank_and_every_module_lives_in_one():
    house = House()
    layers = {house.layer(m) for m in house.modules} - {""}
    assert layers == set(RANK)
    assert [m for m in house.modules if house.layer(m) == ""] == ["stewart", *LEGACY_ALIASES]


def test_no_import_runs_back_up_a_layer_or_across_to_a_peer():
    assert House().upward() == []


def test_no_import_circle_between_modules():
    assert House().circles() == []


def test_no_module_is_over_the_limit():
    assert {m: n for m, n in House().lines.items() if n > MAX_LINES} == {}


def test_no_function_is_over_its_limits_of_lines_or_parameters():
    functions = House().functions
    assert {f: lines for f, (lines, _) in functions.items() if lines > MAX_FUNCTION_LINES} == {}
    assert {f: count for f, (_, count) in functions.items() if count > MAX_PARAMETERS} == {}


def test_the_formatter_is_skipped_only_for_a_few_aligned_tables():
    assert House().fmt_skips() <= MAX_FMT_SKIPS


def test_the_errors_module_is_a_leaf():
    assert House().imports["stewart.core.errors"] == set()


TORCH = ("torch", "lightning", "pytorch_lightning")


def loaded_by(modules: list[str], packages: tuple[str, ...] = TORCH) -> str:
    """The modules in `packages` (by default torch and Lightning; ``scipy.signal`` names a subpackage) that a fresh
    interpreter has loaded after importing `modules`, as printed."""
    code = (
        f"import sys; import {', '.join(modules)}; "
        f"print(sorted(m for m in sys.modules if any(f'{{m}}.'.startswith(f'{{p}}.') for p in {packages!r})))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    return loaded.stdout.strip()


def test_the_core_imports_without_torch_or_lightning():
    assert loaded_by([m for m in House().modules if House().layer(m) == "core"]) == "[]"


def test_the_configs_and_the_commands_load_without_torch_mlflow_or_scipy_signal_so_a_bad_override_is_answered_first():
    config = [m for m in House().modules if House().layer(m) == "config"]
    names = ("train", "data", "evaluate", "export", "register", "fk", "report", "benchmark")
    commands = [f"stewart.commands.{name}" for name in names]
    assert loaded_by([*config, *commands], (*TORCH, "mlflow", "scipy.signal")) == "[]"


def test_preparing_and_running_a_study_load_the_trainer_only_in_the_worker_that_trains():
    assert loaded_by(["stewart.study.sweep", "stewart.training.interrupts"]) == "[]"


# A mistake each command can tell from its arguments and the store, with the store its arguments name.
MISTAKES = {
    "train": ["experiment=smoke", "model.hidden_size=0"],
    "evaluate": ["run=nope", "{store}"],
    "export": ["run=nope", "out={tmp}/x", "{store}"],
    "register": ["run=nope", "{store}"],
    "report": ["best", "--best-run", "nope", "{store}"],
    "benchmark": ["realtime", "--lstm", "nope", "{store}"],
    "sweep": ["sweeps/search.yaml", "model.hiden_size=3"],
    "fk": ["input={tmp}/no_such_log.csv", "out={tmp}/poses.csv", "solver=newton"],
}


def test_a_commands_mistake_is_answered_before_torch_loads(tmp_path, blank_store):
    store = f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'm.db')}"
    calls = {name: [a.format(store=store, tmp=tmp_path) for a in argv] for name, argv in MISTAKES.items()}
    code = f"""
import importlib, sys
for name, argv in {calls!r}.items():
    sys.argv = [name, *argv]
    command = importlib.import_module(f"stewart.commands.{{name}}")
    try:
        command.main() if name in ("train", "evaluate", "export", "register", "fk") else command.main(argv)
    except SystemExit as exit:
        print(name, exit.code)
print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'lightning')))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert done.stdout.splitlines() == [f"{name} 2" for name in MISTAKES] + ["[]"], done.stderr


def test_stewart_fks_default_path_nr_and_the_shipped_estimator_loads_no_torch_lightning_or_matplotlib(tmp_path):
    code = f"""
import sys
import numpy as np, pandas as pd
from stewart.config.compose import compose
from stewart.core.kinematics import PlatformSpec, inverse_kinematics
platform = PlatformSpec.from_config(compose(["platform=paper"]).platform)
t = np.arange(600) * 0.02
pose = platform.home_pose + 0.02 * np.sin(0.3 * t)[:, None] * np.ones(6)
log = pd.DataFrame(np.round(inverse_kinematics(platform, pose) / 1e-5) * 1e-5, columns=[f"L{{k}}" for k in range(1, 7)])
log.insert(0, "t", t)
log.to_csv("{tmp_path / "legs.csv"}", index=False)
sys.argv = ["stewart-fk", "input={tmp_path / "legs.csv"}", "out={tmp_path / "poses.csv"}"]
from stewart.commands import fk
fk.main()
print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'lightning', 'matplotlib')))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert "with solver=newton + rate estimator (10 µm)" in done.stdout, done.stderr
    assert done.stdout.splitlines()[-1] == "[]"
