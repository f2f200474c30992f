"""The house: subpackages by layer, each importing only from below, no circle, no oversized module, and a core
that runs without torch."""

import subprocess
import sys

from stewart.bench.house import LEGACY_ALIASES, MAX_LINES, RANK, House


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


def test_the_errors_module_is_a_leaf():
    assert House().imports["stewart.core.errors"] == set()


def torch_loaded_by(modules: list[str]) -> str:
    """The torch and Lightning modules a fresh interpreter has loaded after importing `modules`, as printed."""
    code = (
        f"import sys; import {', '.join(modules)}; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'lightning', 'pytorch_lightning')))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    return loaded.stdout.strip()


def test_the_core_imports_without_torch_or_lightning():
    assert torch_loaded_by([m for m in House().modules if House().layer(m) == "core"]) == "[]"


def test_the_configs_and_the_train_and_data_commands_load_without_torch_so_a_bad_override_is_answered_first():
    config = [m for m in House().modules if House().layer(m) == "config"]
    assert torch_loaded_by([*config, "stewart.commands.train", "stewart.commands.data"]) == "[]"
