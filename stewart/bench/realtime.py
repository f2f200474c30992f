"""The real-time benchmark (Table 10, extended): each FK method's step latency, batched throughput, pose accuracy
and cold start on trajectories none of the models saw (``stewart-benchmark realtime``)."""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from stewart.bench.table import median_seconds
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.channels import ATTITUDE, POSITION, Motion
from stewart.core.kinematics import (
    PlatformSpec,
    forward_kinematics,
    pose_rates,
)
from stewart.core.paper import TABLE_10_MS
from stewart.core.sensors import HEADLINE_RESOLUTION_UM
from stewart.core.tables import markdown
from stewart.data.dataset import build_dataset
from stewart.data.spec import split_indices
from stewart.deploy.shipped import shipped_estimator
from stewart.solvers.hybrid import HybridFK
from stewart.solvers.latency import Stepper, stepper_latency_us
from stewart.solvers.learned import LearnedFK
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import NewtonFK, cold_start
from stewart.tracking.queries import latest_run
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import source_run
from stewart.training.record import stored_run_config

try:  # the onnx extra: without it, the realtime table has no onnxruntime rows and says so
    from stewart.deploy import onnx as onnx_export
    from stewart.deploy import onnx_filter
except ImportError:
    onnx_export = onnx_filter = None

SHIPPED_RESOLUTION = HEADLINE_RESOLUTION_UM  # µm: the shipped rate estimator the table times


def _pose_errors(truth: np.ndarray, pose: np.ndarray) -> tuple[float, float, float, float]:
    """Position RMSE and Max Error (m), attitude RMSE and Max Error (deg), over (…, 6) poses."""
    error = pose - truth
    position, attitude = error[..., POSITION], np.rad2deg(error[..., ATTITUDE])
    return (
        float(np.sqrt(np.mean(position**2))),
        float(np.abs(position).max()),
        float(np.sqrt(np.mean(attitude**2))),
        float(np.abs(attitude).max()),
    )


def _same_trajectories(a: RunSpec, b: RunSpec) -> bool:
    """Whether trajectory i of run `a` is trajectory i of run `b`."""
    return (a.platform, a.trajectory, a.seed, a.data.n_steps, a.data.dt) == (
        b.platform,
        b.trajectory,
        b.seed,
        b.data.n_steps,
        b.data.dt,
    )


@dataclass(frozen=True, eq=False)
class HeldOutSplit:
    """The test split an FK method is measured on: leg inputs (N, T, 6) ×3 and true poses (N, T, 6)."""

    platform: PlatformSpec
    legs: tuple[np.ndarray, np.ndarray, np.ndarray]
    truth: np.ndarray
    first_trajectory: np.ndarray  # (T, 18) inputs, streamed one step at a time for latency
    warm: int  # first step after the pose warm-up, as Table 7
    dt: float  # s between steps

    @classmethod
    def held_out(cls, run_ids: Sequence[str], logger: LoggerSpec) -> HeldOutSplit:
        """The test split of the run of `run_ids` with the most trajectories, less any trajectory another of them
        trained or validated on: runs of one process and seed share trajectory i whatever their data size."""
        specs = [RunSpec.from_config(stored_run_config(logger, run_id)) for run_id in run_ids]
        run = max(specs, key=lambda spec: spec.data.n_trajectories)
        dataset = build_dataset(run.platform, run.trajectory, run.data, run.seed)
        test = dataset.splits["test"]
        for other in specs:
            if _same_trajectories(other, run):
                seen = split_indices(other.data.n_trajectories, other.data.split, other.seed)
                test = np.setdiff1d(test, np.concatenate([seen["train"], seen["val"]]))
        inputs, targets = dataset.fetch(test)
        warm = run.eval.first_step(channels.POSE.start, run.data.dt)
        return cls(run.platform, channels.split(inputs), channels.split(targets)[0], inputs[0], warm, run.data.dt)

    @property
    def steps(self) -> int:
        return self.truth.shape[0] * self.truth.shape[1]


@dataclass(frozen=True, eq=False)
class Method:
    """One FK method of the table: a streaming stepper, a batched solve of the whole split, and what it needs."""

    name: str
    stepper: Stepper
    batched: Callable[[], np.ndarray]  # -> poses (N, T, 6)
    initial_value: str
    cold_start: str
    rates: bool = True  # whether its step takes leg rates and accelerations beside the lengths


_TRANSIENT = "none needed; a start-up transient"


def newton_method(test: HeldOutSplit) -> Method:
    """NR from the previous pose (Table 10's set-up), exact rates; batched from each step's true previous pose."""
    platform, truth = test.platform, test.truth

    def batched() -> np.ndarray:
        start = np.concatenate([truth[:, :1], truth[:, :-1]], axis=1)  # the first step from its own truth
        fk = forward_kinematics(platform, test.legs[0], start)
        pose_rates(platform, fk.pose, test.legs[1], test.legs[2])
        return fk.pose

    cold = cold_start(platform, truth.reshape(-1, 6))
    text = (
        f"from home: {cold.converged_rate:.1%} converge in {cold.mean_iterations:.1f} iterations, "
        f"{cold.wrong_solution_rate:.1%} to a wrong solution"
    )
    return Method(
        "Newton-Raphson (previous pose)", NewtonFK(platform, initial_pose=truth[0, 0]).stream(), batched, "yes", text
    )


def learned_method(name: str, learned: LearnedFK, test: HeldOutSplit, fast: bool, cold_start: str) -> Method:
    """A trained network, stepped compiled (`fast`) or in eager torch; batched as whole sequences."""
    return Method(name, learned.stream(fast=fast), lambda: learned.predict(*test.legs)[0], "no", cold_start)


def onnx_method(name: str, learned: LearnedFK, test: HeldOutSplit, folder: Path, cold_start: str) -> Method:
    """A trained network exported to ONNX (`stewart.deploy.onnx`) into `folder`: stepped and batched by onnxruntime."""
    assert onnx_export is not None
    onnx_export.export_onnx(learned.model, folder, name)
    inputs = np.concatenate(test.legs, axis=-1)
    return Method(
        name,
        onnx_export.OnnxStepper(folder),
        lambda: onnx_export.run_sequences(folder, inputs)[..., channels.POSE],
        "no",
        cold_start,
    )


def hybrid_method(lstm: LearnedFK, test: HeldOutSplit) -> Method:
    """The LSTM's estimate refined by a few NR iterations, falling back to the estimate where NR fails."""
    hybrid = HybridFK(lstm)
    seeded = hybrid.refine(test.legs[0], lstm.predict(*test.legs)[0])
    fallback = 1.0 - float(seeded.converged.mean())
    wrong = float(np.mean(seeded.converged & (np.abs(seeded.pose - test.truth).max(axis=-1) > 1e-4)))
    text = f"none needed; {fallback:.1%} of steps fall back to the LSTM, {wrong:.1%} converge to a wrong solution"

    def batched() -> np.ndarray:
        return hybrid.predict(*test.legs)[0]

    return Method(f"hybrid: LSTM + ≤ {hybrid.max_iter} NR", hybrid.stream(), batched, "no", text)


class NewtonOnnxFilter:
    """A controller's tick with an exported filter: NR from the previous pose, then the filter's ONNX step."""

    def __init__(self, fk: LearnedFilterFK, folder: Path, initial_pose: np.ndarray) -> None:
        self.fk, self.pose = fk, initial_pose.copy()
        self.onnx = onnx_filter.onnx_stepper(fk.filter.kind, folder)

    def step(self, lengths: np.ndarray) -> Motion:
        self.pose = forward_kinematics(self.fk.platform, lengths, self.pose, self.fk.tol, self.fk.max_iter).pose
        return (self.pose.copy(), *self.onnx.step(self.pose))


def filter_methods(fk: LearnedFilterFK, test: HeldOutSplit, folder: Path | None, name: str = "") -> list[Method]:
    """NR + the learned filter (`name`, or one from its kind and window), its step in numpy and, with the onnx
    extra (`folder` for the export), through onnxruntime (a window filter's; the pose LSTM has no window step to
    export): NR's pose, so NR's accuracy; the filter's rates, which this table does not score."""
    kind, window = fk.filter.kind, fk.filter.window
    start = test.truth[0, 0]
    name = name or f"NR + learned filter ({kind}{f', W = {window}' if window else ''})"

    def batched() -> np.ndarray:
        return fk.track(test.legs[0], test.truth[:, 0])[0]

    methods = [Method(f"{name}, step", fk.stream(start), batched, "yes", "as NR's", rates=False)]
    if folder is not None and window is not None:
        onnx_filter.export_filter_onnx(fk.filter, folder, name)
        stepper = NewtonOnnxFilter(fk, folder, start)
        methods.append(Method(f"{name}, onnxruntime filter step", stepper, batched, "yes", "as NR's", rates=False))
    return methods


def measure(method: Method, test: HeldOutSplit) -> dict[str, str]:
    """One row of the table: step latency, batched throughput and pose accuracy after the warm-up."""
    median, p99 = stepper_latency_us(method.stepper, test.first_trajectory, rates=method.rates)
    seconds = median_seconds(method.batched, 3)
    pose = method.batched()
    pos_rmse, pos_max, att_rmse, att_max = _pose_errors(test.truth[:, test.warm :], pose[:, test.warm :])
    return {
        "method": method.name,
        "median step (µs)": f"{median:.1f}",
        "p99 step (µs)": f"{p99:.1f}",
        "batched (steps/s)": f"{test.steps / seconds:.3g}",
        "position RMSE / Max after warm-up (mm)": f"{pos_rmse * 1e3:.3g} / {pos_max * 1e3:.3g}",
        "attitude RMSE / Max after warm-up (deg)": f"{att_rmse:.3g} / {att_max:.3g}",
        "initial value": method.initial_value,
        "cold start": method.cold_start,
    }


def realtime_table(
    lstm_run: str,
    mlp_run: str,
    logger: LoggerSpec,
    best_lstm_run: str | None = None,
    filter_run: str | None = None,
) -> pd.DataFrame:
    """Table 10, extended: latency, throughput, test pose accuracy and cold start of each FK method.

    The paper's LSTM, an MLP and, if given, the best LSTM, measured on trajectories none of them saw
    (:meth:`HeldOutSplit.held_out`); with the onnx extra, the LSTM and MLP through onnxruntime; with a
    `filter_run` (a filter run or a saved filter), NR + that filter; NR + the rate estimator the package ships
    (stewart-fk's default) for a SHIPPED_RESOLUTION encoder; with CUDA, the eager LSTM on the GPU too.
    """
    lstm, mlp = LearnedFK.load(lstm_run, logger), LearnedFK.load(mlp_run, logger)
    test = HeldOutSplit.held_out([lstm_run, mlp_run, *([best_lstm_run] if best_lstm_run else [])], logger)
    methods = [
        newton_method(test),
        learned_method("LSTM, eager torch", lstm, test, fast=False, cold_start=_TRANSIENT),
        learned_method("LSTM, compiled step", lstm, test, fast=True, cold_start=_TRANSIENT),
        learned_method("MLP (static), compiled step", mlp, test, fast=True, cold_start="none needed"),
    ]
    if best_lstm_run:
        best = LearnedFK.load(best_lstm_run, logger)
        start = "a learned initial state" if best.model.spec.initial_state == "learned" else "a start-up transient"
        methods.append(
            learned_method("best LSTM, compiled step", best, test, fast=True, cold_start=f"none needed; {start}")
        )
    methods.append(hybrid_method(lstm, test))
    with tempfile.TemporaryDirectory() as exported:
        if onnx_export is not None:
            folder = Path(exported)
            methods.append(onnx_method("LSTM, onnxruntime step", lstm, test, folder / "lstm", _TRANSIENT))
            methods.append(onnx_method("MLP (static), onnxruntime step", mlp, test, folder / "mlp", "none needed"))
        if filter_run is not None:
            fk = LearnedFilterFK.load(filter_run, logger)
            methods += filter_methods(fk, test, Path(exported) / "filter" if onnx_export is not None else None)
        shipped, _ = shipped_estimator(SHIPPED_RESOLUTION, test.dt)
        if shipped is not None:
            fk = LearnedFilterFK(test.platform, shipped)
            folder = Path(exported) / "rate_gate" if onnx_export is not None else None
            methods += filter_methods(fk, test, folder, f"NR + shipped rate estimator ({SHIPPED_RESOLUTION:g} µm)")
        rows = [measure(method, test) for method in methods]
    if torch.cuda.is_available():
        on_gpu = LearnedFK(LearnedFK.load(lstm_run, logger).model.to("cuda"))
        name = f"LSTM, eager torch on {torch.cuda.get_device_name(0)}"
        rows.append(measure(learned_method(name, on_gpu, test, fast=False, cold_start=_TRANSIENT), test))
    table = pd.DataFrame(rows)
    table.attrs["onnx"] = "" if onnx_export is not None else "onnxruntime rows not measured: pip install -e .[onnx]"
    table.attrs["gpu"] = (
        f"measured on {torch.cuda.get_device_name(0)}" if torch.cuda.is_available() else "not measured: no CUDA device"
    )
    return table


def realtime_runs(
    logger: LoggerSpec, lstm: str | None, mlp: str | None, best_lstm: str | None
) -> tuple[str, str, str | None]:
    """The run ids the table compares: those given (run ids or registry URIs, ``models:/name@alias``, whose
    source runs hold the test splits the benchmark needs), else the latest paper LSTM and the latest MLP."""
    lstm = lstm or latest_run(logger, "tags.experiment_preset = 'paper' and params.model.name = 'lstm'")
    mlp = mlp or latest_run(logger, "params.model.name = 'mlp'")
    return source_run(logger, lstm), source_run(logger, mlp), source_run(logger, best_lstm) if best_lstm else None


def realtime_markdown(frame: pd.DataFrame) -> str:
    """The table as the report prints it, with what was not measured and the paper's Table 10 beside it."""
    paper = ", ".join(f"{k} {v} ms" for k, v in TABLE_10_MS.items())
    onnx = f" {frame.attrs['onnx']}." if frame.attrs["onnx"] else ""
    return markdown(frame) + f"\nGPU: {frame.attrs['gpu']}.{onnx} The paper's Table 10 (mean of 100 steps): {paper}.\n"
