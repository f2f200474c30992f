"""ONNX export of a causal window filter's step, the window of past poses as explicit state (``stewart-export``
with a filter run).

writes into DIR:

- ``filter_step.onnx``: one servo tick after NR. Inputs ``pose`` (N, 6), NR's newest pose, and ``window``
  (N, W - 1, 6), the W - 1 poses before it, oldest first → ``rate``, ``accel`` (N, 6) and ``window_next``
  (N, W - 1, 6), the state for the next tick;
- ``filter.json``: the window, the sample interval it applies at, the channel names and units, the source.

The graph is in float64: a pose of metres differenced at the encoder's micrometres loses its rates in
float32. The controller runs NR itself (it needs the platform's IK only) and starts the window with W - 1
copies of its first pose (zero rates until the window has filled with real history).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from stewart.core.atomic import replaced_folder
from stewart.core.rate_gate import RateGate
from stewart.core.window_filter import FIRFilter
from stewart.deploy.onnx import OPSET, pose_channels, tick_session, write_graph
from stewart.deploy.onnx_rate_gate import OnnxRateGateStepper, export_rate_gate_onnx
from stewart.model.pose_filters import GatedFIRFilter, PoseFilter


class FIRGraph(nn.Module):
    """Offsets (N, 6, W) -> rate and acceleration (N, 12), as :meth:`FIRFilter.estimate`."""

    def __init__(self, fir: FIRFilter) -> None:
        super().__init__()
        weights = np.stack([fir.rate_weights, fir.accel_weights])  # (2, 6, W)
        self.register_buffer("weights", torch.as_tensor(weights, dtype=torch.float64))

    def forward(self, offsets: torch.Tensor) -> torch.Tensor:
        return torch.einsum("ndw,rdw->nrd", offsets, self.weights).flatten(1)


class FilterStepGraph(nn.Module):
    """(pose (N, 6), window (N, W - 1, 6)) -> (rate, accel, window_next), as a window filter's ``step``;
    `estimate` maps offsets (N, 6, W) to rates and accelerations (N, 12)."""

    def __init__(self, estimate: nn.Module) -> None:
        super().__init__()
        self.estimate = estimate

    def forward(self, pose: torch.Tensor, window: torch.Tensor) -> tuple[torch.Tensor, ...]:
        full = torch.cat([window, pose[:, None]], dim=1)  # (N, W, 6), oldest first
        out = self.estimate((full - pose[:, None]).transpose(1, 2))
        return out[:, :6], out[:, 6:], full[:, 1:]


def _gated_estimate(gated: GatedFIRFilter) -> nn.Module:
    return gated.net


# a window filter's kind -> the module its ONNX step estimates with, offsets (N, 6, W) -> (N, 12)
STEP_ESTIMATES: dict[str, Callable[..., nn.Module]] = {
    FIRFilter.kind: FIRGraph,
    GatedFIRFilter.kind: _gated_estimate,
}


def step_graph(pose_filter: PoseFilter) -> FilterStepGraph:
    """The ONNX-exportable step of a window filter (a kind of :data:`STEP_ESTIMATES`): the FIR's weights, or the
    gated bank's network."""
    return FilterStepGraph(STEP_ESTIMATES[pose_filter.kind](pose_filter))


def export_window_filter_onnx(fir: PoseFilter, out: Path, source: str) -> Path:
    """Write filter_step.onnx and filter.json of window filter `fir` into `out`, whole or not at all; returns the
    JSON's path."""
    graph = step_graph(fir)
    manifest = {
        "source": source,
        "window": fir.window,
        "dt_s": fir.dt,
        "step": {"file": "filter_step.onnx", "inputs": ["pose", "window"], "outputs": ["rate", "accel", "window_next"]},
        **pose_channels(),
        "state": {"window": ["N", fir.window - 1, 6], "initial": "W - 1 copies of the first pose"},
        "opset": OPSET,
    }
    with replaced_folder(out) as staging:
        args = (torch.zeros(1, 6, dtype=torch.float64), torch.zeros(1, fir.window - 1, 6, dtype=torch.float64))
        write_graph(
            graph,
            args,
            staging / "filter_step.onnx",
            manifest["step"]["inputs"],
            manifest["step"]["outputs"],
            {"pose": [0], "window": [0]},
        )
        (staging / "filter.json").write_text(json.dumps(manifest, indent=2))
    return out / "filter.json"


def export_filter_onnx(estimator: PoseFilter | RateGate, out: Path, source: str) -> Path:
    """Write the ONNX step of a filter run's `estimator` and its manifest into `out`, whole or not at all; returns
    the manifest's path (:data:`ONNX_STEPS`); ValueError for a kind with no step to export (the pose LSTM)."""
    if estimator.kind not in ONNX_STEPS:
        raise ValueError(
            f"a {estimator.kind} filter has no window to export as state: export {' or '.join(ONNX_STEPS)} runs"
        )
    return ONNX_STEPS[estimator.kind].export(estimator, out, source)


def onnx_stepper(kind: str, folder: Path) -> OnnxFilterStepper | OnnxRateGateStepper:
    """The exported step in `folder` of an estimator of `kind`, with onnxruntime, its state carried from the
    start."""
    return ONNX_STEPS[kind].stepper(folder)


class OnnxFilterStepper:
    """The exported filter step with onnxruntime, the window carried as a controller carries it."""

    def __init__(self, folder: Path) -> None:
        self.manifest = json.loads((folder / "filter.json").read_text())
        self.session = tick_session(folder / "filter_step.onnx")
        self.window: np.ndarray | None = None

    def step(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """NR's newest pose (6,) -> rate, acceleration (6,)."""
        x = np.asarray(pose, dtype=np.float64).reshape(1, 6)
        if self.window is None:
            self.window = np.repeat(x[:, None], self.manifest["window"] - 1, axis=1)
        rate, accel, self.window = self.session.run(None, {"pose": x, "window": self.window})
        return rate[0], accel[0]


@dataclass(frozen=True)
class OnnxStep:
    """What an estimator kind exports to ONNX and what runs it: a window filter's step carries its window as
    state; the rate estimator after NR's, its memory too."""

    export: Callable[..., Path]  # (estimator, folder, source) -> the manifest's path
    stepper: Callable[[Path], OnnxFilterStepper | OnnxRateGateStepper]


# every estimator kind with a step to export, by its file's kind (the pose LSTM reads the whole stream: none)
ONNX_STEPS = {
    FIRFilter.kind: OnnxStep(export_window_filter_onnx, OnnxFilterStepper),
    GatedFIRFilter.kind: OnnxStep(export_window_filter_onnx, OnnxFilterStepper),
    RateGate.kind: OnnxStep(export_rate_gate_onnx, OnnxRateGateStepper),
}
