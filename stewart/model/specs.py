"""The `model`, `loss` and `optim` config groups: the network, eq. 3-8's weights, Adam and its schedule."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from stewart.core.spec import Spec, check_choice, check_integer, check_number

ROLES = ("network", "filter", "rate_gate")


@dataclass(frozen=True)
class Learner:
    """What a ``model.name`` is, for every layer to read here rather than decide by name: its `role`, a pose
    `network` (the paper's, eq. 3-8), a causal `filter` on NR's poses (``stewart.training.filter``) or the
    `rate_gate` estimator after NR (``stewart.training.rate_gate``); whether it reads the last ``model.window``
    poses (`windowed`), learns by gradient with Lightning (`trained`; else it is fitted in closed form), and has
    an LSTM cell (`lstm_cell`: tanh only). Each layer keeps its own part of a kind in a table keyed by the name
    (the trainer by role, a filter's learner, its file, its ONNX step), and ``tests/model/test_specs.py`` fails a
    kind that lacks one."""

    name: str
    role: str
    windowed: bool = False
    trained: bool = True
    lstm_cell: bool = False


LEARNERS: dict[str, Learner] = {
    learner.name: learner
    for learner in (
        Learner("lstm", "network", lstm_cell=True),
        Learner("mlp", "network"),
        Learner("fir", "filter", windowed=True, trained=False),
        Learner("gated_fir", "filter", windowed=True),
        Learner("pose_lstm", "filter", lstm_cell=True),
        Learner("rate_gate", "rate_gate"),  # its memory fixed: EW statistics of the bank
        Learner("rate_gate_gru", "rate_gate"),  # its memory learned: a GRU over the bank's statistics
    )
}


def learner_of(name: str) -> Learner:
    """The learner ``model.name`` `name` is; ValueError naming the known ones."""
    check_choice("model.name", name, tuple(LEARNERS))
    return LEARNERS[name]


def named(role: str) -> tuple[str, ...]:
    """The ``model.name`` of every learner of `role`."""
    return tuple(name for name, learner in LEARNERS.items() if learner.role == role)


NETWORKS = named("network")
RATE_GATES = named("rate_gate")
WINDOWED = tuple(name for name, learner in LEARNERS.items() if learner.windowed)


INITIAL_STATES = ("zero", "learned")


SCHEDULES = ("step", "cosine")


ACTIVATIONS = {"tanh": "Tanh", "silu": "SiLU"}  # the config's name -> its torch.nn layer (networks build them)


@dataclass
class ModelSpec(Spec):
    """The learner (`model` config group, conf/model/): `name` lstm or mlp, a pose network; or a causal filter
    on NR's poses: fir or gated_fir over the last `window` poses, or pose_lstm on the whole stream (`window`
    null but for fir and gated_fir); `activation` is the mlp's and the gate's choice, `initial_state` the
    LSTM's: zero (the paper's) or learned from each sequence's first input. A rate gate's nonlinear correction
    reads the last `correction_window` poses through `correction_hidden` units a layer, trained for
    `correction_steps` once the gate is (all 0: none)."""

    group: ClassVar[str] = "model"

    name: str
    num_layers: int
    hidden_size: int
    dropout: float
    activation: str
    skip: bool
    initial_state: str
    window: int | None
    correction_window: int
    correction_hidden: int
    correction_steps: int

    def check(self) -> None:
        learner = learner_of(self.name)
        check_integer("model.correction_window", self.correction_window, 0)
        if self.correction_window and learner.role != "rate_gate":
            raise ValueError(f"model.correction_window: only a rate gate ({' or '.join(RATE_GATES)}) has a correction")
        if self.correction_window == 1:
            raise ValueError("model.correction_window: the correction reads at least 2 poses (0: none), got 1")
        check_integer("model.correction_hidden", self.correction_hidden, 1 if self.correction_window else 0)
        check_integer("model.correction_steps", self.correction_steps, 0)  # a run logged before it trained apart: 0
        if not learner.windowed and self.window is not None:
            raise ValueError(
                f"model.window: {self.name} reads no pose window, got {self.window!r} ({' and '.join(WINDOWED)} only)"
            )
        if learner.windowed:
            check_integer("model.window", self.window, 2)
        check_choice("model.activation", self.activation, tuple(ACTIVATIONS))
        check_choice("model.initial_state", self.initial_state, INITIAL_STATES)
        if learner.lstm_cell and self.activation != "tanh":
            raise ValueError(f"model.activation: the LSTM's cell uses tanh, got {self.activation!r} (mlp only)")
        if self.name == "mlp" and self.initial_state != "zero":
            raise ValueError(f"model.initial_state: the MLP has no state, got {self.initial_state!r} (lstm only)")
        if not isinstance(self.skip, bool):
            raise ValueError(f"model.skip must be true or false, got {self.skip!r}")
        for key in ("num_layers", "hidden_size"):
            check_integer(f"model.{key}", getattr(self, key), 1)
        check_number("model.dropout", self.dropout, 0.0)
        if self.dropout >= 1.0:
            raise ValueError(f"model.dropout must be below 1, got {self.dropout!r}")


@dataclass
class LossSpec(Spec):
    """ω_p, ω_v, ω_a of eq. 3-8 and the scheme's name (`loss` config group, conf/loss/: Table 4's schemes)."""

    group: ClassVar[str] = "loss"

    name: str
    pose: float
    velocity: float
    acceleration: float

    def check(self) -> None:
        for key in ("pose", "velocity", "acceleration"):
            check_number(f"loss.{key}", getattr(self, key), 0.0)


@dataclass
class OptimSpec(Spec):
    """Adam and its learning-rate schedule (`optim` config group, conf/optim/adam.yaml): step or cosine."""

    group: ClassVar[str] = "optim"

    lr: float
    schedule: str
    lr_decay: float
    lr_decay_every: int
    weight_decay: float

    def check(self) -> None:
        check_number("optim.lr", self.lr, 0.0, strict=True)
        check_choice("optim.schedule", self.schedule, SCHEDULES)
        check_number("optim.lr_decay", self.lr_decay, 0.0, strict=True)
        check_number("optim.weight_decay", self.weight_decay, 0.0)
        check_integer("optim.lr_decay_every", self.lr_decay_every, 1)
