"""Learned causal filters on NR's poses (docs/evaluation.md, "Where learning pays"): the networks, and the filters
built on them that the solvers apply.

- :class:`GatedFIRBank`: a bank of FIRs over the last L_k ≤ W poses, and a small network that reads the bank's
  own estimates and weighs them per output, so the effective window shortens when the motion is fast and
  lengthens when it is slow. With a constant gate it is one FIR; the bank starts from least-squares FIRs.
- :class:`PoseLSTM`: an LSTM on the stream of NR's pose increments, with no window.

Both read offsets scaled per DOF and give rates in physical units.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from stewart.core.npz import read_npz, write_npz
from stewart.core.rate_gate import RateGate
from stewart.core.window_filter import (
    FORMAT_VERSION,
    FIRFilter,
    WindowFilter,
    ladder_lengths,
    read_filter_file,
    warmup_fields,
)
from stewart.model.specs import ACTIVATIONS

GATE_GAIN = 100.0  # the gate reads asinh(GATE_GAIN × estimate / spread) beside the estimate: log-like, so slow
# motion's small rates and fast motion's large ones both reach it at order one


def bank_lengths(window: int, size: int) -> tuple[int, ...]:
    """`size` FIR lengths over `window` samples, longest first: W, then the warm-up ladder's W/2, W/4, …"""
    return (window, *reversed(ladder_lengths(window)))[:size]


def compressed(x: torch.Tensor) -> torch.Tensor:
    """asinh(x), written with the operators ONNX's opset 17 exports (it has no Asinh there), odd in x exactly."""
    magnitude = x.abs()
    return torch.sign(x) * torch.log(magnitude + torch.sqrt(magnitude * magnitude + 1.0))


class GatedFIRBank(nn.Module):
    """Offsets from the newest pose (B, 6, W), oldest first -> rate and acceleration (B, 12), physical units.

    Member k is a per-DOF FIR over the last `lengths[k]` samples; the gate, a `layers`-deep MLP over the
    members' estimates scaled by `scale` (12,), as they are and compressed (GATE_GAIN), gives softmax weights over the
    members for each output."""

    def __init__(
        self,
        lengths: Sequence[int],
        scale: np.ndarray,
        hidden: int,
        layers: int,
        activation: str = "silu",
        weights: Sequence[np.ndarray] | None = None,
    ) -> None:
        super().__init__()
        self.lengths = tuple(int(n) for n in lengths)
        members = weights if weights is not None else [np.zeros((2, 6, n)) for n in self.lengths]
        self.members = nn.ParameterList(nn.Parameter(torch.as_tensor(w, dtype=torch.float32)) for w in members)
        self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))
        width = 12 * len(self.lengths)
        blocks: list[nn.Module] = []
        for k in range(layers):
            blocks += [nn.Linear(2 * width if k == 0 else hidden, hidden), getattr(nn, ACTIVATIONS[activation])()]
        self.gate = nn.Sequential(*blocks, nn.Linear(hidden if layers else 2 * width, width))
        nn.init.zeros_(self.gate[-1].weight)  # an even blend of the members to start with
        nn.init.zeros_(self.gate[-1].bias)

    @property
    def window(self) -> int:
        return max(self.lengths)

    def bank(self, offsets: torch.Tensor) -> torch.Tensor:
        """Each member's estimate (B, K, 12), scaled."""
        estimates = [
            torch.einsum("bdw,rdw->brd", offsets[..., -n:], w) for n, w in zip(self.lengths, self.members, strict=True)
        ]
        return torch.stack(estimates, dim=1).flatten(2) / self.scale

    def forward(self, offsets: torch.Tensor) -> torch.Tensor:
        bank = self.bank(offsets)
        features = torch.cat([bank, compressed(GATE_GAIN * bank)], dim=-1).flatten(1)
        gate = torch.softmax(self.gate(features).view_as(bank), dim=1)
        return (gate * bank).sum(dim=1) * self.scale


class PoseLSTM(nn.Module):
    """NR pose increments (B, T, 6), scaled by `input_scale` (6,) inside -> rate and acceleration (B, T, 12),
    physical units; the state carries the history, no window."""

    def __init__(self, input_scale: np.ndarray, scale: np.ndarray, hidden: int, layers: int) -> None:
        super().__init__()
        self.register_buffer("input_scale", torch.as_tensor(input_scale, dtype=torch.float32))
        self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))
        self.lstm = nn.LSTM(6, hidden, num_layers=layers, batch_first=True)
        self.head = nn.Linear(hidden, 12)

    def forward(self, increments: torch.Tensor) -> torch.Tensor:
        """Whole sequences from a zero state, as the learner trains it."""
        return self.step(increments)[0]

    def step(
        self, increments: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """The next increments from `state` (zero if None) -> their outputs, and the state after them."""
        out, state = self.lstm(increments / self.input_scale, state)
        return self.head(out) * self.scale, state


def increments(poses: np.ndarray) -> np.ndarray:
    """Pose increments (…, T, 6) of pose sequences (…, T, 6): pose_t - pose_{t-1}, 0 at the first step."""
    return np.diff(poses, axis=-2, prepend=poses[..., :1, :])


def network_arrays(net: nn.Module) -> dict[str, np.ndarray]:
    """A network's state as float64 arrays, by state-dict key (the filter file's arrays)."""
    return {f"net/{k}": v.detach().cpu().numpy().astype(np.float64) for k, v in net.state_dict().items()}


def load_arrays(net: nn.Module, arrays: dict[str, np.ndarray]) -> nn.Module:
    """`net` in float64 and eval mode, with the state :func:`network_arrays` wrote."""
    state = {k.removeprefix("net/"): torch.from_numpy(v) for k, v in arrays.items() if k.startswith("net/")}
    net.double().load_state_dict(state)
    return net.eval()


@dataclass(frozen=True, eq=False)
class GatedFIRFilter(WindowFilter):
    """:class:`GatedFIRBank` as a window filter, in float64."""

    net: GatedFIRBank = field(kw_only=True)
    hidden: int = field(kw_only=True)
    layers: int = field(kw_only=True)
    activation: str = field(kw_only=True)

    kind: ClassVar[str] = "gated_fir"

    @property
    def window(self) -> int:
        return self.net.window

    @torch.no_grad()
    def estimate(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        flat = offsets.reshape(-1, *offsets.shape[-2:])
        out = np.concatenate(
            [
                self.net(torch.from_numpy(np.ascontiguousarray(c))).numpy()
                for c in np.array_split(flat, 1 + len(flat) // 8192)
            ]
        ).reshape(*offsets.shape[:-2], 12)
        return out[..., :6], out[..., 6:]

    def arrays(self) -> dict[str, np.ndarray]:
        return network_arrays(self.net) | {"lengths": np.array(self.net.lengths)}

    @property
    def n_parameters(self) -> int:
        """Its network's parameters."""
        return sum(p.numel() for p in self.net.parameters())

    def meta(self) -> dict[str, object]:
        return super().meta() | {"hidden": self.hidden, "layers": self.layers, "activation": self.activation}

    @classmethod
    def from_file(cls, arrays: dict[str, np.ndarray], meta: dict) -> GatedFIRFilter:
        shape = {"hidden": int(meta["hidden"]), "layers": int(meta["layers"]), "activation": str(meta["activation"])}
        net = GatedFIRBank([int(n) for n in arrays["lengths"]], np.ones(12), **shape)
        load_arrays(net, arrays)
        return cls(**warmup_fields(arrays, meta), net=net, **shape)


@dataclass(frozen=True, eq=False)
class PoseLSTMFilter:
    """:class:`PoseLSTM` as a pose filter, in float64: no window, no fallback, the state from the first pose."""

    dt: float
    net: PoseLSTM
    hidden: int
    layers: int

    kind: ClassVar[str] = "pose_lstm"
    window: ClassVar[None] = None

    @torch.no_grad()
    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (N, T, 6) of pose sequences (N, T, 6), causally."""
        out = self.net(torch.from_numpy(np.ascontiguousarray(increments(poses))))
        return out[..., :6].numpy(), out[..., 6:].numpy()

    def stepper(self) -> LSTMStepper:
        """A stepper that carries the LSTM's state."""
        return LSTMStepper(self)

    @property
    def n_parameters(self) -> int:
        """Its network's parameters."""
        return sum(p.numel() for p in self.net.parameters())

    def save(self, path: Path, **meta: object) -> Path:
        """Write the filter, and `meta` beside it, to `path` (.npz), atomically."""
        own = {"kind": self.kind, "dt": self.dt, "window": None, "hidden": self.hidden, "layers": self.layers}
        write_npz(path, network_arrays(self.net), {**meta, **own, "format_version": FORMAT_VERSION})
        return path

    @classmethod
    def from_file(cls, arrays: dict[str, np.ndarray], meta: dict) -> PoseLSTMFilter:
        net = PoseLSTM(np.ones(6), np.ones(12), int(meta["hidden"]), int(meta["layers"]))
        load_arrays(net, arrays)
        return cls(float(meta["dt"]), net, int(meta["hidden"]), int(meta["layers"]))


@dataclass
class LSTMStepper:
    """One pose at a time through the LSTM, its state carried between steps."""

    filter: PoseLSTMFilter
    last: np.ndarray | None = None
    state: tuple[torch.Tensor, torch.Tensor] | None = None
    warming_up: ClassVar[bool] = False  # no window to fill: it estimates from the first pose

    @torch.no_grad()
    def push(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The newest pose (6,) -> rate, acceleration (6,) at it."""
        step = np.zeros(6) if self.last is None else pose - self.last
        self.last = np.array(pose, dtype=np.float64)
        out, self.state = self.filter.net.step(torch.from_numpy(step).view(1, 1, 6), self.state)
        return out[0, 0, :6].numpy(), out[0, 0, 6:].numpy()


PoseFilter = FIRFilter | GatedFIRFilter | PoseLSTMFilter


def _window_file(kind: type[PoseFilter]) -> Callable[[Path], tuple[PoseFilter, dict]]:
    def read(path: Path) -> tuple[PoseFilter, dict]:
        arrays, meta = read_filter_file(path)
        return kind.from_file(arrays, meta), meta

    return read


def _rate_gate_file(path: Path) -> tuple[RateGate, dict]:
    estimator = RateGate.read(path)
    return estimator, estimator.meta


# a filter file's kind (its meta's "kind") -> what reads it, with its meta: every estimator a filter run saves
FILE_KINDS: dict[str, Callable[[Path], tuple[PoseFilter | RateGate, dict]]] = {
    FIRFilter.kind: _window_file(FIRFilter),
    GatedFIRFilter.kind: _window_file(GatedFIRFilter),
    PoseLSTMFilter.kind: _window_file(PoseLSTMFilter),
    RateGate.kind: _rate_gate_file,
}


def read_pose_filter(path: Path) -> tuple[PoseFilter | RateGate, dict]:
    """Any filter a filter run saved (its kind in the file), and its meta."""
    kind = read_npz(path)[1].get("kind")
    if kind not in FILE_KINDS:
        raise ValueError(f"{path} holds a filter of unknown kind {kind!r}; known: {sorted(FILE_KINDS)}")
    return FILE_KINDS[kind](path)
