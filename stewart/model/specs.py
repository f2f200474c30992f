"""The `model`, `loss` and `optim` config groups: the network, eq. 3-8's weights, Adam and its schedule."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from stewart.core.spec import Spec, check_choice, check_integer, check_number

RATE_GATES = ("rate_gate", "rate_gate_gru")  # the rate estimator after NR, its memory fixed or recurrent
MODELS = ("lstm", "mlp", "fir", "gated_fir", "pose_lstm", *RATE_GATES)
NETWORKS = ("lstm", "mlp")  # the pose networks; the others are causal filters on NR's poses (stewart.training.filter)
WINDOWED = ("fir", "gated_fir")  # the filters over NR's last `window` poses; pose_lstm reads the stream


INITIAL_STATES = ("zero", "learned")


SCHEDULES = ("step", "cosine")


ACTIVATIONS = {"tanh": "Tanh", "silu": "SiLU"}  # the config's name -> its torch.nn layer (networks build them)


@dataclass
class ModelSpec(Spec):
    """The learner (`model` config group, conf/model/): `name` lstm or mlp, a pose network; or a causal filter
    on NR's poses: fir or gated_fir over the last `window` poses, or pose_lstm on the whole stream (`window`
    null but for fir and gated_fir); `activation` is the mlp's and the gate's choice, `initial_state` the
    LSTM's: zero (the paper's) or learned from each sequence's first input."""

    group: ClassVar[str] = "model"

    name: str
    num_layers: int
    hidden_size: int
    dropout: float
    activation: str
    skip: bool
    initial_state: str
    window: int | None

    def check(self) -> None:
        check_choice("model.name", self.name, MODELS)
        if self.name not in WINDOWED and self.window is not None:
            raise ValueError(
                f"model.window: {self.name} reads no pose window, got {self.window!r} ({' and '.join(WINDOWED)} only)"
            )
        if self.name in WINDOWED:
            check_integer("model.window", self.window, 2)
        check_choice("model.activation", self.activation, tuple(ACTIVATIONS))
        check_choice("model.initial_state", self.initial_state, INITIAL_STATES)
        if self.name in ("lstm", "pose_lstm") and self.activation != "tanh":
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
