"""Fitting a causal filter after NR (``stewart-train model=fir|gated_fir|pose_lstm``) into an MLflow run, like
every model.

The training inputs are NR's poses of the training split's lengths as the run's `sensor` reads them, NR
started from each trajectory's true first pose; the targets are the exact pose rates and accelerations
(:mod:`stewart.training.filter_data`). The FIR is fitted in closed form over FIR_DRAWS noise draws
(:func:`stewart.core.window_filter.fit_fir`); the gated FIR bank starts from least-squares FIRs and, like the
pose LSTM, trains with Lightning, the noise fresh every epoch. Each is scored on the test split (fixed noise)
beside NR + the strongest classical bar (:mod:`stewart.solvers.bar`), tuned per rate group on the validation
split: the bar it must clear. The bar's SG for acceleration is the fallback a windowed filter uses until its
window is full.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import mlflow
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback
from omegaconf import DictConfig, OmegaConf

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.metrics import accuracy_table, flat_metrics, group_mse
from stewart.core.window_filter import FIRFilter, fit_fir
from stewart.data.dataset import Dataset, build_dataset
from stewart.model.filter_module import FilterLearner
from stewart.model.pose_filters import (
    GatedFIRBank,
    GatedFIRFilter,
    PoseFilter,
    PoseLSTM,
    PoseLSTMFilter,
    bank_lengths,
    increments,
)
from stewart.model.specs import learner_of
from stewart.solvers.bar import BarFilter, tuned_bar_filter
from stewart.solvers.learned_filter import FILTER_ARTIFACT, LearnedFilterFK
from stewart.tracking.runs import tracked_run
from stewart.tracking.store import run_tags, ui_link
from stewart.training.figures import loss_curve, prediction_panels
from stewart.training.filter_data import RATES, PoseFilterData, nr_poses, split_scale
from stewart.training.fitting import StopOnInterrupt, Trained, fit
from stewart.training.interrupts import deferred_interrupts
from stewart.training.record import median_epoch_time_s, run_params

# Rate groups whose RMSE after the warm-up the run reports against NR + the bar (pooled over their three channels).
RATE_GROUPS = {
    "velocity": ("vx", "vy", "vz"),
    "acceleration": ("ax", "ay", "az"),
    "attitude_rate": ("roll_rate", "pitch_rate", "yaw_rate"),
    "attitude_acceleration": ("roll_acc", "pitch_acc", "yaw_acc"),
}


FIR_DRAWS = 4  # sensor-noise draws (epochs 0 … 3) of the training split the closed-form FIR is fitted over


BANK_SIZE = 4  # FIRs in a gated bank: W, W/2, W/4, W/8 samples


def pooled_after_warmup(table: Mapping[str, float]) -> dict[str, float]:
    """RMSE after the warm-up of each rate group, pooled over its channels (root mean square), table units."""
    return {group: float(np.sqrt(np.mean([table[c] ** 2 for c in names]))) for group, names in RATE_GROUPS.items()}


def target_scale(truth: np.ndarray) -> np.ndarray:
    """The spread (12,) of each exact rate and acceleration in `truth` (N, T, 18): what a learner's outputs and
    loss are scaled by."""
    return truth[..., RATES].reshape(-1, 12).std(axis=0) + 1e-12


def closed_form_fir(spec: RunSpec, dataset: Dataset, window: int, fallback: tuple[int, int]) -> FIRFilter:
    """The least-squares FIR of `window` samples, and its warm-up ladder, on FIR_DRAWS noise draws of the
    training split, each family of a mixture weighed alike (:func:`stewart.training.filter_data.split_scale`)."""
    draws = [nr_poses(spec, dataset, "train", epoch) for epoch in range(FIR_DRAWS)]
    poses = np.concatenate([p for p, _ in draws])
    truth = np.concatenate([t for _, t in draws])
    scale = np.concatenate([split_scale(dataset, "train", t) for _, t in draws])
    rates, accels = truth[..., channels.RATE], truth[..., channels.ACCELERATION]
    return fit_fir(poses, rates, accels, window, spec.data.dt, fallback, scale)


def bank_members(spec: RunSpec, dataset: Dataset, poses: np.ndarray, truth: np.ndarray) -> list[np.ndarray]:
    """The gated bank's members at the start, (2, 6, L) each: least-squares FIRs (each family weighed alike)
    on all training trajectories over W, W/2, W/4 and W/8 samples, and, on a mixture, over W samples on each
    member family's trajectories alone: experts the gate learns to tell apart."""
    rates, accels, dt = truth[..., channels.RATE], truth[..., channels.ACCELERATION], spec.data.dt
    groups = [(np.arange(len(poses)), length) for length in bank_lengths(spec.model.window, BANK_SIZE)]
    member = dataset.parameters.arrays.get("member")
    if member is not None:
        ours = member[dataset.splits["train"]]
        groups += [(np.flatnonzero(ours == k), spec.model.window) for k in np.unique(ours)]
    members, scale = [], split_scale(dataset, "train", truth)
    for rows, length in groups:
        fir = fit_fir(poses[rows], rates[rows], accels[rows], length, dt, scale=scale[rows], ladder=False)
        members.append(np.stack([fir.rate_weights, fir.accel_weights]))
    return members


def _gated_bank(spec: RunSpec, dataset: Dataset, poses: np.ndarray, truth: np.ndarray) -> GatedFIRBank:
    """The untrained gated FIR bank, its members least squares' (:func:`bank_members`)."""
    members = bank_members(spec, dataset, poses, truth)
    model = spec.model
    lengths = [m.shape[-1] for m in members]
    return GatedFIRBank(lengths, target_scale(truth), model.hidden_size, model.num_layers, model.activation, members)


def _gated_filter(
    net: GatedFIRBank, spec: RunSpec, fallback: tuple[int, int], ladder: tuple[FIRFilter, ...]
) -> GatedFIRFilter:
    model = spec.model
    shape = {"hidden": model.hidden_size, "layers": model.num_layers, "activation": model.activation}
    return GatedFIRFilter(spec.data.dt, *fallback, ladder=ladder, net=net, **shape)


def _pose_lstm(spec: RunSpec, dataset: Dataset, poses: np.ndarray, truth: np.ndarray) -> PoseLSTM:
    """The untrained pose LSTM, its inputs scaled by the spread of NR's pose increments."""
    input_scale = increments(poses).reshape(-1, 6).std(axis=0) + 1e-12
    return PoseLSTM(input_scale, target_scale(truth), spec.model.hidden_size, spec.model.num_layers)


def _pose_lstm_filter(
    net: PoseLSTM, spec: RunSpec, _fallback: tuple[int, int], _ladder: tuple[FIRFilter, ...]
) -> PoseLSTMFilter:
    return PoseLSTMFilter(spec.data.dt, net, spec.model.hidden_size, spec.model.num_layers)


@dataclass(frozen=True)
class LearnedFilter:
    """A filter kind that learns with Lightning: its untrained `network` (from the first noise draw's NR poses
    and exact rates), and `as_filter`, its trained network as a float64 filter (a windowed one warming up on the
    least-squares ladder, then the tuned SG fallback)."""

    network: Callable[[RunSpec, Dataset, np.ndarray, np.ndarray], torch.nn.Module]
    as_filter: Callable[[Any, RunSpec, tuple[int, int], tuple[FIRFilter, ...]], PoseFilter]


# model.name -> its learned filter; fir is fitted in closed form (model/specs.py's LEARNERS: trained=False)
LEARNED_FILTERS = {
    "gated_fir": LearnedFilter(_gated_bank, _gated_filter),
    "pose_lstm": LearnedFilter(_pose_lstm, _pose_lstm_filter),
}


def learner(spec: RunSpec, dataset: Dataset) -> tuple[FilterLearner, PoseFilterData]:
    """The untrained Lightning module and its data, on the first noise draw: windows for a windowed filter,
    whole sequences (their warm-up out of the loss) for one that reads the stream."""
    name = spec.model.name
    if name not in LEARNED_FILTERS:
        raise ValueError(f"model.name: {name} is no learned filter after NR; those are {', '.join(LEARNED_FILTERS)}")
    torch.manual_seed(spec.seed)
    poses, truth = nr_poses(spec, dataset, "train", epoch=0)
    net = LEARNED_FILTERS[name].network(spec, dataset, poses, truth)
    if learner_of(name).windowed:
        return FilterLearner(net, spec.optim), PoseFilterData(spec, dataset, spec.model.window, spec.data.batch_size)
    skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
    return FilterLearner(net, spec.optim, skip), PoseFilterData(spec, dataset, None, spec.data.batch_size)


def trained_filter(
    learned: FilterLearner, checkpoint: Path, spec: RunSpec, fallback: tuple[int, int], ladder: tuple[FIRFilter, ...]
) -> PoseFilter:
    """The best checkpoint's network as a float64 filter; a windowed one warms up on `ladder`, then `fallback`."""
    state = torch.load(checkpoint, map_location="cpu", weights_only=True)["state_dict"]
    learned.load_state_dict(state)
    return LEARNED_FILTERS[spec.model.name].as_filter(learned.net.double().eval(), spec, fallback, ladder)


def train_filter(
    cfg: DictConfig,
    callbacks: Sequence[Callback] = (),
    tags: Mapping[str, str] | None = None,
    run_id: str | None = None,
    name: str | None = None,
    on_start: Callable[[str], None] | None = None,
) -> Trained:
    """Fit the run's filter (continuing run `run_id` from its last checkpoint if given), score it and NR + the
    strongest bar on the test split, log both to one MLflow run; return it with the test metrics (``test/…`` the
    filter's, ``test/bar/…`` the bar's, ``…/rmse_after_warmup/<group>`` pooled over a rate group's channels,
    ``test/bar_over_filter/<group>``)."""
    spec = RunSpec.from_config(cfg)
    window = spec.model.window if spec.model.windowed else None  # None: the whole stream (pose_lstm)
    if window is not None and window > spec.data.n_steps:
        raise ValueError(f"model.window ({window}) is longer than the data (data.n_steps={spec.data.n_steps})")
    trained = spec.model.trained
    if run_id and not trained:
        raise ValueError(f"run {run_id} fitted a filter in closed form: there is nothing to resume, fit it again")
    L.seed_everything(spec.seed, workers=True, verbose=False)
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    params = None if run_id else run_params(cfg)
    all_tags = run_tags(spec.preset) | dict(tags or {})
    with (
        tracked_run(spec.logger, name, params, all_tags, run_id, on_start) as run,
        deferred_interrupts() as ctrl_c,
    ):
        if not run_id:
            mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        val_poses, val_truth = nr_poses(spec, dataset, "val", epoch=None)
        skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
        bar = tuned_bar_filter(spec.platform, spec.data.dt, val_poses, val_truth, skip)
        fallback = bar.savgol  # the bar's SG stands in before the warm-up ladder's first FIR
        closed = None if window is None else closed_form_fir(spec, dataset, window, fallback)
        if not trained:  # fitted in closed form
            pose_filter: PoseFilter = closed
        else:
            learned, data = learner(spec, dataset)
            stop = StopOnInterrupt(ctrl_c)
            fitted = fit(
                spec, data, learned, run.info.run_id, [*callbacks, stop], bool(run_id), reload_every_epoch=True
            )
            ctrl_c.check()
            ladder = () if closed is None else closed.ladder  # the learned filter warms up on least squares'
            pose_filter = trained_filter(learned, fitted.best_checkpoint, spec, fallback, ladder)
        metrics = score_and_log(spec, dataset, LearnedFilterFK(spec.platform, pose_filter), bar, run.info.run_id)
        ctrl_c.check()
        print(
            f"\nMLflow run {run.info.run_id} ({spec.logger.uri}); browse the runs at {ui_link(run.info.experiment_id)}"
        )
        for group in RATE_GROUPS:
            print(f"{group}: NR + the strongest bar / NR + filter = {metrics[f'test/bar_over_filter/{group}']:.3g}")
        return Trained(run.info.run_id, metrics)


def score_and_log(
    spec: RunSpec, dataset: Dataset, estimator: LearnedFilterFK, bar: BarFilter, run_id: str
) -> dict[str, float]:
    """Score the filter and the bar on the test split; log the metrics, the filter, its figures."""
    test_poses, test_truth = nr_poses(spec, dataset, "test", epoch=None)
    predictions = {
        "test": channels.join(test_poses, *estimator.filter.apply(test_poses)),
        "test/bar": channels.join(test_poses, *bar.apply(test_poses)),
    }
    metrics: dict[str, float] = {}
    pooled = {}
    for prefix, prediction in predictions.items():
        table = accuracy_table(test_truth, prediction, spec.data.dt, spec.eval)
        metrics |= flat_metrics(table, group_mse(test_truth, prediction), prefix)
        pooled[prefix] = pooled_after_warmup(table["rmse_after_warmup"])
        metrics |= {f"{prefix}/rmse_after_warmup/{group}": value for group, value in pooled[prefix].items()}
    metrics |= {f"test/bar_over_filter/{g}": pooled["test/bar"][g] / pooled["test"][g] for g in RATE_GROUPS}
    metrics["model/parameters"] = float(estimator.filter.n_parameters)
    if math.isfinite(epoch_s := median_epoch_time_s(run_id)):  # a filter fitted in closed form has no epochs
        metrics["test/median_epoch_time_s"] = epoch_s
    mlflow.log_metrics(metrics)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        estimator.save(folder / Path(FILTER_ARTIFACT).name)
        mlflow.log_artifact(str(folder / Path(FILTER_ARTIFACT).name), str(Path(FILTER_ARTIFACT).parent))
        (folder / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
        if spec.eval.figures:
            if spec.model.trained:
                loss_curve(run_id, folder / "loss_curve.png")
            k = min(max(spec.eval.figure_trajectory, 0), len(test_truth) - 1)
            rates = range(channels.RATE.start, channels.ACCELERATION.stop)
            title = f"Velocity and acceleration, test trajectory {k}: NR + {spec.model.name}"
            prediction_panels(
                test_truth[k],
                predictions["test"][k],
                spec.data.dt,
                rates,
                title,
                "NR + filter",
                folder / "velocity_acceleration.png",
            )
        mlflow.log_artifacts(str(folder))
    return metrics
