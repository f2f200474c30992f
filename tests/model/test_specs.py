"""Every ``model.name`` is one kind of spec in LEARNERS, carrying only its own keys, and each layer that keeps a
part of a kind has it: a kind that lacks its trainer, its learner, its file or its ONNX step fails here, by name,
not at a user's run."""

import dataclasses

import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.rate_gate_parts import GATE_KINDS
from stewart.deploy.onnx_filter import ONNX_STEPS
from stewart.model.pose_filters import FILE_KINDS
from stewart.model.rate_gate import TORCH_GATES
from stewart.model.specs import LEARNERS, NETWORKS, RATE_GATES, ROLES, WINDOWED, learner_of, named, own_fields
from stewart.training.filter import LEARNED_FILTERS, learner
from stewart.training.train import TRAINERS


def test_each_role_has_its_trainer_and_each_learner_a_role():
    assert set(TRAINERS) == set(ROLES)
    assert {learner.role for learner in LEARNERS.values()} <= set(ROLES)


def test_the_filters_that_learn_have_a_learner_and_the_one_fitted_in_closed_form_has_none():
    trained = {name for name in named("filter") if LEARNERS[name].trained}
    assert set(LEARNED_FILTERS) == trained
    assert not LEARNERS["fir"].trained


def test_each_rate_estimator_names_a_gate_kind_and_each_gate_kind_has_its_module_in_torch():
    assert {LEARNERS[name].gate for name in RATE_GATES} == set(GATE_KINDS) == set(TORCH_GATES)


def test_every_filter_and_the_rate_estimator_have_a_file_kind_and_every_windowed_one_an_onnx_step():
    assert set(named("filter")) | {"rate_gate"} <= set(FILE_KINDS)
    assert set(WINDOWED) | {"rate_gate"} <= set(ONNX_STEPS) <= set(FILE_KINDS)
    assert "pose_lstm" not in ONNX_STEPS  # it reads the whole stream: no window to carry as state


def test_the_derived_names_come_from_the_one_table():
    assert NETWORKS == ("lstm", "mlp")
    assert RATE_GATES == ("rate_gate", "rate_gate_gru")
    assert WINDOWED == ("fir", "gated_fir")


def test_an_unknown_model_name_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError, match=r"model\.name.*lstm"):
        learner_of("kalman")


@pytest.mark.parametrize("name", ["lstm", "fir", "rate_gate"])
def test_a_learner_that_is_no_learned_filter_is_refused_not_made_a_pose_lstm(name):
    spec = RunSpec.from_config(compose([f"model={name}"]))
    with pytest.raises(ValueError, match=f"{name} is no learned filter"):
        learner(spec, dataset=None)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["model=lstm", "model.correction_window=50"], r"model\.correction_window: no such key in a LSTMSpec"),
        (["experiment=rate_gate", "model.correction_window=1"], "at least 2 poses"),
        (["experiment=rate_gate", "model.correction_hidden=0"], "model.correction_hidden"),
    ],
)
def test_a_correction_is_a_rate_gates_and_reads_at_least_two_poses(overrides, message):
    with pytest.raises(ValueError, match=message):
        RunSpec.from_config(compose(overrides))


RATE_GATE_KEYS = {"name", "bank_windows", "hidden_size", "correction_window", "correction_hidden", "correction_steps",
                  "ages", "epoch_chunk"}  # fmt: skip


@pytest.mark.parametrize(
    ("name", "keys"),
    [
        ("fir", {"name", "window"}),
        ("pose_lstm", {"name", "num_layers", "hidden_size"}),
        ("rate_gate", RATE_GATE_KEYS),
        ("rate_gate_gru", RATE_GATE_KEYS | {"memory"}),
    ],
)
def test_a_kind_carries_only_its_own_keys(name, keys):
    spec = RunSpec.from_config(compose([f"model={name}"]))
    assert type(spec.model) is learner_of(name)
    assert {f.name for f in dataclasses.fields(spec.model)} == keys


def test_a_key_another_kind_has_is_refused_naming_the_keys_this_one_has():
    with pytest.raises(ValueError, match=r"model\.window: no such key in a PoseLSTMSpec \(its keys: name, num_"):
        compose(["model=pose_lstm", "model.window=9"])


def test_a_model_config_stored_before_the_split_loads_at_its_kinds_own_keys():
    flat = {"name": "fir", "window": 9, "num_layers": 1, "hidden_size": 1, "dropout": 0.0, "activation": "tanh",
            "skip": False, "initial_state": "zero"}  # fmt: skip
    assert own_fields(flat) == {"name": "fir", "window": 9}
    assert own_fields({"name": "rate_gate", "hidden_size": 32, "num_layers": 2}) == {
        "name": "rate_gate", "bank_windows": [11, 25, 51, 101, 251, 501], "hidden_size": 32, "correction_window": 0,
        "correction_hidden": 0, "correction_steps": 0, "ages": False, "epoch_chunk": None,
    }  # fmt: skip
    assert own_fields({"name": "rate_gate_gru", "hidden_size": 32})["memory"] == "step"  # logged before it was a key


@pytest.mark.parametrize("windows", ["[]", "[51,11]", "[11,11]", "[1,11]"])
def test_a_bank_has_one_or_more_increasing_windows(windows):
    with pytest.raises(ValueError, match=r"model\.bank_windows"):
        RunSpec.from_config(compose(["experiment=rate_gate", f"model.bank_windows={windows}"]))


def test_an_epoch_chunk_is_a_positive_count_of_trajectories():
    with pytest.raises(ValueError, match=r"model\.epoch_chunk must be an integer ≥ 1, got 0"):
        RunSpec.from_config(compose(["experiment=rate_gate", "model.epoch_chunk=0"]))
