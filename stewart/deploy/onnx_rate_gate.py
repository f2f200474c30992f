"""ONNX export of the rate estimator's step (:mod:`stewart.core.rate_gate`), its ring of poses and its memory as
explicit state (``stewart-export`` with a rate_gate run).

writes into DIR:

- ``rate_gate_step.onnx``: one servo tick after NR. Inputs ``pose`` (N, 6), NR's newest pose, and the state
  :meth:`stewart.model.rate_gate_step.RateGateStep.state_shapes` names (zeros before the first tick; ``hidden``
  only for a recurrent gate) → ``rate``, ``accel`` (N, 6) and the state for the next tick (each name with
  ``_next``);
- ``rate_gate.json``: the state's names and shapes, the sample interval, the channel names and units, the source,
  and the estimator's guard where it has one (:mod:`stewart.core.rate_guard`: its noise, caps, windows, degree
  and tolerances), which the graph does not hold: a consumer holds each tick's output within the caps of the
  short adaptive window itself, or goes without.

The graph is :class:`stewart.model.rate_gate_step.RateGateStep`, in float64: the estimator without its guard.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from stewart.core.atomic import replaced_folder
from stewart.core.rate_gate import RateGate
from stewart.core.rate_guard import GUARD_ORDER, GUARD_TOLERANCES, GUARD_WINDOWS, Guard
from stewart.deploy.onnx import OPSET, pose_channels, tick_session, write_graph
from stewart.model.rate_gate_step import RateGateStep


def export_rate_gate_onnx(estimator: RateGate, out: Path, source: str) -> Path:
    """Write rate_gate_step.onnx and rate_gate.json of `estimator` into `out`, whole or not at all; returns the
    JSON's path."""
    step = RateGateStep(estimator)
    shapes = step.state_shapes()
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
        "guard": None if estimator.guard is None else guard_manifest(estimator.guard),
    }
    with replaced_folder(out) as staging:
        args = (
            torch.zeros(1, 6, dtype=torch.float64),
            *(torch.zeros(1, *s, dtype=torch.float64) for s in shapes.values()),
        )
        names = manifest["step"]
        batch = {name: [0] for name in names["inputs"]}
        write_graph(step, args, staging / names["file"], names["inputs"], names["outputs"], batch)
        (staging / "rate_gate.json").write_text(json.dumps(manifest, indent=2))
    return out / "rate_gate.json"


def guard_manifest(guard: Guard) -> dict[str, object]:
    """What a consumer of the graph needs to apply the guard after it: its arrays and the reference's settings."""
    settings = {"windows": list(GUARD_WINDOWS), "order": GUARD_ORDER, "tolerances": list(GUARD_TOLERANCES)}
    return {**guard.to_meta(), **settings, "in_graph": False}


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
