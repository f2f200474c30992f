"""Scoring a trained model: the paper's Tables 7-9 for any run or checkpoint, on any dataset, or on every
(family, sensor) set of a suite beside Newton-Raphson, NR + filter and the hybrid."""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import mlflow
import numpy as np
import pandas as pd
from mlflow.entities import Metric
from omegaconf import OmegaConf

from stewart.config.schemas import EvaluateSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec
from stewart.core.metrics import EvalSpec, accuracy_table, flat_metrics, group_mse
from stewart.core.paper import TABLE_7_9
from stewart.core.sensors import SensorSpec
from stewart.core.window_filter import FIRFilter, fit_fir
from stewart.data.dataset import Dataset
from stewart.data.suite import SuiteSpec, family_set, measured
from stewart.model.module import ForwardKinematicsModel
from stewart.solvers.bar import BarFilter, tuned_bar_filter
from stewart.solvers.hybrid import HybridFK
from stewart.solvers.learned import LearnedFK
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import NewtonFK
from stewart.solvers.rate_scores import nr_truth
from stewart.tracking.store import is_checkpoint


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A model's predictions on a set of trajectories and their accuracy."""

    truth: np.ndarray  # (N, T, 18) SI
    prediction: np.ndarray  # (N, T, 18) SI
    table: pd.DataFrame  # per channel, table units
    mse: dict[str, float]  # per group, SI
    figure_trajectory: int
    model_kind: str  # the network that predicted: "LSTM" or "MLP"

    @property
    def metrics(self) -> dict[str, float]:
        """Flat MLflow metrics: test/rmse/<channel>, test/max_error/<channel>, test/mse/<group>, …"""
        return flat_metrics(self.table, self.mse)


def evaluate_arrays(
    model: ForwardKinematicsModel, inputs: np.ndarray, targets: np.ndarray, dt: float, spec: EvalSpec
) -> Evaluation:
    """Predict physical targets from physical inputs (N, T, 18) and score them."""
    prediction = model.predict_physical(inputs)
    table = accuracy_table(targets, prediction, dt, spec)
    figure = min(max(spec.figure_trajectory, 0), len(targets) - 1)
    return Evaluation(targets, prediction, table, group_mse(targets, prediction), figure, model.spec.name.upper())


def evaluate_split(
    model: ForwardKinematicsModel, dataset: Dataset, split: str, spec: EvalSpec, sensor: SensorSpec
) -> Evaluation:
    """:func:`evaluate_arrays` on one split of a dataset, its inputs read through `sensor` with fixed noise."""
    inputs, targets = dataset.read(dataset.splits[split], sensor)
    return evaluate_arrays(model, inputs, targets, dataset.spec.dt, spec)


# A suite scores the run's network ("model"), Newton-Raphson tracking (with the sensor's rates, and with a
# causal filter on its poses) and the hybrid of both.


SUITE_COLUMNS = ("estimator", "family", "sensor", "channel", "rmse", "rmse_after_warmup", "max_error")


def predictions(
    model: ForwardKinematicsModel, inputs: np.ndarray, truth: np.ndarray, filtered: BarFilter, exact: bool
) -> dict[str, np.ndarray]:
    """Each estimator's (N, T, 18) prediction from leg inputs (N, T, 18) as a sensor measured them: the network;
    NR tracking the measured lengths from the true first pose with exact pose rates from the measured leg rates
    (those of the sensor's own estimator); NR with `filtered`'s causal filter on its poses instead; the hybrid,
    given what the network reads, with exact pose rates where the sensor is `exact`, else the network's rates
    (NR's pose rates from estimated leg rates are the newton_raphson estimator already)."""
    learned = LearnedFK(model)
    legs = channels.split(inputs)
    start = truth[:, 0, channels.POSE]
    return {
        "model": model.predict_physical(inputs),
        "newton_raphson": channels.join(*NewtonFK(model.platform, initial_pose=start).track(*legs)),
        "newton_raphson_filter": channels.join(*filtered.track(legs[0], start)),
        "hybrid": channels.join(
            *HybridFK(learned, learned_rates=not exact).predict(*(legs if learned.takes_rates else legs[:1]))
        ),
    }


def filter_predictions(
    fk: LearnedFilterFK, inputs: np.ndarray, truth: np.ndarray, filtered: BarFilter, oracle: FIRFilter
) -> dict[str, np.ndarray]:
    """The estimators of a filter run, each (N, T, 18), from leg inputs (N, T, 18) as a sensor measured them, NR
    tracking the measured lengths from the true first pose: NR with the sensor's own leg rates; NR + `filtered`
    (the strongest bar, tuned on the family); NR + the run's learned filter; NR + `oracle`, an FIR fitted on the
    family."""
    legs = channels.split(inputs)
    start = truth[:, 0, channels.POSE]
    newton = NewtonFK(fk.platform, initial_pose=start).track(*legs)
    pose = newton[0]  # one NR tracking of the lengths serves every estimator
    return {
        "newton_raphson": channels.join(*newton),
        "newton_raphson_filter": channels.join(pose, *filtered.apply(pose)),
        "newton_raphson_learned_filter": channels.join(pose, *fk.filter.apply(pose)),
        "newton_raphson_fir_oracle": channels.join(pose, *oracle.apply(pose)),
    }


WINDOWLESS_ORACLE = 251  # samples of the per-family FIR beside a filter with no window of its own (the pose LSTM)


def tuned_filter(
    platform: PlatformSpec, dt: float, poses: np.ndarray, truth: np.ndarray, protocol: EvalSpec
) -> BarFilter:
    """NR + the strongest classical bar (:mod:`stewart.solvers.bar`), tuned per rate group on validation poses
    (N, T, 6) and targets (N, T, 18) after the rates' warm-up of `protocol`."""
    return tuned_bar_filter(platform, dt, poses, truth, protocol.first_step(channels.RATE.start, dt))


def oracle_fir(poses: np.ndarray, truth: np.ndarray, window: int, dt: float, fallback: BarFilter) -> FIRFilter:
    """The least-squares FIR of `window` samples fitted on one family's oracle poses (N, T, 6) and targets
    (N, T, 18), the SG `fallback` chose for acceleration standing in before the window is full."""
    rates, accels = truth[..., channels.RATE], truth[..., channels.ACCELERATION]
    return fit_fir(poses, rates, accels, min(window, poses.shape[1]), dt, fallback.savgol)


def score_suite(
    estimator: ForwardKinematicsModel | LearnedFilterFK, suite: SuiteSpec, protocol: EvalSpec
) -> pd.DataFrame:
    """One row a (estimator, family, sensor, channel) of Tables 7-9's channels: RMSE (all steps), RMSE and
    Max Error after the warm-up, in table units (m, deg, …). A network is scored beside NR, NR + the strongest
    bar and the hybrid (:func:`predictions`), a filter run beside NR, NR + the bar and the per-family FIR
    (:func:`filter_predictions`); the bar is tuned on each (family, sensor)'s validation set."""
    platform = estimator.platform
    if isinstance(estimator, LearnedFilterFK):
        estimator.check_dt(suite.dt, "suite.dt")
        family_predictions = functools.partial(_filter_family, estimator)
    else:
        family_predictions = functools.partial(_network_family, estimator)
    rows = []
    for family in suite.families:
        inputs, truth = family_set(platform, suite, family)
        for sensor in suite.sensors:
            val_poses, val_truth = nr_truth(platform, suite, family, sensor, "validation")
            filtered = tuned_filter(platform, suite.dt, val_poses, val_truth, protocol)
            measurement = measured(suite, family, sensor, inputs)
            found = family_predictions(suite, family, sensor, measurement, truth, filtered)
            for name, prediction in found.items():
                table = accuracy_table(truth, prediction, suite.dt, protocol)
                for channel, row in table.iterrows():
                    rows.append((name, family, sensor, channel, row.rmse, row.rmse_after_warmup, row.max_error))
    return pd.DataFrame(rows, columns=list(SUITE_COLUMNS))


def _filter_family(
    fk: LearnedFilterFK,
    suite: SuiteSpec,
    family: str,
    sensor: str,
    inputs: np.ndarray,
    truth: np.ndarray,
    filtered: BarFilter,
) -> dict[str, np.ndarray]:
    """:func:`filter_predictions` of one (family, sensor), beside the family's oracle FIR of the filter's window."""
    window = fk.filter.window or WINDOWLESS_ORACLE
    oracle = oracle_fir(*nr_truth(fk.platform, suite, family, sensor, "oracle"), window, suite.dt, filtered)
    return filter_predictions(fk, inputs, truth, filtered, oracle)


def _network_family(
    model: ForwardKinematicsModel,
    suite: SuiteSpec,
    family: str,
    sensor: str,
    inputs: np.ndarray,
    truth: np.ndarray,
    filtered: BarFilter,
) -> dict[str, np.ndarray]:
    """:func:`predictions` of one (family, sensor)."""
    return predictions(model, inputs, truth, filtered, suite.sensors[sensor].exact)


def metric_name(estimator: str, family: str, sensor: str, metric: str, channel: str) -> str:
    """MLflow name of one score: suite/<family>/<sensor>/<metric>/<channel> for the model, and
    suite_<estimator>/… for the baselines."""
    prefix = "suite" if estimator == "model" else f"suite_{estimator}"
    return f"{prefix}/{family}/{sensor}/{metric}/{channel}"


def suite_metrics(frame: pd.DataFrame) -> dict[str, float]:
    """The scores of :func:`score_suite` as flat MLflow metrics (finite ones only)."""
    found = {}
    for row in frame.itertuples(index=False):
        for metric in ("rmse", "rmse_after_warmup", "max_error"):
            value = float(getattr(row, metric))
            if np.isfinite(value):
                found[metric_name(row.estimator, row.family, row.sensor, metric, row.channel)] = value
    return found


def comparison_table(table: pd.DataFrame) -> pd.DataFrame:
    """Tables 7-9: our RMSE, Max Error (after the warm-up), phase delay and grade beside the paper's."""
    rows = {}
    for name, (paper_rmse, paper_max) in TABLE_7_9.items():
        ours = table.loc[name]
        rows[name] = {
            "unit": ours["unit"],
            "rmse": ours["rmse"],
            "paper_rmse": paper_rmse,
            "paper/ours": paper_rmse / ours["rmse"],
            "max_error": ours["max_error"],
            "paper_max_error": paper_max,
            "phase_delay_s": ours["phase_delay_s"],
            "grade": ours["grade"],
        }
    return pd.DataFrame.from_dict(rows, orient="index")


def log_suite(spec: EvaluateSpec, frame: pd.DataFrame) -> None:
    """Log a suite's scores to the evaluated MLflow run: its metrics, suite/<name>/suite.csv and the suite
    itself, suite/<name>/suite.yaml, so what was scored can be drawn again."""
    if spec.suite is None or is_checkpoint(spec.run):
        return
    client = mlflow.MlflowClient(spec.logger.uri)
    stamp = int(time.time() * 1000)
    scores = [Metric(key, value, stamp, 0) for key, value in suite_metrics(frame).items()]
    for start in range(0, len(scores), 1000):  # MLflow takes at most 1000 metrics a batch
        client.log_batch(spec.run, metrics=scores[start : start + 1000])
    client.log_text(spec.run, frame.to_csv(index=False), f"suite/{spec.suite.name}/suite.csv")
    client.log_text(
        spec.run, OmegaConf.to_yaml(OmegaConf.structured(spec.suite)), f"suite/{spec.suite.name}/suite.yaml"
    )


def suite_summary(frame: pd.DataFrame, estimator: str = "model") -> pd.DataFrame:
    """`estimator`'s RMSE on each (family, sensor) (rows) for each row of Tables 7-9 (columns), in table units."""
    rows = frame[(frame["estimator"] == estimator) & frame["channel"].isin(list(TABLE_7_9))]
    table = rows.pivot_table(index=["family", "sensor"], columns="channel", values="rmse", sort=False)
    return table[list(TABLE_7_9)]
