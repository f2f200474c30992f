"""The `model`, `loss` and `optim` config groups: the learner, eq. 3-8's weights, Adam and its schedule.

The `model` group is polymorphic (:class:`stewart.core.spec.Polymorphic`): ``model.name`` picks a kind, and
each kind is one class here that declares its fields, their checks and what it is (:class:`ModelSpec`), so a
kind carries only what it uses. Each layer keeps its own part of a kind (its trainer, network, file, ONNX
step) in a table keyed by the name, and ``tests/model/test_specs.py`` fails a kind that lacks one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

from stewart.core.rate_gate_parts import MEMORY_KINDS
from stewart.core.spec import Polymorphic, Spec, check_choice, check_integer, check_number

ROLES = ("network", "filter", "rate_gate")


INITIAL_STATES = ("zero", "learned")


SCHEDULES = ("step", "cosine")


ACTIVATIONS = {"tanh": "Tanh", "silu": "SiLU"}  # the config's name -> its torch.nn layer (networks build them)


@dataclass
class ModelSpec(Polymorphic):
    """The learner (`model` config group, conf/model/): `name` picks its kind. A kind says what it is, for every
    layer to read here rather than decide by name: its `role`, a pose `network` (the paper's, eq. 3-8), a causal
    `filter` on NR's poses (``stewart.training.filter``) or the `rate_gate` estimator after NR
    (``stewart.training.rate_gate``); whether it reads the last ``model.window`` poses (`windowed`), and whether
    it learns by gradient with Lightning (`trained`; else it is fitted in closed form)."""

    group: ClassVar[str] = "model"
    registry: ClassVar[dict[str, type[Polymorphic]]] = {}
    role: ClassVar[str]
    windowed: ClassVar[bool] = False
    trained: ClassVar[bool] = True

    name: str


def check_layers(spec: Any) -> None:
    """ValueError naming the key unless `spec`'s num_layers and hidden_size are counts ≥ 1."""
    for key in ("num_layers", "hidden_size"):
        check_integer(f"model.{key}", getattr(spec, key), 1)


@dataclass
class NetworkSpec(ModelSpec):
    """A pose network (conf/model/lstm.yaml, mlp.yaml): `num_layers` × `hidden_size`, `dropout` between layers,
    `activation` the MLP's (the LSTM's cell is tanh), a linear path beside it with `skip`, and `initial_state`
    the LSTM's: zero (the paper's) or learned from each sequence's first input."""

    role: ClassVar[str] = "network"

    num_layers: int
    hidden_size: int
    dropout: float
    activation: str
    skip: bool
    initial_state: str

    def check(self) -> None:
        super().check()
        check_layers(self)
        check_number("model.dropout", self.dropout, 0.0)
        if self.dropout >= 1.0:
            raise ValueError(f"model.dropout must be below 1, got {self.dropout!r}")
        check_choice("model.activation", self.activation, tuple(ACTIVATIONS))
        check_choice("model.initial_state", self.initial_state, INITIAL_STATES)
        if not isinstance(self.skip, bool):
            raise ValueError(f"model.skip must be true or false, got {self.skip!r}")


@dataclass
class LSTMSpec(NetworkSpec):
    """The paper's network (Table 2): stacked LSTM layers and a linear head."""

    kind: ClassVar[str] = "lstm"

    def check(self) -> None:
        super().check()
        if self.activation != "tanh":
            raise ValueError(f"model.activation: the LSTM's cell uses tanh, got {self.activation!r} (mlp only)")


@dataclass
class MLPSpec(NetworkSpec):
    """A static per-step baseline: no memory, so no initial state."""

    kind: ClassVar[str] = "mlp"

    def check(self) -> None:
        super().check()
        if self.initial_state != "zero":
            raise ValueError(f"model.initial_state: the MLP has no state, got {self.initial_state!r} (lstm only)")


@dataclass
class FIRSpec(ModelSpec):
    """A least-squares FIR over NR's last `window` poses (conf/model/fir.yaml), fitted in closed form."""

    kind: ClassVar[str] = "fir"
    role: ClassVar[str] = "filter"
    windowed: ClassVar[bool] = True
    trained: ClassVar[bool] = False

    window: int

    def check(self) -> None:
        super().check()
        check_integer("model.window", self.window, 2)


@dataclass
class GatedFIRSpec(FIRSpec):
    """FIRs over the last W, W/2, W/4 and W/8 poses and a gate of `num_layers` × `hidden_size` `activation`
    units that weighs them per output (conf/model/gated_fir.yaml), trained together."""

    kind: ClassVar[str] = "gated_fir"
    trained: ClassVar[bool] = True

    num_layers: int
    hidden_size: int
    activation: str

    def check(self) -> None:
        super().check()
        check_layers(self)
        check_choice("model.activation", self.activation, tuple(ACTIVATIONS))


@dataclass
class PoseLSTMSpec(ModelSpec):
    """An LSTM of `num_layers` × `hidden_size` on the whole stream of NR's poses, no window
    (conf/model/pose_lstm.yaml)."""

    kind: ClassVar[str] = "pose_lstm"
    role: ClassVar[str] = "filter"

    num_layers: int
    hidden_size: int

    def check(self) -> None:
        super().check()
        check_layers(self)


@dataclass
class RateGateSpec(ModelSpec):
    """The rate estimator after NR whose gate remembers (conf/model/rate_gate.yaml): a bank of one least-squares
    FIR a training family and window in `bank_windows` (samples, increasing), its gate's `hidden_size` units a
    layer (the compiled step fixes its layers and SiLU), and a nonlinear correction that reads the last
    `correction_window` poses through `correction_hidden` units a layer, trained for `correction_steps` once the
    gate is (all 0: none). Its memory fixed: EW statistics of the bank, which with `ages` the gate reads beside
    how full each of their time constants is. `epoch_chunk`: the training trajectories whose gate steps an epoch
    builds and shuffles at once (None: all of them), which bounds what an epoch holds in memory."""

    kind: ClassVar[str] = "rate_gate"
    role: ClassVar[str] = "rate_gate"
    gate: ClassVar[str] = "memory"  # its gate's kind (stewart.core.rate_gate_parts.GATE_KINDS)

    bank_windows: tuple[int, ...]
    hidden_size: int
    correction_window: int
    correction_hidden: int
    correction_steps: int
    ages: bool = False
    epoch_chunk: int | None = None

    def check(self) -> None:
        super().check()
        if self.epoch_chunk is not None:
            check_integer("model.epoch_chunk", self.epoch_chunk, 1)
        for window in self.bank_windows:
            check_integer("model.bank_windows", window, 2)
        if not self.bank_windows or list(self.bank_windows) != sorted(set(self.bank_windows)):
            raise ValueError(f"model.bank_windows: one or more windows, increasing, got {list(self.bank_windows)}")
        check_integer("model.hidden_size", self.hidden_size, 1)
        check_integer("model.correction_window", self.correction_window, 0)
        if self.correction_window == 1:
            raise ValueError("model.correction_window: the correction reads at least 2 poses (0: none), got 1")
        check_integer("model.correction_hidden", self.correction_hidden, 1 if self.correction_window else 0)
        check_integer("model.correction_steps", self.correction_steps, 0)  # a run logged before it trained apart: 0

    def statistics(self) -> str:
        """The time constants of its fixed memory, one of MEMORY_KINDS: an MLP gate has only its own."""
        return "fixed"


@dataclass
class RateGateGRUSpec(RateGateSpec):
    """The rate estimator after NR whose gate's memory is learned: a GRU of `hidden_size` units over the bank's
    statistics (conf/model/rate_gate_gru.yaml), their `memory` one gate step long (``step``: all it remembers, it
    learned) or the MLP gate's time constants (``fixed``: it learns what to add to them)."""

    kind: ClassVar[str] = "rate_gate_gru"
    gate: ClassVar[str] = "recurrent"

    memory: str = "step"

    def check(self) -> None:
        super().check()
        check_choice("model.memory", self.memory, MEMORY_KINDS)

    def statistics(self) -> str:
        return self.memory


LEARNERS: dict[str, type[ModelSpec]] = ModelSpec.registry  # type: ignore[assignment]  # model.name -> its kind


def learner_of(name: str) -> type[ModelSpec]:
    """The kind ``model.name`` `name` is; ValueError naming the known ones."""
    check_choice("model.name", name, tuple(LEARNERS))
    return LEARNERS[name]


def named(role: str) -> tuple[str, ...]:
    """The ``model.name`` of every learner of `role`."""
    return tuple(name for name, learner in LEARNERS.items() if learner.role == role)


NETWORKS = named("network")
RATE_GATES = named("rate_gate")
WINDOWED = tuple(name for name, learner in LEARNERS.items() if learner.windowed)


# Keys each kind gained after the first runs were logged, at the values that reproduce those runs (every rate
# gate had the bank of these windows before it was a key).
LEGACY_MODEL = {
    "initial_state": "zero",
    "bank_windows": [11, 25, 51, 101, 251, 501],
    "correction_window": 0,
    "correction_hidden": 0,
    "correction_steps": 0,
    "memory": "step",
    "ages": False,
    "epoch_chunk": None,
}


def own_fields(model: Mapping[str, Any]) -> dict[str, Any]:
    """A stored `model` config (a run's config.yaml, a checkpoint's) at its kind's own keys: those it predates at
    LEGACY_MODEL, and none of another kind's (one logged before the group was split carries every kind's)."""
    kind = ModelSpec.concrete(model)
    keys = [f.name for f in fields(kind)]  # type: ignore[arg-type]
    merged = {**LEGACY_MODEL, **dict(model)}
    return {key: merged[key] for key in keys if key in merged}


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
