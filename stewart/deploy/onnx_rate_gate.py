"""ONNX export of the rate estimator's step (:mod:`stewart.core.rate_gate`), its ring of poses and its memory as
explicit state (``stewart-export`` with a rate_gate run).

writes into DIR:

- ``rate_gate_step.onnx``: one servo tick after NR. Inputs ``pose`` (N, 6), NR's newest pose, and the state
  :func:`state_shapes` names (zeros before the first tick; ``hidden`` only for a recurrent gate) → ``rate``,
  ``accel`` (N, 6) and the state for the next tick (each name with ``_next``);
- ``rate_gate.json``: the state's names and shapes, the sample interval, the channel names and units, the source.

The graph computes the compiled step's recurrence branch-free, in float64: every member every tick, masked by
how many poses it has seen, the gate every tick, its weights kept only on the gate's own ticks, and the
correction, if any, every tick, added once it has its window of poses.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch import nn

from stewart.core._jit.rate_gate import ACCEL_FLOOR, RESIDUAL_FLOOR
from stewart.core.atomic import replaced_folder
from stewart.core.rate_gate import CORRECTION, GATES, RateGate, decays, startup_weights
from stewart.deploy.onnx import OPSET, pose_channels, tick_session, write_graph


def state_shapes(estimator: RateGate) -> dict[str, list[int]]:
    """Each state tensor's name and shape, less the batch (N) in front, in the step's order: the last W poses
    oldest first, the poses so far, each member's memories and last pose, rate and acceleration, a recurrent
    gate's hidden state per DOF, and the gate's weights."""
    k, a, r = len(estimator.lengths), len(estimator.tau_accel), len(estimator.tau_residual)
    shapes = {"ring": [estimator.window, 6], "count": [1], "ew_accel": [k, 6, a], "norm_accel": [k, a]}
    shapes |= {"ew_residual": [k, 6, r], "norm_residual": [k, r], "last": [k, 3, 6]}
    if estimator.gate_kind == "recurrent":
        shapes["hidden"] = [6, estimator.gate["wh"].shape[1]]
    return shapes | {"weights": [2, 6, k]}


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
    """(pose, *state) -> (rate, accel, *state_next): :class:`RateGate`'s compiled step as tensors."""

    def __init__(self, estimator: RateGate) -> None:
        super().__init__()
        e, width = estimator, estimator.window
        k = len(e.lengths)
        members = np.stack(
            [_right_aligned(e.taps[..., a : a + n], width) for a, n in zip(e.starts, e.lengths, strict=True)]
        )  # (K, 2, 6, M)
        growing = [member for member, _, _ in e.growing]
        growth = np.stack([_rows_right_aligned(table, table.shape[-1]) for table in e.growth]) if growing else e.growth
        startup = _rows_right_aligned(startup_weights(int(e.ready.min()), e.dt), width)  # (Ls, 2, M)
        tensors = {
            # (6, M, K * 2): the bank's FIRs as one batched MatMul a DOF, which onnxruntime runs many times faster
            # than the same Einsum
            "taps": members.transpose(2, 3, 0, 1).reshape(6, width, 2 * k),
            "growth": growth,  # (G, L, 2, 6, L): the growing members' alone, over the ring's last L poses
            "placed": np.eye(k)[growing],  # (G, K): growing member g is member growing[g] of the bank
            "startup": startup,
            "lengths": e.lengths.astype(np.float64),
            "ready": e.ready.astype(np.float64),
            "decay_a": decays(e.tau_accel, e.dt),
            "decay_r": decays(e.tau_residual, e.dt),
            "dofs": np.eye(6),
            **{name: e.gate[name] for name in GATES[e.gate_kind]},
            **{name: e.gate[name] for name in CORRECTION if e.correction_window},
        }
        for name, value in tensors.items():
            self.register_buffer(name, torch.as_tensor(np.ascontiguousarray(value), dtype=torch.float64))
        self.dt, self.every, self.shortest = float(e.dt), float(e.gate_every), float(e.ready.min())
        self.n_members, self.n_stats, self.n_growing = k, len(e.tau_accel) + len(e.tau_residual), len(growing)
        self.recurrent, self.aged = e.gate_kind == "recurrent", e.ages > 0
        self.correction = e.correction_window  # poses; 0: none

    def forward(self, pose: torch.Tensor, *state: torch.Tensor) -> tuple[torch.Tensor, ...]:
        ring, count, ew_a, norm_a, ew_r, norm_r, last, *hidden, weights = state
        ring = torch.cat([ring[:, 1:], pose[:, None]], dim=1)  # (N, M, 6)
        count = count + 1.0  # (N, 1)
        offsets = ring - pose[:, None]
        full = (count >= self.lengths)[:, :, None, None]  # (N, K, 1, 1)
        ready = count >= self.ready  # (N, K)
        fir = torch.matmul(offsets.permute(2, 0, 1), self.taps)  # (6, N, K * 2)
        fir = fir.reshape(6, -1, self.n_members, 2).permute(1, 2, 3, 0)  # (N, K, 2, 6)
        estimates = torch.where(full, fir, self._grown(offsets, count, ready))  # (N, K, 2, 6)
        mask = ready[:, :, None]
        accel = estimates[:, :, 1]
        norm_a = torch.where(ready[:, :, None], self.decay_a * norm_a + (1 - self.decay_a), norm_a)
        ew_a = torch.where(mask[..., None], self.decay_a * ew_a + (1 - self.decay_a) * accel[..., None] ** 2, ew_a)
        predicted = (count > self.ready)[:, :, None]
        guess = last[:, :, 0] + self.dt * last[:, :, 1] + 0.5 * self.dt**2 * last[:, :, 2]
        residual = pose[:, None] - guess  # (N, K, 6)
        norm_r = torch.where(predicted, self.decay_r * norm_r + (1 - self.decay_r), norm_r)
        ew_r = torch.where(
            predicted[..., None], self.decay_r * ew_r + (1 - self.decay_r) * residual[..., None] ** 2, ew_r
        )
        now = torch.stack([pose[:, None].expand_as(accel), estimates[:, :, 0], accel], dim=2)
        last = torch.where(mask[..., None], now, last)
        weights, hidden = self._gate(ew_a, norm_a, ew_r, norm_r, ready, count, weights, hidden)
        blend = torch.einsum("nodk,nkod->nod", weights, estimates)
        start = self.startup[torch.clamp(count - 1.0, 0.0, float(self.startup.shape[0] - 1)).long()[:, 0]]
        early = torch.einsum("nmd,nom->nod", offsets, start)
        out = torch.where(count[:, :, None] >= self.shortest, blend, early)
        if self.correction:
            on = (count >= self.correction) & (count >= self.shortest)
            out = out + torch.where(on[:, :, None], self._correct(offsets, out), 0.0)
        return out[:, 0], out[:, 1], ring, count, ew_a, norm_a, ew_r, norm_r, last, *hidden, weights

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

    def _gate(self, *memory: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The gate's weights (N, 2, 6, K) from the memories, which members are ready, the count and the last
        weights: new on its ticks, else the last; and a recurrent gate's hidden state [(N, 6, H)], stepped on
        its ticks ([] for the memory gate)."""
        ew_a, norm_a, ew_r, norm_r, ready, count, weights, hidden = memory
        k, stats = self.n_members, self.n_stats
        mean_a = ew_a / torch.clamp(norm_a, min=1e-300)[:, :, None]
        mean_r = torch.where(norm_r[:, :, None] > 0, ew_r / torch.clamp(norm_r, min=1e-300)[:, :, None], 0.0)
        raw = torch.cat([torch.log(mean_a + ACCEL_FLOOR), torch.log(mean_r + RESIDUAL_FLOOR)], dim=-1)  # (N, K, 6, S)
        raw = raw.permute(0, 2, 1, 3).reshape(-1, 6, k * stats)
        flags = ready.repeat_interleave(stats, dim=1)[:, None, :]
        x = torch.where(flags, (raw - self.mean) / self.std, 0.0)
        x = torch.cat([x, self.dofs.expand(x.shape[0], 6, 6)], dim=-1)
        if self.aged:  # how full each time constant is: 1 - decay^count, every DOF alike
            ages = 1.0 - torch.cat([self.decay_a, self.decay_r])[None] ** count  # (N, S)
            x = torch.cat([x, ages[:, None].expand(x.shape[0], 6, stats)], dim=-1)
        tick = ((torch.fmod(count, self.every) == 0) | (count == self.shortest)) & (count >= self.shortest)
        if self.recurrent:
            body = self._gru(x, hidden[0])
            hidden = [torch.where(tick[:, :, None], body, hidden[0])]
        else:
            body = nn.functional.silu(nn.functional.linear(x, self.w1, self.b1))
            body = nn.functional.silu(nn.functional.linear(body, self.w2, self.b2))
        logits = nn.functional.linear(body, self.w3, self.b3).view(-1, 6, 2, k).transpose(1, 2)  # (N, 2, 6, K)
        logits = torch.where(ready[:, None, None, :], logits, -1e30)
        fresh = torch.softmax(logits, dim=-1) * ready[:, None, None, :]
        return torch.where(tick[:, :, None, None], fresh, weights), hidden

    def _correct(self, offsets: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
        """What the correction adds (N, 2, 6) to the gated rate and acceleration `out` (N, 2, 6), from the ring's
        offsets from the newest pose (N, M, 6)."""
        older = offsets[:, -self.correction : -1].transpose(1, 2)  # (N, 6, C - 1), oldest first
        raw = torch.cat([older, out.transpose(1, 2)], dim=-1)  # (N, 6, C + 1)
        x = torch.cat([(raw - self.c_mean) / self.c_std, self.dofs.expand(raw.shape[0], 6, 6)], dim=-1)
        body = nn.functional.silu(nn.functional.linear(x, self.c_w1, self.c_b1))
        body = nn.functional.silu(nn.functional.linear(body, self.c_w2, self.c_b2))
        return nn.functional.linear(body, self.c_w3, self.c_b3).transpose(1, 2) * self.c_scale

    def _gru(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """torch.nn.GRU's cell (reset, update, new) on inputs (N, 6, ·) and state (N, 6, H): the next state."""
        i_r, i_z, i_n = nn.functional.linear(x, self.wi, self.bi).chunk(3, dim=-1)
        h_r, h_z, h_n = nn.functional.linear(h, self.wh, self.bh).chunk(3, dim=-1)
        reset, update = torch.sigmoid(i_r + h_r), torch.sigmoid(i_z + h_z)
        return (1 - update) * torch.tanh(i_n + reset * h_n) + update * h


def export_rate_gate_onnx(estimator: RateGate, out: Path, source: str) -> Path:
    """Write rate_gate_step.onnx and rate_gate.json of `estimator` into `out`, whole or not at all; returns the
    JSON's path."""
    shapes = state_shapes(estimator)
    state = list(shapes)
    manifest = {
        "source": source,
        "kind": estimator.kind,
        "window": estimator.window,
        "dt_s": estimator.dt,
        "step": {
            "file": "rate_gate_step.onnx",
            "inputs": ["pose", *state],
            "outputs": ["rate", "accel", *(f"{name}_next" for name in state)],
        },
        "state": {name: ["N", *shape] for name, shape in shapes.items()},
        "initial_state": "zeros",
        **pose_channels(),
        "opset": OPSET,
    }
    with replaced_folder(out) as staging:
        args = (
            torch.zeros(1, 6, dtype=torch.float64),
            *(torch.zeros(1, *s, dtype=torch.float64) for s in shapes.values()),
        )
        names = manifest["step"]
        batch = {name: [0] for name in names["inputs"]}
        write_graph(RateGateStep(estimator), args, staging / names["file"], names["inputs"], names["outputs"], batch)
        (staging / "rate_gate.json").write_text(json.dumps(manifest, indent=2))
    return out / "rate_gate.json"


class OnnxRateGateStepper:
    """The exported step with onnxruntime, its state carried as a controller carries it, from zeros."""

    def __init__(self, folder: Path) -> None:
        self.manifest = json.loads((folder / "rate_gate.json").read_text())
        self.session = tick_session(folder / self.manifest["step"]["file"])
        self.state = {name: np.zeros([1, *shape[1:]]) for name, shape in self.manifest["state"].items()}

    def step(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """NR's newest pose (6,) -> rate, acceleration (6,)."""
        inputs = {"pose": np.asarray(pose, dtype=np.float64).reshape(1, 6), **self.state}
        rate, accel, *state = self.session.run(None, inputs)
        self.state = dict(zip(self.state, state, strict=True))
        return rate[0], accel[0]
