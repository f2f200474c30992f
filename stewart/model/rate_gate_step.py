"""The rate estimator's compiled step (:mod:`stewart.core._jit.rate_gate`) in torch, its ring of poses and its
memory as explicit state: what ``stewart-export`` writes to ONNX for a rate_gate run
(:mod:`stewart.deploy.onnx_rate_gate`).

Its gate and correction are the training modules themselves (:mod:`stewart.model.rate_gate`), loaded with the
estimator's arrays in float64; this module adds only what training never runs in torch: the bank, the memory's
update and its features. It computes the recurrence branch-free: every member every tick, masked by how many
poses it has seen, the gate every tick, its weights kept only on the gate's own ticks, and the correction, if
any, every tick, added once it has its window of poses.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from stewart.core.rate_gate import RateGate
from stewart.core.rate_gate_parts import GATE_KINDS
from stewart.model.rate_gate import TORCH_GATES, Correction


def signals(pose: torch.Tensor, last: torch.Tensor, estimates: torch.Tensor, dt: float) -> torch.Tensor:
    """Each statistic's value (N, K, 6, len(STATISTICS), its order) at this pose, from the members' estimates
    (N, K, 2, 6) and their last pose, rate and acceleration (N, K, 3, 6): the compiled step's ``_signals``."""
    accel = estimates[:, :, 1]
    guess = last[:, :, 0] + dt * last[:, :, 1] + 0.5 * dt**2 * last[:, :, 2]
    residual = pose[:, None] - guess  # (N, K, 6)
    return torch.stack([accel**2, residual**2], dim=-1)


def _right_aligned(table: np.ndarray, width: int) -> np.ndarray:
    """`table` (…, L) zero-padded on the left to (…, width): weights whose newest sample is the ring's newest."""
    padded = np.zeros((*table.shape[:-1], width))
    padded[..., width - table.shape[-1] :] = table
    return padded


def _rows_right_aligned(table: np.ndarray, width: int) -> np.ndarray:
    """A table by pose count (C, …, L), row c's weights over the first c + 1 poses (oldest first, in [:c + 1]),
    each row right-aligned to (…, width) as :func:`_right_aligned`."""
    return np.stack([_right_aligned(row[..., : c + 1], width) for c, row in enumerate(table)])


class RateGateStep(nn.Module):
    """(pose, *state) -> (rate, accel, *state_next): :class:`RateGate`'s compiled step as tensors, the state
    named by :meth:`state_shapes`."""

    def __init__(self, estimator: RateGate) -> None:
        super().__init__()
        e, width = estimator, estimator.window
        k = len(e.lengths)
        members = np.stack(
            [_right_aligned(e.taps[..., a : a + n], width) for a, n in zip(e.starts, e.lengths, strict=True)]
        )  # (K, 2, 6, M)
        growing = [member for member, _, _ in e.growing]
        growth = np.stack([_rows_right_aligned(table, table.shape[-1]) for table in e.growth]) if growing else e.growth
        memory = e.step_memory
        tensors = {
            # (6, M, K * 2): the bank's FIRs as one batched MatMul a DOF, which onnxruntime runs many times faster
            # than the same Einsum
            "taps": members.transpose(2, 3, 0, 1).reshape(6, width, 2 * k),
            "growth": growth,  # (G, L, 2, 6, L): the growing members' alone, over the ring's last L poses
            "placed": np.eye(k)[growing],  # (G, K): growing member g is member growing[g] of the bank
            "startup": _rows_right_aligned(e.step_bank.startup, width),  # (Ls, 2, M)
            "lengths": e.lengths,
            "ready": e.ready,
            "decay": memory.decay,
            "floor": memory.floor,
            "lag": memory.lag,
        }
        for name, value in tensors.items():
            self.register_buffer(name, torch.as_tensor(np.ascontiguousarray(value), dtype=torch.float64))
        self.signal = [int(s) for s in memory.signal]  # each time constant's statistic
        self.dt, self.every, self.shortest = float(e.dt), float(e.gate_every), float(e.ready.min())
        self.n_members, self.n_stats, self.n_growing, self.window = k, e.n_stats, len(growing), width
        self.gate = TORCH_GATES[e.gate_kind].from_arrays(e.gate, k, e.n_stats, e.ages)
        self.recurrent = GATE_KINDS[e.gate_kind].recurrent
        self.correction = Correction.from_arrays(e.gate) if e.correction_window else None

    def state_shapes(self) -> dict[str, list[int]]:
        """Each state tensor's name and shape, less the batch (N) in front, in the step's order: the last M poses
        oldest first, the poses so far, each member's memory and the weight it has gathered, its last pose, rate
        and acceleration, a recurrent gate's hidden state per DOF, and the gate's weights."""
        k, s = self.n_members, self.n_stats
        shapes = {"ring": [self.window, 6], "count": [1], "ew": [k, 6, s], "norm": [k, s], "last": [k, 3, 6]}
        if self.recurrent:
            shapes["hidden"] = [6, self.gate.gru.hidden_size]
        return shapes | {"weights": [2, 6, k]}

    def forward(self, pose: torch.Tensor, *state: torch.Tensor) -> tuple[torch.Tensor, ...]:
        ring, count, ew, norm, last, *hidden, weights = state
        ring = torch.cat([ring[:, 1:], pose[:, None]], dim=1)  # (N, M, 6)
        count = count + 1.0  # (N, 1)
        offsets = ring - pose[:, None]
        full = (count >= self.lengths)[:, :, None, None]  # (N, K, 1, 1)
        ready = count >= self.ready  # (N, K)
        fir = torch.matmul(offsets.permute(2, 0, 1), self.taps)  # (6, N, K * 2)
        fir = fir.reshape(6, -1, self.n_members, 2).permute(1, 2, 3, 0)  # (N, K, 2, 6)
        estimates = torch.where(full, fir, self._grown(offsets, count, ready))  # (N, K, 2, 6)
        ew, norm = self._remember(pose, ew, norm, last, estimates, count)
        now = torch.stack([pose[:, None].expand_as(estimates[:, :, 0]), estimates[:, :, 0], estimates[:, :, 1]], 2)
        last = torch.where(ready[:, :, None, None], now, last)
        weights, hidden = self._gate(ew, norm, ready, count, weights, hidden)
        blend = torch.einsum("nodk,nkod->nod", weights, estimates)
        start = self.startup[torch.clamp(count - 1.0, 0.0, float(self.startup.shape[0] - 1)).long()[:, 0]]
        early = torch.einsum("nmd,nom->nod", offsets, start)
        out = torch.where(count[:, :, None] >= self.shortest, blend, early)
        if self.correction is not None:
            window = self.correction.window
            on = (count >= window) & (count >= self.shortest)
            added = self.correction.added(out.reshape(-1, 12), offsets[:, -window:-1].transpose(1, 2))
            out = out + torch.where(on[:, :, None], added.view(-1, 2, 6), 0.0)
        return out[:, 0], out[:, 1], ring, count, ew, norm, last, *hidden, weights

    def _remember(
        self,
        pose: torch.Tensor,
        ew: torch.Tensor,
        norm: torch.Tensor,
        last: torch.Tensor,
        estimates: torch.Tensor,
        count: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The memory (N, K, 6, S) and its gathered weight (N, K, S) after this pose: each time constant gathers
        its statistic from the member's ready pose plus its lag on."""
        on = (count - self.ready)[:, :, None] >= self.lag  # (N, K, S)
        norm = torch.where(on, self.decay * norm + (1 - self.decay), norm)
        value = signals(pose, last, estimates, self.dt)[..., self.signal]  # (N, K, 6, S)
        return torch.where(on[:, :, None], self.decay * ew + (1 - self.decay) * value, ew), norm

    def _grown(self, offsets: torch.Tensor, count: torch.Tensor, ready: torch.Tensor) -> torch.Tensor:
        """Each member's estimate before its window is full (N, K, 2, 6): a growing member's fit over the poses
        so far once it is ready, zeros for the rest (a zero that broadcasts, in a bank with no growing member)."""
        if not self.n_growing:
            return offsets.new_zeros(())
        width = self.growth.shape[-1]
        row = torch.clamp(count - 1.0, 0.0, float(self.growth.shape[1] - 1)).long()[:, 0]  # (N,)
        recent = offsets[:, -width:].transpose(1, 2)  # (N, 6, L)
        grown = (self.growth[:, row] * recent[None, :, None]).sum(-1)  # (G, N, 2, 6)
        grown = torch.matmul(grown.permute(1, 2, 3, 0), self.placed).permute(0, 3, 1, 2)  # (N, K, 2, 6)
        return torch.where(ready[:, :, None, None], grown, 0.0)

    def _gate(
        self,
        ew: torch.Tensor,
        norm: torch.Tensor,
        ready: torch.Tensor,
        count: torch.Tensor,
        weights: torch.Tensor,
        hidden: list[torch.Tensor],
    ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The gate's weights (N, 2, 6, K): new on its ticks, else the last; and a recurrent gate's hidden state
        [(N, 6, H)], stepped on its ticks ([] for the memory gate)."""
        mean = torch.where(norm[:, :, None] > 0, ew / torch.clamp(norm, min=1e-300)[:, :, None], 0.0)
        raw = torch.log(mean + self.floor).permute(0, 2, 1, 3).reshape(-1, 6, self.n_members * self.n_stats)
        x = self.gate.standardise(raw, ready, 1.0 - self.decay[None] ** count)
        tick = ((torch.fmod(count, self.every) == 0) | (count == self.shortest)) & (count >= self.shortest)
        if self.recurrent:
            body = self.gate.cell(x, hidden[0])
            hidden = [torch.where(tick[:, :, None], body, hidden[0])]
        else:
            body = self.gate.body(x)
        fresh = self.gate.log_weights(body, ready).exp().transpose(1, 2)  # (N, 2, 6, K)
        return torch.where(tick[:, :, None, None], fresh, weights), hidden
