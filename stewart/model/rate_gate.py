"""The rate estimator's gates and correction in torch (:mod:`stewart.core.rate_gate`'s), for training them
(:mod:`stewart.training.rate_gate`) and for the exported step (:mod:`stewart.model.rate_gate_step`), which is
built of these modules' own parts: each piece of the gate (the masked standardisation, the body, the weights)
and of the correction is written here once.

A packed gate step (D = 6·K·S + K·2·6 + K + A) holds each DOF's raw memory features (6, K, S), the members'
estimates (K, 2, 6), which members are full (K,) and, for a gate of `ages`, the memory's ages (A = S: each time
constant's 1 - decay^count). Per DOF, the features are standardised by `mean`, `std` (6, K·S) (0 for a member not
full) and joined by the DOF's one-hot and the ages; the gate's body turns them into rate and acceleration logits
over the members, softmax over the full ones. The :class:`Correction` trains on its own, once the gate has
(:mod:`stewart.training.correction`), over the bare gate's estimates.

A softmax gate trained on the mean square alone settles on the first members that serve: a member it weighs
little gets little gradient, however good it would be: at 100 µm on sine it kept a 101-sample member where the
bank's 501-sample one does far better alone. So the gate first learns, beside the mean square, to weigh each
trajectory's members as they rank (:func:`ranking_loss`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from stewart.core.rate_gate_parts import GATE_KINDS


def _to_numpy(tensors: Mapping[str, torch.Tensor]) -> dict[str, np.ndarray]:
    return {k: v.detach().cpu().double().numpy().copy() for k, v in tensors.items()}


def _load(tensors: Mapping[str, torch.Tensor], arrays: Mapping[str, np.ndarray]) -> None:
    """Copy `arrays` into the module's `tensors` of the same names, at the tensors' dtype."""
    with torch.no_grad():
        for name, tensor in tensors.items():
            tensor.copy_(torch.as_tensor(np.asarray(arrays[name]), dtype=tensor.dtype))


class Correction(nn.Module):
    """The gated rate and acceleration (B, 12) and each DOF's pose offsets (B, 6, C - 1) -> the corrected rate and
    acceleration (B, 12) where `on` (B,): per DOF, two SiLU layers of `hidden` units over the standardised
    offsets, the DOF's gated rate and acceleration (`mean`, `std` (6, C + 1)) and its one-hot, adding two outputs
    in units of `scale` (2, 6). Zero at first: the last layer starts at 0."""

    def __init__(self, window: int, hidden: int, mean: np.ndarray, std: np.ndarray, scale: np.ndarray) -> None:
        super().__init__()
        self.window = window
        for name, value in (("mean", mean), ("std", std), ("scale", scale)):
            self.register_buffer(name, torch.as_tensor(value, dtype=torch.float32))
        self.register_buffer("dofs", torch.eye(6))
        self.l1, self.l2, self.l3 = nn.Linear(window + 7, hidden), nn.Linear(hidden, hidden), nn.Linear(hidden, 2)
        nn.init.zeros_(self.l3.weight)
        nn.init.zeros_(self.l3.bias)

    def added(self, gated: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
        """What it adds (B, 12) to the gated rate and acceleration (B, 12), from the offsets (B, 6, C - 1)."""
        batch = gated.shape[0]
        raw = torch.cat([offsets, gated.view(batch, 2, 6).transpose(1, 2)], dim=-1)  # (B, 6, C + 1)
        x = torch.cat([(raw - self.mean) / self.std, self.dofs.expand(batch, 6, 6)], dim=-1)
        delta = self.l3(nn.functional.silu(self.l2(nn.functional.silu(self.l1(x)))))  # (B, 6, 2)
        return (delta.transpose(1, 2) * self.scale).reshape(batch, 12)

    def forward(self, gated: torch.Tensor, offsets: torch.Tensor, on: torch.Tensor) -> torch.Tensor:
        return gated + self.added(gated, offsets) * on[:, None]

    def _named(self) -> dict[str, torch.Tensor]:
        """Its tensors under the compiled step's names (:data:`stewart.core.rate_gate_parts.CORRECTION`)."""
        named = {"c_mean": self.mean, "c_std": self.std, "c_w1": self.l1.weight, "c_b1": self.l1.bias}
        named |= {"c_w2": self.l2.weight, "c_b2": self.l2.bias, "c_w3": self.l3.weight, "c_b3": self.l3.bias}
        return named | {"c_scale": self.scale}

    def arrays(self) -> dict[str, np.ndarray]:
        """The correction as the compiled step reads it, float64."""
        return _to_numpy(self._named())

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> Correction:
        """The correction that :meth:`arrays` gave `arrays`, in float64."""
        window, hidden = arrays["c_mean"].shape[1] - 1, arrays["c_b1"].shape[0]
        correction = cls(window, hidden, arrays["c_mean"], arrays["c_std"], arrays["c_scale"]).double()
        _load(correction._named(), arrays)
        return correction


class GateModule(nn.Module):
    """What both gates share: the packed step's parts, the standardised inputs and the blend of the members."""

    kind: ClassVar[str]  # its kind in stewart.core.rate_gate_parts.GATE_KINDS

    def __init__(
        self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray, ages: bool = False
    ) -> None:
        super().__init__()
        self.n_members, self.n_stats, self.ages = n_members, n_stats, n_stats if ages else 0
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32))
        self.register_buffer("dofs", torch.eye(6))
        self.l3 = nn.Linear(hidden, 2 * n_members)
        nn.init.zeros_(self.l3.weight)  # an even blend of the full members to start with
        nn.init.zeros_(self.l3.bias)

    @property
    def inputs(self) -> int:
        return self.n_members * self.n_stats + 6 + self.ages

    def standardise(self, features: torch.Tensor, full: torch.Tensor, ages: torch.Tensor) -> torch.Tensor:
        """Each DOF's gate input (B, 6, K·S + 6 + A): its raw memory features (B, 6, K·S) standardised, 0 for a
        member not full (`full` (B, K)), then its one-hot and, for a gate of ages, the ages (B, A)."""
        batch = features.shape[0]
        standard = (features - self.mean) / self.std * full.repeat_interleave(self.n_stats, dim=1)[:, None, :]
        ages = ages[:, None, : self.ages].expand(batch, 6, self.ages)
        return torch.cat([standard, self.dofs.expand(batch, 6, 6), ages], dim=-1)

    def unpack(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Packed steps (B, D) -> each DOF's gate input (B, 6, K·S + 6 + A), the estimates (B, K, 2, 6) and full
        (B, K)."""
        k, width = self.n_members, self.n_members * self.n_stats
        batch = packed.shape[0]
        features = packed[:, : 6 * width].reshape(batch, 6, width)
        estimates = packed[:, 6 * width : 6 * width + 12 * k].reshape(batch, k, 2, 6)
        end = 6 * width + 13 * k
        full = packed[:, end - k : end] > 0.5
        return self.standardise(features, full, packed[:, end:]), estimates, full

    def log_weights(self, body: torch.Tensor, full: torch.Tensor) -> torch.Tensor:
        """The body's output (B, 6, H) -> the log weights (B, 6, 2, K) per DOF and output (-inf for a member not
        full)."""
        logits = self.l3(body).view(body.shape[0], 6, 2, self.n_members)
        return torch.log_softmax(logits.masked_fill(~full[:, None, None, :], float("-inf")), dim=-1)

    def blend(
        self, body: torch.Tensor, estimates: torch.Tensor, full: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The body's output (B, 6, H) -> the gated rate and acceleration (B, 12), rates first, and the log
        weights (B, 6, 2, K)."""
        log_weights = self.log_weights(body, full)
        gated = torch.einsum("bdok,bkod->bod", log_weights.exp(), estimates).reshape(body.shape[0], 12)
        return gated, log_weights

    def forward(self, packed: torch.Tensor) -> torch.Tensor:
        return self.weighted(packed)[0]

    def _body(self) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def _named(self) -> dict[str, torch.Tensor]:
        """Its tensors under the compiled step's names (:data:`stewart.core.rate_gate_parts.HEAD` and its body's)."""
        return {"mean": self.mean, "std": self.std, **self._body(), "w3": self.l3.weight, "b3": self.l3.bias}

    def arrays(self) -> dict[str, np.ndarray]:
        """The gate as the compiled step reads it, float64."""
        return _to_numpy(self._named())

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], n_members: int, n_stats: int, ages: bool) -> GateModule:
        """The gate that :meth:`arrays` gave `arrays`, for `n_members` members and `n_stats` statistics, in
        float64."""
        hidden = GATE_KINDS[cls.kind].units(arrays)
        gate = cls(n_members, n_stats, hidden, arrays["mean"], arrays["std"], ages).double()
        _load(gate._named(), arrays)
        return gate


class MemoryGate(GateModule):
    """Packed gate steps (B, D) -> the gated rate and acceleration (B, 12): per DOF, two SiLU layers of `hidden`
    units over the fixed memory (kind ``memory``)."""

    kind = "memory"

    def __init__(
        self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray, ages: bool = False
    ) -> None:
        super().__init__(n_members, n_stats, hidden, mean, std, ages)
        self.l1, self.l2 = nn.Linear(self.inputs, hidden), nn.Linear(hidden, hidden)

    def body(self, x: torch.Tensor) -> torch.Tensor:
        """Gate inputs (B, 6, ·) -> the body's output (B, 6, H)."""
        return nn.functional.silu(self.l2(nn.functional.silu(self.l1(x))))

    def weighted(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Packed steps (B, D) -> the gated estimates (B, 12) and the log weights (B, 6, 2, K)."""
        x, estimates, full = self.unpack(packed)
        return self.blend(self.body(x), estimates, full)

    def _body(self) -> dict[str, torch.Tensor]:
        return {"w1": self.l1.weight, "b1": self.l1.bias, "w2": self.l2.weight, "b2": self.l2.bias}


class RecurrentGate(GateModule):
    """Sequences of packed gate steps (B, S, D), each from a fresh state -> the gated rate and acceleration
    (B, S, 12): per DOF, a GRU of `hidden` units carried from step to step (kind ``recurrent``)."""

    kind = "recurrent"

    def __init__(
        self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray, ages: bool = False
    ) -> None:
        super().__init__(n_members, n_stats, hidden, mean, std, ages)
        self.gru = nn.GRU(self.inputs, hidden, batch_first=True)

    def cell(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """One step of its GRU, as torch.nn.GRU computes it (reset, update, new), on inputs (B, 6, ·) and state
        (B, 6, H): the next state, for the step that runs one gate step at a time."""
        gru = self.gru
        i_r, i_z, i_n = nn.functional.linear(x, gru.weight_ih_l0, gru.bias_ih_l0).chunk(3, dim=-1)
        h_r, h_z, h_n = nn.functional.linear(h, gru.weight_hh_l0, gru.bias_hh_l0).chunk(3, dim=-1)
        reset, update = torch.sigmoid(i_r + h_r), torch.sigmoid(i_z + h_z)
        return (1 - update) * torch.tanh(i_n + reset * h_n) + update * h

    def weighted(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Sequences (B, S, D) -> the gated estimates (B, S, 12) and the log weights (B, S, 6, 2, K)."""
        batch, steps = packed.shape[:2]
        x, estimates, full = self.unpack(packed.reshape(batch * steps, -1))
        sequences = x.view(batch, steps, 6, -1).transpose(1, 2).reshape(batch * 6, steps, -1)
        body, _ = self.gru(sequences)  # (B·6, S, H)
        body = body.view(batch, 6, steps, -1).transpose(1, 2).reshape(batch * steps, 6, -1)
        gated, log_weights = self.blend(body, estimates, full)
        return gated.view(batch, steps, 12), log_weights.view(batch, steps, *log_weights.shape[1:])

    def _body(self) -> dict[str, torch.Tensor]:
        gru = self.gru
        return {"wi": gru.weight_ih_l0, "wh": gru.weight_hh_l0, "bi": gru.bias_ih_l0, "bh": gru.bias_hh_l0}


TORCH_GATES: dict[str, type[GateModule]] = {gate.kind: gate for gate in (MemoryGate, RecurrentGate)}  # by gate kind


def ranking_loss(log_weights: torch.Tensor, ranks: torch.Tensor, temperature: float) -> torch.Tensor:
    """Cross-entropy from the gate's log weights (…, 6, 2, K) to each trajectory's ranking of its members: the
    softmax over the full ones of -`ranks` / `temperature`, `ranks` (…, K, 2, 6) the log mean square of each
    member's error over the trajectory (inf for a member never full); so a member of twice the best's mean
    square weighs 2^(-1/temperature) of it."""
    ranks = ranks.permute(*range(ranks.dim() - 3), -1, -2, -3)  # as the weights: (…, 6, 2, K)
    usable = torch.isfinite(log_weights) & torch.isfinite(ranks)
    target = torch.softmax((-ranks / temperature).masked_fill(~usable, float("-inf")), dim=-1)
    return -(target * log_weights.masked_fill(~usable, 0.0)).sum(dim=-1).mean()
