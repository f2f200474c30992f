"""Speed benchmarks: ``python -m stewart.benchmark kinematics``, ``… data``, ``… training``, ``… realtime``.

Kinematics figures are medians over repeats on this machine, and ratios compare
methods measured in the same run; the data figures come from one full run.
Pass ``--out reports/<suite>.md`` to write the table with its provenance header.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import mlflow
import numpy as np
import pandas as pd
import torch

from stewart import channels
from stewart.channels import ATTITUDE, POSITION
from stewart.cli import user_errors
from stewart.data import build_dataset, samples, split_indices
from stewart.evaluate import FILTER_ORDERS, FILTER_WINDOWS
from stewart.fk import FilteredNewtonFK, HybridFK, LearnedFK, NewtonFK, cold_start
from stewart.kinematics import (
    NR_MAX_ITER,
    NR_TOL,
    PlatformSpec,
    forward_kinematics,
    inverse_kinematics,
    leg_rates,
    pose_rates,
)
from stewart.paper import TABLE_10_MS
from stewart.provenance import report_header
from stewart.sensors import EncoderSpec, backward_differences
from stewart.settings import RunSpec, compose
from stewart.tables import markdown
from stewart.tracking import LoggerSpec, source_run, stored_config
from stewart.train import train
from stewart.trajectories import draw, motion, time_grid

try:  # the onnx extra: without it, the realtime table has no onnxruntime rows and says so
    from stewart import export as onnx_export
except ImportError:
    onnx_export = None

PAPER_NR_STEP_MS = TABLE_10_MS["newton_raphson"]  # previous pose as initial value


class Stepper(Protocol):
    def step(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> tuple: ...


@dataclass(frozen=True)
class Row:
    """One benchmark line: what was measured, our figure, a reference beside it, and the goal."""

    measurement: str
    unit: str
    value: float
    reference: str
    goal: str


def naive_newton_raphson(
    platform: PlatformSpec, lengths: np.ndarray, initial: np.ndarray, tol: float = NR_TOL, max_iter: int = NR_MAX_ITER
) -> np.ndarray:
    """The first NR anyone writes: forward-difference Jacobian, np.linalg.solve, one pose (6,)."""
    q = initial.copy()
    for _ in range(max_iter):
        residual = inverse_kinematics(platform, q) - lengths
        if np.abs(residual).max() <= tol:
            break
        h = 1e-7
        jac = np.stack([(inverse_kinematics(platform, q + h * e) - lengths - residual) / h for e in np.eye(6)], axis=1)
        q = q - np.linalg.solve(jac, residual)
    return q


def _per_call_us(
    solve: Callable[[np.ndarray, np.ndarray], np.ndarray], lengths: np.ndarray, start: np.ndarray, repeats: int
) -> float:
    """Median µs of one solve while tracking: each step starts from the previous solution."""
    samples = []
    for _ in range(repeats):
        previous = start
        for target in lengths:
            t0 = time.perf_counter_ns()
            previous = solve(target, previous)
            samples.append(time.perf_counter_ns() - t0)
    return float(np.median(samples)) / 1e3


def _median_seconds(work: Callable[[], object], repeats: int) -> float:
    work()  # warm-up: compilation, thread start
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def benchmark_motion(run: RunSpec, first: int, n_paths: int, n_steps: int) -> tuple[np.ndarray, ...]:
    """Pose, rate and acceleration (n_paths, n_steps, 6) of trajectories first … first + n_paths - 1.

    Drawn from the run's trajectory process at its Δt (``data.dt``) and seed, as its dataset's are.
    """
    indices = np.arange(first, first + n_paths)
    params = draw(run.platform, run.trajectory, n_steps, run.data.dt, run.seed, indices).parameters
    return motion(run.platform, run.trajectory, params, time_grid(n_steps, run.data.dt))


def kinematics_rows(run: RunSpec, steps: int, batch: int, repeats: int) -> list[Row]:
    """Time tracking NR at batch 1 (ours vs naive), batched NR, and IK + leg rates, on the run's trajectories.

    The batch is `batch` steps of whole ``data.n_steps``-step trajectories, each solved from the previous step's pose.
    """
    platform = run.platform
    poses = benchmark_motion(run, 0, 1, steps + 1)[0][0]
    lengths = inverse_kinematics(platform, poses)

    def ours(target: np.ndarray, previous: np.ndarray) -> np.ndarray:
        return forward_kinematics(platform, target, previous).pose

    def naive(target: np.ndarray, previous: np.ndarray) -> np.ndarray:
        return naive_newton_raphson(platform, target, previous)

    ours(lengths[1], poses[0])  # compile before timing
    ours_us = _per_call_us(ours, lengths[1:], poses[0], repeats)
    naive_us = _per_call_us(naive, lengths[1:], poses[0], max(1, repeats // 3))
    tracked = forward_kinematics(platform, lengths[1:], poses[:-1])

    n_paths = max(1, batch // (run.data.n_steps - 1))
    q, qd, qdd = benchmark_motion(run, 1, n_paths, run.data.n_steps)

    def steps_of(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x.reshape(-1, 6)[:batch])

    q_before = steps_of(q[:, :-1])  # each solve starts from the step before
    q_now, qd_now, qdd_now = steps_of(q[:, 1:]), steps_of(qd[:, 1:]), steps_of(qdd[:, 1:])
    batch = len(q_now)
    l_now = inverse_kinematics(platform, q_now)
    nr_s = _median_seconds(lambda: forward_kinematics(platform, l_now, q_before), repeats)
    ik_s = _median_seconds(lambda: inverse_kinematics(platform, q_now), repeats)
    rates_s = _median_seconds(lambda: leg_rates(platform, q_now, qd_now, qdd_now), repeats)

    return [
        Row(
            f"NR solve while tracking, batch 1, tol {NR_TOL:g}",
            "µs/solve",
            ours_us,
            f"naive numpy NR (FD Jacobian) {naive_us:.0f} µs: {naive_us / ours_us:.1f}× slower; "
            f"paper {PAPER_NR_STEP_MS} ms: {PAPER_NR_STEP_MS * 1e3 / ours_us:.0f}× slower",
            "≤ 20",
        ),
        Row(
            "NR iterations a step while tracking",
            "mean (max)",
            float(tracked.iterations.mean()),
            f"max {tracked.iterations.max()}, all converged: {bool(tracked.converged.all())}",
            "≤ 3",
        ),
        Row(f"batched NR while tracking, batch {batch:,}", "solves/s", batch / nr_s, "", "≥ 1e6"),
        Row(f"IK + analytic leg rates, batch {batch:,}", "poses/s", batch / rates_s, "", "≥ 5e6"),
        Row(f"IK only, batch {batch:,}", "poses/s", batch / ik_s, "", ""),
    ]


def data_rows(overrides: Sequence[str]) -> list[Row]:
    """Generate a dataset once, uncached, and report its time, throughput and the process's peak memory."""
    run = RunSpec.from_config(compose([*overrides, "data.cache_dir=null"]))
    platform, process, spec = run.platform, run.trajectory, run.data
    build_dataset(platform, process, replace(spec, n_trajectories=10, window=None), run.seed)  # compile
    start = time.perf_counter()
    dataset = build_dataset(platform, process, spec, run.seed)
    elapsed = time.perf_counter() - start
    steps = spec.n_trajectories * spec.n_steps
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    what = f"{spec.n_trajectories:,} trajectories × {spec.n_steps} steps, storage {spec.storage}"
    return [
        Row(f"generate {what}", "s", elapsed, f"{steps:.3g} steps", "≤ 60 for 1e8 steps"),
        Row("throughput", "steps/s", steps / elapsed, "draw with stroke rejection, samples, channel ranges", ""),
        Row("stroke-limit acceptance", "fraction", dataset.acceptance_rate, "", "about 0.28"),
        Row("peak RSS of the process", "GiB", peak_gib, "includes the torch import", "≤ 2"),
    ]


def training_rows(overrides: Sequence[str], epochs: int) -> list[Row]:
    """The median epoch time of `epochs` epochs of the composed experiment, on the CPU and on the GPU when there
    is one (else a row that says so), each a run in a throwaway MLflow store; the data cache is the config's."""
    with tempfile.TemporaryDirectory() as tmp:
        store = [f"logger.tracking_uri=sqlite:///{tmp}/mlflow.db", f"logger.artifact_location={tmp}/artifacts"]
        budget = [f"trainer.max_epochs={epochs}", "trainer.max_steps=null", "trainer.progress_bar=false"]
        rows = []
        for accelerator in ("cpu", "gpu") if torch.cuda.is_available() else ("cpu",):
            cfg = compose([*overrides, *store, *budget, f"trainer.accelerator={accelerator}"])
            metrics = train(cfg)
            what = f"experiment={cfg.preset}, {epochs} epochs"
            device = "CPU" if accelerator == "cpu" else torch.cuda.get_device_name(0)
            rows.append(Row(f"median epoch on the {device}", "s", metrics["test/median_epoch_time_s"], what, ""))
    if not torch.cuda.is_available():
        rows.append(Row("median epoch on a GPU", "s", math.nan, "not measured: no GPU", ""))
    return rows


def filter_rows(run: RunSpec, resolutions_um: Sequence[float], n: int = 20) -> list[Row]:
    """NR on the lengths of `n` trajectories of the run's process read by its encoder (``sensor=encoder``) at each
    resolution: position error, and linear acceleration RMSE (after the rates' warm-up) with backward
    differences and with a causal Savitzky-Golay filter tuned on `n` other trajectories."""
    if not isinstance(run.sensor, EncoderSpec):
        raise ValueError(f"sensor: the filter benchmark reads lengths with an encoder, got {run.sensor.name!r}")
    platform, dt, steps = run.platform, run.data.dt, run.data.n_steps

    def trajectories(first: int) -> tuple[np.ndarray, np.ndarray]:
        params = draw(platform, run.trajectory, steps, dt, run.seed, np.arange(first, first + n)).parameters
        return samples(platform, run.trajectory, params, steps, dt)

    (val_inputs, val_truth), (inputs, truth) = trajectories(0), trajectories(n)
    warm = run.eval.first_step(channels.RATE.start, dt)
    rows = []
    for resolution in resolutions_um:
        encoder = replace(run.sensor, resolution_um=resolution)
        val_lengths = encoder.measure(channels.split(val_inputs), dt, np.random.default_rng(1))[0]
        lengths = encoder.measure(channels.split(inputs), dt, np.random.default_rng(2))[0]
        tuned = FilteredNewtonFK.tuned(platform, dt, val_lengths, val_truth, FILTER_WINDOWS, FILTER_ORDERS, warm)
        pose, _, accel = tuned.track(lengths, truth[:, 0, channels.POSE])
        exact = truth[:, warm:, channels.ACCELERATION][..., channels.POSITION]  # ax, ay, az: one unit, m/s²
        differenced = backward_differences(pose, dt)[1][:, warm:, channels.POSITION]
        position = np.sqrt(np.mean((pose - truth[..., channels.POSE])[:, warm:, channels.POSITION] ** 2))
        rows += [
            Row(f"NR position error, {resolution:g} µm encoder", "µm RMSE", position * 1e6, "", ""),
            Row(f"NR + backward differences, {resolution:g} µm", "mm/s² RMSE", _rms(differenced - exact) * 1e3, "", ""),
            Row(
                f"NR + causal Savitzky-Golay, {resolution:g} µm",
                "mm/s² RMSE",
                _rms(accel[:, warm:, channels.POSITION] - exact) * 1e3,
                f"order {tuned.order}, window {tuned.window}, tuned on {n} other trajectories",
                "",
            ),
        ]
    return rows


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def _latency_us(stepper: Stepper, inputs: np.ndarray, repeats: int = 5, rates: bool = True) -> tuple[float, float]:
    """Median and p99 µs of one step over a trajectory (T, 18), run `repeats` times, state carried along;
    without `rates`, each step is given the lengths alone."""
    steps = [channels.split(x) if rates else channels.split(x)[:1] for x in inputs]
    stepper.step(*steps[0])  # compile before timing
    times = []
    for _ in range(repeats):
        for legs in steps:
            t0 = time.perf_counter_ns()
            stepper.step(*legs)
            times.append(time.perf_counter_ns() - t0)
    return float(np.median(times)) / 1e3, float(np.percentile(times, 99)) / 1e3


def step_latency_us(learned: LearnedFK, inputs: np.ndarray, repeats: int = 5) -> tuple[float, float]:
    """Median and p99 µs of one compiled step of a trained network over a trajectory's inputs (T, 18)."""
    return _latency_us(learned.stream(fast=True), inputs, repeats, rates=learned.takes_rates)


def step_latencies(models: Mapping[str, LearnedFK], run: RunSpec) -> dict[str, tuple[float, float]]:
    """Label -> median and p99 µs of one compiled step of each network, measured one after another in this
    process on the same trajectory: trajectory 0 of `run`'s process and seed."""
    params = draw(run.platform, run.trajectory, run.data.n_steps, run.data.dt, run.seed, np.arange(1)).parameters
    inputs = samples(run.platform, run.trajectory, params, run.data.n_steps, run.data.dt)[0][0]
    return {label: step_latency_us(learned, inputs) for label, learned in models.items()}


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


def latest_run(logger: LoggerSpec, filter_string: str) -> str:
    """The newest finished run matching `filter_string`; a clear error if there is none."""
    mlflow.set_tracking_uri(logger.uri)
    found = mlflow.search_runs(
        search_all_experiments=True,
        filter_string=f"{filter_string} and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"],
        max_results=1,
    )
    if found.empty:
        raise LookupError(f"no finished run with {filter_string} in {logger.uri}: train one with stewart-train")
    return str(found.run_id.iloc[0])


def _same_trajectories(a: RunSpec, b: RunSpec) -> bool:
    """Whether trajectory i of run `a` is trajectory i of run `b`."""
    return (a.platform, a.trajectory, a.seed, a.data.n_steps, a.data.dt) == (
        b.platform, b.trajectory, b.seed, b.data.n_steps, b.data.dt
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class TestSplit:
    """The test split an FK method is measured on: leg inputs (N, T, 6) ×3 and true poses (N, T, 6)."""

    platform: PlatformSpec
    legs: tuple[np.ndarray, np.ndarray, np.ndarray]
    truth: np.ndarray
    first_trajectory: np.ndarray  # (T, 18) inputs, streamed one step at a time for latency
    warm: int  # first step after the pose warm-up, as Table 7

    @classmethod
    def held_out(cls, run_ids: Sequence[str], logger: LoggerSpec) -> TestSplit:
        """The test split of the run of `run_ids` with the most trajectories, less any trajectory another of them
        trained or validated on: runs of one process and seed share trajectory i whatever their data size."""
        specs = [RunSpec.from_config(stored_config(logger, run_id)) for run_id in run_ids]
        run = max(specs, key=lambda spec: spec.data.n_trajectories)
        dataset = build_dataset(run.platform, run.trajectory, run.data, run.seed)
        test = dataset.splits["test"]
        for other in specs:
            if _same_trajectories(other, run):
                seen = split_indices(other.data.n_trajectories, other.data.split, other.seed)
                test = np.setdiff1d(test, np.concatenate([seen["train"], seen["val"]]))
        inputs, targets = dataset.fetch(test)
        warm = run.eval.first_step(channels.POSE.start, run.data.dt)
        return cls(run.platform, channels.split(inputs), channels.split(targets)[0], inputs[0], warm)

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


_TRANSIENT = "none needed; a start-up transient"


def newton_method(test: TestSplit) -> Method:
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


def learned_method(name: str, learned: LearnedFK, test: TestSplit, fast: bool, cold_start: str) -> Method:
    """A trained network, stepped compiled (`fast`) or in eager torch; batched as whole sequences."""
    return Method(name, learned.stream(fast=fast), lambda: learned.predict(*test.legs)[0], "no", cold_start)


def onnx_method(name: str, learned: LearnedFK, test: TestSplit, folder: Path, cold_start: str) -> Method:
    """A trained network exported to ONNX (`stewart.export`) into `folder`: stepped and batched by onnxruntime."""
    assert onnx_export is not None
    onnx_export.export(learned.model, folder, name)
    inputs = np.concatenate(test.legs, axis=-1)
    return Method(
        name,
        onnx_export.OnnxStepper(folder),
        lambda: onnx_export.run_sequences(folder, inputs)[..., channels.POSE],
        "no",
        cold_start,
    )


def hybrid_method(lstm: LearnedFK, test: TestSplit) -> Method:
    """The LSTM's estimate refined by a few NR iterations, falling back to the estimate where NR fails."""
    hybrid = HybridFK(lstm)
    seeded = hybrid.refine(test.legs[0], lstm.predict(*test.legs)[0])
    fallback = 1.0 - float(seeded.converged.mean())
    wrong = float(np.mean(seeded.converged & (np.abs(seeded.pose - test.truth).max(axis=-1) > 1e-4)))
    text = f"none needed; {fallback:.1%} of steps fall back to the LSTM, {wrong:.1%} converge to a wrong solution"

    def batched() -> np.ndarray:
        return hybrid.predict(*test.legs)[0]

    return Method(f"hybrid: LSTM + ≤ {hybrid.max_iter} NR", hybrid.stream(), batched, "no", text)


def measure(method: Method, test: TestSplit) -> dict[str, str]:
    """One row of the table: step latency, batched throughput and pose accuracy after the warm-up."""
    median, p99 = _latency_us(method.stepper, test.first_trajectory)
    seconds = _median_seconds(method.batched, 3)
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


def realtime_table(lstm_run: str, mlp_run: str, logger: LoggerSpec, best_lstm_run: str | None = None) -> pd.DataFrame:
    """Table 10, extended: latency, throughput, test pose accuracy and cold start of each FK method.

    The paper's LSTM, an MLP and, if given, the best LSTM, measured on trajectories none of them saw
    (:meth:`TestSplit.held_out`); with the onnx extra, the LSTM and MLP through onnxruntime; with CUDA, the
    eager LSTM on the GPU too.
    """
    lstm, mlp = LearnedFK.load(lstm_run, logger), LearnedFK.load(mlp_run, logger)
    test = TestSplit.held_out([lstm_run, mlp_run, *([best_lstm_run] if best_lstm_run else [])], logger)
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


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows as a Markdown table, values to 3 significant figures."""
    frame = pd.DataFrame(
        [(r.measurement, r.unit, f"{r.value:.3g}", r.reference, r.goal) for r in rows],
        columns=["measurement", "unit", "figure", "beside it", "goal"],
    )
    return markdown(frame)


@user_errors("python -m stewart.benchmark")
def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m stewart.benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="suite", required=True)
    kin = sub.add_parser("kinematics", help="NR forward kinematics and IK + leg rates")
    kin.add_argument("--steps", type=int, default=1000, help="tracking steps timed one at a time")
    kin.add_argument("--batch", type=int, default=1_000_000, help="samples in each batched call")
    kin.add_argument("--repeats", type=int, default=7, help="repeats behind each median")
    data = sub.add_parser("data", help="dataset generation: time, steps/s, peak memory")
    filters = sub.add_parser("filters", help="NR on encoder lengths: pose error, differenced and filtered rates")
    filters.add_argument("--resolutions", type=float, nargs="+", default=[1.0, 10.0, 100.0], help="encoder µm")
    training = sub.add_parser("training", help="median epoch time of an experiment on the CPU and on a GPU")
    training.add_argument("--epochs", type=int, default=3, help="epochs timed (default 3)")
    rt = sub.add_parser("realtime", help="Table 10: FK methods' step latency, throughput, accuracy, cold start")
    rt.add_argument("--lstm", help="run id or models:/ URI of the LSTM (default: the latest experiment=paper run)")
    rt.add_argument("--mlp", help="run id or models:/ URI of the MLP (default: the latest model=mlp run)")
    rt.add_argument("--best-lstm", help="run id or models:/ URI of the best LSTM (experiment=best_lstm): one row more")
    for suite in (kin, data, filters, training, rt):
        suite.add_argument("--out", type=Path, help="also write the table, with provenance, to this Markdown file")
        suite.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. platform=paper data=paper_100k")
    args = parser.parse_args(argv)

    extra: dict[str, str] = {}
    if args.suite == "kinematics":
        run = RunSpec.from_config(compose(args.overrides))
        table = markdown_table(kinematics_rows(run, args.steps, args.batch, args.repeats))
        title, packages = "Kinematics benchmark", ("numpy", "numba")
    elif args.suite == "filters":
        run = RunSpec.from_config(compose(["sensor=encoder", *args.overrides]))
        table = markdown_table(filter_rows(run, args.resolutions))
        title, packages = "NR and causal filters on encoder lengths", ("numpy", "numba", "scipy")
    elif args.suite == "training":
        table = markdown_table(training_rows(args.overrides or ["experiment=best"], args.epochs))
        title, packages = "Training benchmark", ("torch", "lightning")
    elif args.suite == "data":
        table = markdown_table(data_rows(args.overrides or ["data=paper_100k"]))
        title, packages = "Data generation benchmark", ("numpy", "numba", "torch")
    else:
        logger = LoggerSpec.from_config(compose(args.overrides).logger)
        lstm = args.lstm or latest_run(logger, "tags.experiment_preset = 'paper' and params.model.name = 'lstm'")
        mlp = args.mlp or latest_run(logger, "params.model.name = 'mlp'")
        # registry URIs (models:/name@alias) name their source runs, whose test splits the benchmark needs
        lstm, mlp = source_run(logger, lstm), source_run(logger, mlp)
        best_lstm = source_run(logger, args.best_lstm) if args.best_lstm else None
        frame = realtime_table(lstm, mlp, logger, best_lstm)
        if args.out:
            frame.to_csv(args.out.with_suffix(".csv"), index=False)
        paper = ", ".join(f"{k} {v} ms" for k, v in TABLE_10_MS.items())
        onnx = f" {frame.attrs['onnx']}." if frame.attrs["onnx"] else ""
        table = (
            markdown(frame) + f"\nGPU: {frame.attrs['gpu']}.{onnx} The paper's Table 10 (mean of 100 steps): {paper}.\n"
        )
        title, packages = "Real-time FK benchmark (Table 10, extended)", ("numpy", "numba", "torch")
        best = f", best LSTM {best_lstm}" if best_lstm else ""
        extra = {"MLflow_run_ids": f"LSTM {lstm}, MLP {mlp}{best}"}
    print(table)
    if args.out:
        command = " ".join(["python -m stewart.benchmark", *(argv if argv is not None else sys.argv[1:])])
        header = report_header(title, packages=packages, command=f"`{command}`", **extra)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp.write_text(header + "\n" + table)
        tmp.replace(args.out)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
