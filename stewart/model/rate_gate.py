"""The rate estimator's gate in torch, for training it (:mod:`stewart.training.rate_gate`): the same function
as the compiled gate of :mod:`stewart.core.rate_gate`, over batches of gate steps, exported to its arrays."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class MemoryGate(nn.Module):
    """A packed gate step (B, 6·K·S + K·2·6 + K): each DOF's raw memory features (6, K, S), the members'
    estimates (K, 2, 6) and which members are full (K,) -> the gated rate and acceleration (B, 12), rates first.

    Per DOF: features standardised by `mean`, `std` (6, K·S) (0 for a member not full), with the DOF's one-hot,
    through two SiLU layers of `hidden` units to rate and acceleration logits over the members; softmax over the
    full members."""

    def __init__(self, n_members: int, n_stats: int, hidden: int, mean: np.ndarray, std: np.ndarray) -> None:
        super().__init__()
        self.n_members, self.n_stats = n_members, n_stats
        width = n_members * n_stats
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32))
        self.register_buffer("dofs", torch.eye(6))
        self.l1, self.l2, self.l3 = (
            nn.Linear(width + 6, hidden),
            nn.Linear(hidden, hidden),
            nn.Linear(hidden, 2 * n_members),
        )
        nn.init.zeros_(self.l3.weight)  # an even blend of the full members to start with
        nn.init.zeros_(self.l3.bias)

    def forward(self, packed: torch.Tensor) -> torch.Tensor:
        k, width = self.n_members, self.n_members * self.n_stats
        batch = packed.shape[0]
        features = packed[:, : 6 * width].view(batch, 6, k, self.n_stats)
        estimates = packed[:, 6 * width : 6 * width + 12 * k].view(batch, k, 2, 6)
        full = packed[:, -k:] > 0.5  # (B, K)
        standard = (features.reshape(batch, 6, width) - self.mean) / self.std
        standard = standard * full.repeat_interleave(self.n_stats, dim=1)[:, None, :]
        x = torch.cat([standard, self.dofs.expand(batch, 6, 6)], dim=-1)
        logits = self.l3(nn.functional.silu(self.l2(nn.functional.silu(self.l1(x))))).view(batch, 6, 2, k)
        logits = logits.masked_fill(~full[:, None, None, :], float("-inf"))
        weights = torch.softmax(logits, dim=-1)
        out = torch.einsum("bdok,bkod->bod", weights, estimates)  # (B, 2, 6)
        return out.reshape(batch, 12)

    def arrays(self) -> dict[str, np.ndarray]:
        """The gate as the compiled step reads it (:data:`stewart.core.rate_gate.GATE_ARRAYS`), float64."""
        as_numpy = {
            "mean": self.mean, "std": self.std, "w1": self.l1.weight, "b1": self.l1.bias,
            "w2": self.l2.weight, "b2": self.l2.bias, "w3": self.l3.weight, "b3": self.l3.bias,
        }  # fmt: skip
        return {k: v.detach().cpu().double().numpy().copy() for k, v in as_numpy.items()}
