"""The rate estimator's gates in torch, for training them (:mod:`stewart.training.rate_gate`): the same functions
as the compiled gate of :mod:`stewart.core.rate_gate`, over batches of gate steps, exported to its arrays.

A packed gate step (D = 6·K·S + K·2·6 + K + A) holds each DOF's raw memory features (6, K, S), the members'
estimates (K, 2, 6), which members are full (K,) and, for a gate of `ages`, the memory's ages (A = S: each time
constant's 1 - decay^count). Per DOF, the features are standardised by `mean`, `std` (6, K·S) (0 for a member not
full) and joined by the DOF's one-hot and the ages; the gate's body turns them into rate and
acceleration logits over the members, softmax over the full ones. The :class:`Correction` trains on its own,
once the gate has (:mod:`stewart.training.correction`), over the bare gate's estimates.

A softmax gate trained on the mean square alone settles on the first members that serve: a member it weighs
little gets little gradient, however good it would be: at 100 µm on sine it kept a 101-sample member where the
bank's 501-sample one does far better alone. So the gate first learns, beside the mean square, to weigh each
trajectory's members as they rank (:func:`ranking_loss`).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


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

    def forward(self, gated: torch.Tensor, offsets: torch.Tensor, on: torch.Tensor) -> torch.Tensor:
        batch = gated.shape[0]
        raw = torch.cat([offsets, gated.view(batch, 2, 6).transpose(1, 2)], dim=-1)  # (B, 6, C + 1)
        x = torch.cat([(raw - self.mean) / self.std, self.dofs.expand(batch, 6, 6)], dim=-1)
        delta = self.l3(nn.functional.silu(self.l2(nn.functional.silu(self.l1(x)))))  # (B, 6, 2)
        return gated + (delta.transpose(1, 2) * self.scale).reshape(batch, 12) * on[:, None]

    def arrays(self) -> dict[str, np.ndarray]:
        """The correction as the compiled step reads it (:data:`stewart.core.rate_gate.CORRECTION`), float64."""
        as_torch = {"c_mean": self.mean, "c_std": self.std, "c_w1": self.l1.weight, "c_b1": self.l1.bias}
        as_torch |= {"c_w2": self.l2.weight, "c_b2": self.l2.bias, "c_w3": self.l3.weight, "c_b3": self.l3.bias}
        return {k: v.detach().cpu().double().numpy().copy() for k, v in (as_torch | {"c_scale": self.scale}).items()}


class _Gate(nn.Module):
    """What both gates share: the packed step's parts, the standardised inputs and the blend of the members."""

    def __init__(self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray,
                 ages: bool = False) -> None:  # fmt: skip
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

    def unpack(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Packed steps (B, D) -> each DOF's gate input (B, 6, K·S + 6 + A), the estimates (B, K, 2, 6) and full
        (B, K)."""
        k, width = self.n_members, self.n_members * self.n_stats
        batch = packed.shape[0]
        features = packed[:, : 6 * width].reshape(batch, 6, width)
        estimates = packed[:, 6 * width : 6 * width + 12 * k].reshape(batch, k, 2, 6)
        end = 6 * width + 13 * k
        full = packed[:, end - k : end] > 0.5
        standard = (features - self.mean) / self.std * full.repeat_interleave(self.n_stats, dim=1)[:, None, :]
        ages = packed[:, end : end + self.ages, None].transpose(1, 2).expand(batch, 6, self.ages)
        return torch.cat([standard, self.dofs.expand(batch, 6, 6), ages], dim=-1), estimates, full

    def blend(
        self, body: torch.Tensor, estimates: torch.Tensor, full: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The body's output (B, 6, H) -> the gated rate and acceleration (B, 12), rates first, and the log
        weights (B, 6, 2, K) per DOF and output (-inf for a member not full)."""
        batch = body.shape[0]
        logits = self.l3(body).view(batch, 6, 2, self.n_members)
        log_weights = torch.log_softmax(logits.masked_fill(~full[:, None, None, :], float("-inf")), dim=-1)
        return torch.einsum("bdok,bkod->bod", log_weights.exp(), estimates).reshape(batch, 12), log_weights

    def forward(self, packed: torch.Tensor) -> torch.Tensor:
        return self.weighted(packed)[0]

    def _arrays(self, body: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
        as_numpy = {"mean": self.mean, "std": self.std, **body, "w3": self.l3.weight, "b3": self.l3.bias}
        return {k: v.detach().cpu().double().numpy().copy() for k, v in as_numpy.items()}


class MemoryGate(_Gate):
    """Packed gate steps (B, D) -> the gated rate and acceleration (B, 12): per DOF, two SiLU layers of `hidden`
    units over the fixed memory (kind ``memory``)."""

    def __init__(self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray,
                 ages: bool = False) -> None:  # fmt: skip
        super().__init__(n_members, n_stats, hidden, mean, std, ages)
        self.l1, self.l2 = nn.Linear(self.inputs, hidden), nn.Linear(hidden, hidden)

    def weighted(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Packed steps (B, D) -> the gated estimates (B, 12) and the log weights (B, 6, 2, K)."""
        x, estimates, full = self.unpack(packed)
        return self.blend(nn.functional.silu(self.l2(nn.functional.silu(self.l1(x)))), estimates, full)

    def arrays(self) -> dict[str, np.ndarray]:
        """The gate as the compiled step reads it (:data:`stewart.core.rate_gate.GATES`), float64."""
        body = {"w1": self.l1.weight, "b1": self.l1.bias, "w2": self.l2.weight, "b2": self.l2.bias}
        return self._arrays(body)


class RecurrentGate(_Gate):
    """Sequences of packed gate steps (B, S, D), each from a fresh state -> the gated rate and acceleration
    (B, S, 12): per DOF, a GRU of `hidden` units carried from step to step (kind ``recurrent``)."""

    def __init__(self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray,
                 ages: bool = False) -> None:  # fmt: skip
        super().__init__(n_members, n_stats, hidden, mean, std, ages)
        self.gru = nn.GRU(self.inputs, hidden, batch_first=True)

    def weighted(self, packed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Sequences (B, S, D) -> the gated estimates (B, S, 12) and the log weights (B, S, 6, 2, K)."""
        batch, steps = packed.shape[:2]
        x, estimates, full = self.unpack(packed.reshape(batch * steps, -1))
        sequences = x.view(batch, steps, 6, -1).transpose(1, 2).reshape(batch * 6, steps, -1)
        body, _ = self.gru(sequences)  # (B·6, S, H)
        body = body.view(batch, 6, steps, -1).transpose(1, 2).reshape(batch * steps, 6, -1)
        gated, log_weights = self.blend(body, estimates, full)
        return gated.view(batch, steps, 12), log_weights.view(batch, steps, *log_weights.shape[1:])

    def arrays(self) -> dict[str, np.ndarray]:
        """The gate as the compiled step reads it (:data:`stewart.core.rate_gate.GATES`), float64."""
        gru = self.gru
        body = {"wi": gru.weight_ih_l0, "wh": gru.weight_hh_l0, "bi": gru.bias_ih_l0, "bh": gru.bias_hh_l0}
        return self._arrays(body)


def ranking_loss(log_weights: torch.Tensor, ranks: torch.Tensor, temperature: float) -> torch.Tensor:
    """Cross-entropy from the gate's log weights (…, 6, 2, K) to each trajectory's ranking of its members: the
    softmax over the full ones of -`ranks` / `temperature`, `ranks` (…, K, 2, 6) the log mean square of each
    member's error over the trajectory (inf for a member never full); so a member of twice the best's mean
    square weighs 2^(-1/temperature) of it."""
    ranks = ranks.permute(*range(ranks.dim() - 3), -1, -2, -3)  # as the weights: (…, 6, 2, K)
    usable = torch.isfinite(log_weights) & torch.isfinite(ranks)
    target = torch.softmax((-ranks / temperature).masked_fill(~usable, float("-inf")), dim=-1)
    return -(target * log_weights.masked_fill(~usable, 0.0)).sum(dim=-1).mean()
