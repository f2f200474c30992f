"""ONNX export of a trained network, for a controller outside Python, and its onnxruntime stepper.

    stewart-export run=<run id | models:/stewart-fk@champion | .ckpt> out=DIR

writes into DIR:

- ``sequence.onnx``: ``inputs`` (N, T, C) → ``outputs`` (N, T, 18), whole sequences from the initial state;
- ``step.onnx``: one servo tick. MLP: ``inputs`` (N, C) → ``outputs`` (N, 18). LSTM: ``inputs`` (N, C),
  ``h``, ``c`` (layers, N, hidden) → ``outputs``, ``h_next``, ``c_next``;
- ``start.onnx`` (an LSTM with ``model.initial_state=learned`` only): ``inputs`` (N, C) of the first tick →
  ``h``, ``c``; otherwise the first state is zeros;
- ``channels.json``: input and output channel names and units, the state's shape, the files, the source.

Inputs and outputs are physical (m, m/s, m/s²; m, rad, …): the normalisers are folded into the graphs.
Needs the ``onnx`` extra (``pip install -e .[onnx]``).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime
import torch
from torch import nn

from stewart.core import channels
from stewart.core.atomic import replaced_folder
from stewart.core.channels import Motion
from stewart.model.module import ForwardKinematicsModel
from stewart.model.networks import LSTMRegressor, split_skip

OPSET = 17


class _Physical(nn.Module):
    """The model's normalisers as float32 buffers, to fold into a graph."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        super().__init__()
        pairs = {"in": model.input_normaliser.affine(), "out": model.target_normaliser.inverse_affine()}
        for side, (scale, shift) in pairs.items():
            self.register_buffer(f"{side}_scale", torch.as_tensor(scale, dtype=torch.float32))
            self.register_buffer(f"{side}_shift", torch.as_tensor(shift, dtype=torch.float32))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.in_scale + self.in_shift

    def physical(self, y: torch.Tensor) -> torch.Tensor:
        return y * self.out_scale + self.out_shift


class SequenceGraph(_Physical):
    """Physical inputs (N, T, C) -> physical outputs (N, T, 18), as ``predict_physical``."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        super().__init__(model)
        self.network = model.network

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return self.physical(self.network(self.normalise(inputs)))


class StepGraph(_Physical):
    """One tick: physical inputs (N, C), and for an LSTM its state (h, c) -> outputs (N, 18) (and the next state)."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        super().__init__(model)
        self.core, self.skip = split_skip(model.network)

    def forward(self, inputs: torch.Tensor, *state: torch.Tensor) -> torch.Tensor | tuple[torch.Tensor, ...]:
        x = self.normalise(inputs)
        if isinstance(self.core, LSTMRegressor):
            hidden, (h, c) = self.core.lstm(x[:, None], (state[0], state[1]))
            y = self.core.head(hidden[:, 0])
        else:
            y = self.core(x)
        if self.skip is not None:
            y = y + self.skip(x)
        return (self.physical(y), h, c) if isinstance(self.core, LSTMRegressor) else self.physical(y)


class StartGraph(_Physical):
    """A learned initial state: the first tick's physical inputs (N, C) -> (h, c), each (layers, N, hidden)."""

    def __init__(self, model: ForwardKinematicsModel) -> None:
        super().__init__(model)
        self.core, _ = split_skip(model.network)

    def forward(self, inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.core.initial_state(self.normalise(inputs))


def _state_shape(model: ForwardKinematicsModel) -> tuple[int, int] | None:
    """(layers, hidden) of an LSTM's state; None for an MLP."""
    core, _ = split_skip(model.network)
    return (core.lstm.num_layers, core.lstm.hidden_size) if isinstance(core, LSTMRegressor) else None


def export_onnx(model: ForwardKinematicsModel, out: Path, source: str) -> Path:
    """Write the ONNX graphs and channels.json of `model` into `out` (see the module docstring); returns the
    JSON's path. Written beside `out` first and moved in whole, so a failure leaves no half export."""
    model = model.eval().cpu()
    width = model.n_inputs
    state = _state_shape(model)
    names = list(channels.INPUT_NAMES[channels.INPUT_SETS[model.inputs]])
    units = list(channels.INPUT_UNITS[channels.INPUT_SETS[model.inputs]])
    manifest: dict[str, Any] = {
        "source": source,
        "network": model.spec.name,
        "inputs": [{"name": n, "unit": u} for n, u in zip(names, units, strict=True)],
        "outputs": [{"name": n, "unit": u} for n, u in zip(channels.TARGET_NAMES, channels.TARGET_UNITS, strict=True)],
        "sequence": {"file": "sequence.onnx", "inputs": ["inputs"], "outputs": ["outputs"]},
        "step": {"file": "step.onnx", "inputs": ["inputs"], "outputs": ["outputs"]},
        "opset": OPSET,
    }
    with replaced_folder(out) as staging:
        x = torch.zeros(1, 4, width)
        write_graph(SequenceGraph(model), (x,), staging / "sequence.onnx", ["inputs"], ["outputs"], {"inputs": [0, 1]})
        if state is None:
            write_graph(StepGraph(model), (x[:, 0],), staging / "step.onnx", ["inputs"], ["outputs"], {"inputs": [0]})
        else:
            h = torch.zeros(state[0], 1, state[1])
            batch = {"inputs": [0], "h": [1], "c": [1]}
            write_graph(
                StepGraph(model),
                (x[:, 0], h, h),
                staging / "step.onnx",
                ["inputs", "h", "c"],
                ["outputs", "h_next", "c_next"],
                batch,
            )
            manifest["step"] = {
                "file": "step.onnx",
                "inputs": ["inputs", "h", "c"],
                "outputs": ["outputs", "h_next", "c_next"],
            }
            learned = model.spec.initial_state == "learned"
            manifest["state"] = {"shape": [state[0], "N", state[1]], "initial": "start.onnx" if learned else "zeros"}
            if learned:
                write_graph(
                    StartGraph(model), (x[:, 0],), staging / "start.onnx", ["inputs"], ["h", "c"], {"inputs": [0]}
                )
        (staging / "channels.json").write_text(json.dumps(manifest, indent=2))
    return out / "channels.json"


def write_graph(
    graph: nn.Module,
    args: tuple[torch.Tensor, ...],
    path: Path,
    inputs: list[str],
    outputs: list[str],
    batch_axes: dict[str, list[int]],
) -> None:
    # The TorchScript exporter (dynamo=False) needs no onnxscript. Its deprecation notice and its tracer's
    # warnings about LSTM batch sizes say nothing here: tests/test_export.py runs the graphs at other batch sizes.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.filterwarnings("ignore", "Exporting a model to ONNX with a batch_size other than 1")
        torch.onnx.export(
            graph.eval(),
            args,
            str(path),
            input_names=inputs,
            output_names=outputs,
            dynamic_axes={name: {axis: f"d{axis}" for axis in axes} for name, axes in batch_axes.items()},
            opset_version=OPSET,
            dynamo=False,
        )


class OnnxStepper:
    """Steps an exported network with onnxruntime, one tick at a time, carrying the LSTM state as a controller
    would; the same ``step``/``reset`` as :class:`stewart.solvers.learned.FastStepper`."""

    def __init__(self, folder: Path) -> None:
        self.manifest = json.loads((folder / "channels.json").read_text())
        self.step_session = tick_session(folder / "step.onnx")
        state = self.manifest.get("state")
        self.shape = None if state is None else (state["shape"][0], 1, state["shape"][2])
        start = folder / "start.onnx"
        self.start_session = tick_session(start) if start.exists() else None
        self.width = len(self.manifest["inputs"])
        self.reset()

    def reset(self) -> None:
        """Back to the initial state of a new sequence."""
        self.h: np.ndarray | None = None
        self.c: np.ndarray | None = None

    def step(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        given = [a for a in (lengths, length_rates, length_accels) if a is not None]
        x = np.concatenate(given).astype(np.float32).reshape(1, -1)
        if x.shape[1] != self.width:
            raise ValueError(f"the exported network reads {self.width} channels, got {x.shape[1]}")
        if self.shape is None:
            (y,) = self.step_session.run(None, {"inputs": x})
        else:
            if self.h is None:
                if self.start_session is not None:
                    self.h, self.c = self.start_session.run(None, {"inputs": x})
                else:
                    self.h = self.c = np.zeros(self.shape, dtype=np.float32)
            y, self.h, self.c = self.step_session.run(None, {"inputs": x, "h": self.h, "c": self.c})
        return channels.split(y[0].astype(np.float64))


def pose_channels() -> dict[str, list]:
    """A filter step's manifest entries for its channels: NR's pose (names and units), the rates, the accelerations."""
    names = list(channels.TARGET_NAMES[channels.POSE])
    return {
        "pose": [{"name": n, "unit": u} for n, u in zip(names, channels.TARGET_UNITS[:6], strict=True)],
        "rates": list(channels.TARGET_NAMES[channels.RATE]),
        "accels": list(channels.TARGET_NAMES[channels.ACCELERATION]),
    }


def tick_session(path: Path) -> onnxruntime.InferenceSession:
    """An onnxruntime session on the CPU for a step graph at `path`, on one thread: one tick is far too small to
    split across threads."""
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1
    return onnxruntime.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])


def run_sequences(folder: Path, inputs: np.ndarray) -> np.ndarray:
    """sequence.onnx of an export on physical inputs (N, T, C) -> outputs (N, T, 18), float64."""
    session = onnxruntime.InferenceSession(str(folder / "sequence.onnx"), providers=["CPUExecutionProvider"])
    (y,) = session.run(None, {"inputs": np.asarray(inputs, dtype=np.float32)})
    return y.astype(np.float64)
