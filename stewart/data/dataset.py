"""Datasets of leg sequences (input) and pose sequences (target) (docs/spec.md, "Training data").

A dataset is N trajectories of `n_steps` steps. Its inputs are the 18 channels of
leg lengths, rates and accelerations, its targets the 18 channels of pose, pose
rate and pose acceleration (:mod:`stewart.core.channels`). A sensor model
(:mod:`stewart.core.sensors`) reads the exact legs as they are served: noise drawn
afresh each training epoch, fixed on validation and test; a model is served the
channels `data.inputs` names. It is split by trajectory, normalised per channel
to [-1, 1] on the training split (eq. 3-7), and cached on disk. With
``storage: stream`` only the trajectory parameters are kept and samples are
generated batch by batch, so 1e8 steps never sit in memory.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stewart.core import sensors
from stewart.core._jit import data as jit
from stewart.core.channels import INPUT_NAMES, INPUT_SETS, N_CHANNELS, TARGET_NAMES
from stewart.core.errors import CorruptFileError
from stewart.core.kinematics import PlatformSpec
from stewart.core.npz import Chunked, read_npz, write_npz
from stewart.core.parallel import run_rows
from stewart.core.sampling import Parameters
from stewart.core.sensors import SensorSpec
from stewart.core.streams import Stream, seed_sequence
from stewart.core.trajectories import GENERATOR_VERSION, TrajectorySpec, draw
from stewart.data.normaliser import Normaliser
from stewart.data.samples import samples
from stewart.data.spec import SPLITS, DataSpec, split_indices

log = logging.getLogger(__name__)


# Bump when the layout of samples or of the cache file changes (with GENERATOR_VERSION, part of the cache key).
FORMAT_VERSION = 2


# Cache members of the trajectory parameters: param.<name>.
_PARAMETER = "param."


@dataclass(frozen=True, eq=False)
class Dataset:
    """N trajectories, their split, their per-split channel ranges and, when materialised, their samples."""

    platform: PlatformSpec
    process: TrajectorySpec
    spec: DataSpec
    seed: int
    parameters: Parameters  # trajectory i at row i
    candidates: np.ndarray  # (N,) candidates drawn for each trajectory
    splits: dict[str, np.ndarray]  # trajectory indices
    ranges: dict[str, np.ndarray]  # per split, (2, 36): min and max of [inputs, targets]
    inputs: np.ndarray | None = None  # (N, T, 18) float64 when materialised
    targets: np.ndarray | None = None

    @property
    def acceptance_rate(self) -> float:
        """Accepted trajectories / candidates drawn (stroke-limit rejection)."""
        return len(self.parameters) / float(self.candidates.sum())

    @property
    def key(self) -> dict[str, Any]:
        """Everything that determines its content (:func:`cache_key`)."""
        return cache_key(self.platform, self.process, self.spec, self.seed)

    @property
    def fingerprint(self) -> str:
        """The hash of its :attr:`key`, as its cache file is named."""
        return fingerprint(self.key)

    @property
    def input_normaliser(self) -> Normaliser:
        """Fitted on the training split's exact inputs, the channels a model reads (``data.inputs``)."""
        served = INPUT_SETS[self.spec.inputs]
        return Normaliser(self.ranges["train"][0, served], self.ranges["train"][1, served])

    @property
    def target_normaliser(self) -> Normaliser:
        """Fitted on the training split's targets."""
        return Normaliser(self.ranges["train"][0, N_CHANNELS:], self.ranges["train"][1, N_CHANNELS:])

    def fetch(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical float64 inputs and targets (n, T, 18) of trajectories `indices`."""
        if self.inputs is not None and self.targets is not None:
            return self.inputs[indices], self.targets[indices]
        return samples(self.platform, self.process, self.parameters.take(indices), self.spec.n_steps, self.spec.dt)

    def read(self, indices: np.ndarray, sensor: SensorSpec, epoch: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Inputs of trajectories `indices` as `sensor` measures them, and their exact targets, (n, T, 18) each.

        Trajectory i's noise comes from (seed, i) and, in training, the `epoch`: fresh every epoch, whatever
        the batches; with `epoch` None (validation, test) it is the same on every call.
        """
        inputs, targets = self.fetch(indices)
        if sensor.exact:
            return inputs, targets
        draw = 0 if epoch is None else 1 + epoch
        streams = [seed_sequence(self.seed, Stream.SENSOR_NOISE, i, draw) for i in indices]
        return sensors.read(sensor, inputs, self.spec.dt, streams), targets

    def chunks(self, indices: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """:meth:`fetch` in chunks of ``spec.chunk_trajectories``, in the order of `indices`."""
        for start in range(0, len(indices), self.spec.chunk_trajectories):
            yield self.fetch(indices[start : start + self.spec.chunk_trajectories])


def cache_key(platform: PlatformSpec, process: TrajectorySpec, spec: DataSpec, seed: int) -> dict[str, Any]:
    """Everything that determines a dataset's content, as plain JSON-able values."""
    content = {k: getattr(spec, k) for k in ("n_trajectories", "n_steps", "dt", "split", "storage")}
    return {
        "platform": dataclasses.asdict(platform),
        "trajectory": dataclasses.asdict(process),
        "data": content,
        "seed": seed,
        "generator_version": GENERATOR_VERSION,
        "format_version": FORMAT_VERSION,
    }


def fingerprint(key: Mapping[str, Any]) -> str:
    """A short hash of a :func:`cache_key`: equal for datasets of equal content."""
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]


def cache_path(cache_dir: str | Path, key: Mapping[str, Any]) -> Path:
    """Where the dataset of `key` is cached: its fingerprint."""
    return Path(cache_dir) / f"dataset-{fingerprint(key)}.npz"


def build_dataset(
    platform: PlatformSpec,
    process: TrajectorySpec,
    spec: DataSpec,
    seed: int,
    progress: Callable[[int], None] | None = None,
) -> Dataset:
    """The dataset of these configs and seed: from the cache when it is there and intact, else generated.

    `progress`, if given, is called with the number of trajectories finished after each chunk.
    A corrupt or mismatched cache file is reported, then regenerated.
    """
    key = cache_key(platform, process, spec, seed)
    path = cache_path(spec.cache_dir, key) if spec.cache_dir is not None else None
    if path is not None and path.exists():
        try:
            return _load(path, key, platform, process, spec, seed)
        except CorruptFileError as error:
            log.warning("data cache %s is unusable (%s); regenerating it", path, error)
    dataset = _generate(platform, process, spec, seed, progress)
    if path is not None:
        _save(path, key, dataset)
    return dataset


def _generate(
    platform: PlatformSpec,
    process: TrajectorySpec,
    spec: DataSpec,
    seed: int,
    progress: Callable[[int], None] | None,
) -> Dataset:
    n = spec.n_trajectories
    splits = split_indices(n, spec.split, seed)
    split_of = np.empty(n, dtype=np.int64)
    for k, name in enumerate(SPLITS):
        split_of[splits[name]] = k
    drawn_parts = []
    candidates = np.empty(n, dtype=np.int64)
    low = np.full((len(SPLITS), 2 * N_CHANNELS), np.inf)
    high = np.full((len(SPLITS), 2 * N_CHANNELS), -np.inf)
    keep = spec.storage == "memory"
    shape = (n, spec.n_steps, N_CHANNELS)
    inputs, targets = (np.empty(shape), np.empty(shape)) if keep else (None, None)
    for start in range(0, n, spec.chunk_trajectories):
        rows = np.arange(start, min(start + spec.chunk_trajectories, n))
        drawn = draw(platform, process, spec.n_steps, spec.dt, seed, rows)
        drawn_parts.append(drawn.parameters)
        candidates[rows] = drawn.candidates
        chunk_inputs, chunk_targets = samples(platform, process, drawn.parameters, spec.n_steps, spec.dt)
        (in_low, in_high), (out_low, out_high) = _trajectory_ranges(chunk_inputs), _trajectory_ranges(chunk_targets)
        chunk_low, chunk_high = np.hstack([in_low, out_low]), np.hstack([in_high, out_high])
        for k in range(len(SPLITS)):
            mine = split_of[rows] == k
            if mine.any():
                low[k] = np.minimum(low[k], chunk_low[mine].min(axis=0))
                high[k] = np.maximum(high[k], chunk_high[mine].max(axis=0))
        if inputs is not None and targets is not None:
            inputs[rows], targets[rows] = chunk_inputs, chunk_targets
        if progress is not None:
            progress(len(rows))
    ranges = {name: np.stack([low[k], high[k]]) for k, name in enumerate(SPLITS)}
    parameters = Parameters.concatenate(drawn_parts)
    return Dataset(platform, process, spec, seed, parameters, candidates, splits, ranges, inputs, targets)


def _trajectory_ranges(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-trajectory min and max of each channel: values (n, T, C) -> (n, C), (n, C)."""
    low, high = np.empty(values.shape[::2]), np.empty(values.shape[::2])
    run_rows(jit.channel_range_kernel, (values, low, high), min_rows=8)
    return low, high


def _save(path: Path, key: Mapping[str, Any], dataset: Dataset) -> None:
    arrays: dict[str, np.ndarray] = {
        **{f"{_PARAMETER}{key}": value for key, value in dataset.parameters.arrays.items()},
        "candidates": dataset.candidates,
        **{f"split_{name}": idx for name, idx in dataset.splits.items()},
        **{f"range_{name}": r for name, r in dataset.ranges.items()},
    }
    if dataset.inputs is not None and dataset.targets is not None:
        arrays |= {"inputs": dataset.inputs, "targets": dataset.targets}
    write_npz(path, arrays, meta={"key": key, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")})


def _load(
    path: Path, key: Mapping[str, Any], platform: PlatformSpec, process: TrajectorySpec, spec: DataSpec, seed: int
) -> Dataset:
    arrays, meta = read_npz(path)
    if meta.get("key") != json.loads(json.dumps(key)):
        raise CorruptFileError(f"its key does not match the requested configuration: {meta.get('key')}")
    parameters = {name.removeprefix(_PARAMETER): a for name, a in arrays.items() if name.startswith(_PARAMETER)}
    if not parameters:
        raise CorruptFileError("it holds no trajectory parameters")
    try:
        dataset = Dataset(
            platform,
            process,
            spec,
            seed,
            Parameters(parameters),
            arrays["candidates"],
            {name: arrays[f"split_{name}"] for name in SPLITS},
            {name: arrays[f"range_{name}"] for name in SPLITS},
            arrays.get("inputs"),
            arrays.get("targets"),
        )
    except KeyError as error:
        raise CorruptFileError(f"missing array {error}") from error
    expected = (spec.n_trajectories, spec.n_steps, N_CHANNELS)
    if len(dataset.parameters) != spec.n_trajectories or (
        spec.storage == "memory" and (dataset.inputs is None or dataset.inputs.shape != expected)
    ):
        raise CorruptFileError("its arrays do not have the configured sizes")
    log.info("loaded dataset from cache %s", path)
    return dataset


def write_splits(dataset: Dataset, directory: str | Path) -> list[Path]:
    """Write DIR/{train,val,test}.npz: float64 `inputs` and `targets` (N, T, 18), `t` (T,), channel names
    and `trajectory_index` (N,). Written chunk by chunk, so an export may exceed memory."""
    written = []
    t = dataset.spec.t
    for name in SPLITS:
        indices = dataset.splits[name]
        shape = (len(indices), len(t), N_CHANNELS)
        # zip members are written one after the other, so each array makes its own pass
        inputs = (chunk for chunk, _ in dataset.chunks(indices))
        targets = (chunk for _, chunk in dataset.chunks(indices))
        path = Path(directory) / f"{name}.npz"
        write_npz(
            path,
            {
                "inputs": Chunked(shape, np.dtype(np.float64), inputs),
                "targets": Chunked(shape, np.dtype(np.float64), targets),
                "t": t,
                "input_names": np.array(INPUT_NAMES),
                "target_names": np.array(TARGET_NAMES),
                "trajectory_index": indices,
            },
        )
        written.append(path)
    return written


def load_export(path: str | Path) -> tuple[np.ndarray, np.ndarray, float]:
    """Inputs, targets (N, T, 18) and Δt from an export file of ``stewart-data``; checks its channels."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no dataset file {path}")
    archive, _ = read_npz(path)
    missing = {"inputs", "targets", "t", "input_names", "target_names"} - set(archive)
    if missing:
        raise ValueError(f"{path} lacks {sorted(missing)}: not an export of stewart-data")
    if tuple(archive["input_names"]) != INPUT_NAMES or tuple(archive["target_names"]) != TARGET_NAMES:
        raise ValueError(
            f"{path} has channels {tuple(archive['input_names'])} -> {tuple(archive['target_names'])}, "
            f"expected {INPUT_NAMES} -> {TARGET_NAMES}"
        )
    inputs, targets, t = archive["inputs"], archive["targets"], archive["t"]
    if inputs.ndim != 3 or inputs.shape != targets.shape or inputs.shape[1] != len(t) or len(t) < 2:
        raise ValueError(f"{path}: inputs {inputs.shape}, targets {targets.shape} and t {t.shape} do not fit")
    return inputs, targets, float(t[1] - t[0])
