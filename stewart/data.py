"""Datasets of leg sequences (input) and pose sequences (target) (docs/spec.md, "Training data").

A dataset is N trajectories of `n_steps` steps. Its inputs are the 18 channels of
leg lengths, rates and accelerations, its targets the 18 channels of pose, pose
rate and pose acceleration (:mod:`stewart.channels`). A sensor model
(:mod:`stewart.sensors`) reads the exact legs as they are served: noise drawn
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
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import lightning as L
import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler

from stewart import _data_jit as jit
from stewart import channels, sensors
from stewart._parallel import run_rows
from stewart.channels import INPUT_NAMES, INPUT_SETS, N_CHANNELS, TARGET_NAMES
from stewart.config import Spec, check_choice, check_integer, check_number
from stewart.datastore import Chunked, CorruptFileError, read_npz, write_npz
from stewart.kinematics import PlatformSpec, leg_rates
from stewart.sensors import SensorSpec
from stewart.trajectories import GENERATOR_VERSION, Parameters, SinesFamily, TrajectorySpec, draw, time_grid

log = logging.getLogger(__name__)

SPLITS = ("train", "val", "test")
STORAGES = ("memory", "stream")
# Bump when the layout of samples or of the cache file changes (with GENERATOR_VERSION, part of the cache key).
FORMAT_VERSION = 2
# spawn_key namespace of the split permutation (trajectories use 0, the mixture's choice 2, a suite's sensors 3).
_SPLIT_STREAM = 1
# spawn_key namespace of the sensor noise of a run's trajectories: (_NOISE_STREAM, trajectory, 0) fixed,
# (_NOISE_STREAM, trajectory, 1 + epoch) in training.
_NOISE_STREAM = 4
# Cache members of the trajectory parameters: param.<name>.
_PARAMETER = "param."


@dataclass
class DataSpec(Spec):
    """How much data, how it is sampled, split and served (`data` config group, conf/data/).

    dt in s; `split` the train/val/test fractions by trajectory; `window` None
    for whole trajectories; `burn_in` the first steps of each training window that
    warm a recurrent state up and are left out of the loss (0: none); `inputs` the
    channels a model reads (channels.INPUT_SETS);
    `cache_dir` and `export_dir` None for none.
    """

    group: ClassVar[str] = "data"

    n_trajectories: int
    n_steps: int
    dt: float
    split: tuple[float, float, float]
    batch_size: int
    window: int | None
    burn_in: int
    inputs: str
    storage: str
    chunk_trajectories: int
    num_workers: int
    cache_dir: str | None
    export_dir: str | None

    def check(self) -> None:
        for key, low in (("n_trajectories", 3), ("n_steps", 2), ("batch_size", 1), ("chunk_trajectories", 1)):
            check_integer(f"data.{key}", getattr(self, key), low)
        check_integer("data.num_workers", self.num_workers, 0)
        if self.window is not None:
            check_integer("data.window", self.window, 1)
            if self.window > self.n_steps:
                raise ValueError(f"data.window={self.window} is longer than data.n_steps={self.n_steps}")
            if self.storage != "memory":
                raise ValueError("data.window needs data.storage=memory: windows are cut from materialised samples")
        check_integer("data.burn_in", self.burn_in, 0)
        if self.burn_in and (self.window is None or self.burn_in >= self.window):
            raise ValueError(f"data.burn_in={self.burn_in} needs a data.window longer than it, got {self.window}")
        check_number("data.dt", self.dt, 0.0, strict=True)
        check_choice("data.inputs", self.inputs, tuple(INPUT_SETS))
        check_choice("data.storage", self.storage, STORAGES)
        fractions = np.asarray(self.split, dtype=float)
        if fractions.shape != (3,) or not np.isfinite(fractions).all() or (fractions < 0).any():
            raise ValueError(f"data.split must be 3 non-negative fractions (train, val, test), got {self.split!r}")
        if abs(fractions.sum() - 1.0) > 1e-9:
            raise ValueError(f"data.split must sum to 1, got {self.split} (sum {fractions.sum()})")
        sizes = split_sizes(self.n_trajectories, self.split)
        if min(sizes) < 1:
            raise ValueError(
                f"data.split {self.split} of data.n_trajectories={self.n_trajectories} leaves a split empty: {sizes}"
            )

    @property
    def t(self) -> np.ndarray:
        """Sample times (n_steps,) in s."""
        return time_grid(self.n_steps, self.dt)


def split_sizes(n: int, fractions: tuple[float, float, float]) -> tuple[int, int, int]:
    """Trajectories per split: train and val rounded, test takes the rest."""
    n_train, n_val = round(n * fractions[0]), round(n * fractions[1])
    return n_train, n_val, n - n_train - n_val


def split_indices(n: int, fractions: tuple[float, float, float], seed: int) -> dict[str, np.ndarray]:
    """Disjoint, sorted trajectory indices per split, from a seeded permutation of range(n)."""
    order = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_SPLIT_STREAM,))).permutation(n)
    n_train, n_val, _ = split_sizes(n, fractions)
    parts = np.split(order, [n_train, n_train + n_val])
    return {name: np.sort(part) for name, part in zip(SPLITS, parts, strict=True)}


def samples(
    platform: PlatformSpec, process: TrajectorySpec, params: Parameters, n_steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Inputs [L, L', L''] and targets [q, q', q''] of each trajectory at steps k dt, float64 (n, n_steps, 18) each.

    ``kinematics.leg_rates`` on ``trajectories.motion``; sums of sines in one compiled pass.
    """
    n = len(params)
    inputs, targets = np.empty((n, n_steps, N_CHANNELS)), np.empty((n, n_steps, N_CHANNELS))
    for rows, family, part in process.parts(params):
        if isinstance(family, SinesFamily):
            whole = isinstance(rows, slice)  # one family: the kernel writes the outputs in place
            mine = (inputs, targets) if whole else tuple(np.empty((len(part), n_steps, N_CHANNELS)) for _ in range(2))
            run_rows(
                jit.sample_kernel,
                (part["amplitude"], part["omega"], part["phase"], *mine),
                platform.home_pose,
                float(dt),
                platform.base_joints,
                platform.platform_joints,
                min_rows=8,
            )
            if not whole:
                inputs[rows], targets[rows] = mine
        else:
            pose = family.motion(platform.home_pose, part, time_grid(n_steps, dt))
            inputs[rows] = channels.join(*leg_rates(platform, *pose))
            targets[rows] = channels.join(*pose)
    return inputs, targets


@dataclass(frozen=True, eq=False)
class Normaliser:
    """Per-channel min-max map of [minimum, maximum] onto [-1, 1] (eq. 3-7, MATLAB mapminmax).

    A channel that is constant in the fitting data maps to 0 and back to its value.
    """

    minimum: np.ndarray  # (C,)
    maximum: np.ndarray  # (C,)

    @property
    def _span(self) -> np.ndarray:
        return self.maximum - self.minimum

    @property
    def _gain(self) -> np.ndarray:
        """2 / span, and 0 for a constant channel."""
        span = self._span
        return np.divide(2.0, span, out=np.zeros_like(span), where=span > 0)

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Physical (..., C) -> normalised (..., C)."""
        return (x - self.minimum) * self._gain - (self._span > 0)

    def inverse(self, y: np.ndarray) -> np.ndarray:
        """Normalised (..., C) -> physical (..., C)."""
        span = self._span
        return (y + (span > 0)) * (span / 2.0) + self.minimum

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(scale, shift) with transform(x) = x * scale + shift, for compiled code."""
        scale = self._gain
        return scale, -self.minimum * scale - (self._span > 0)

    def inverse_affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(scale, shift) with inverse(y) = y * scale + shift."""
        span = self._span
        return span / 2.0, (span > 0) * (span / 2.0) + self.minimum

    def to_dict(self) -> dict[str, list[float]]:
        """Plain lists, for checkpoints and JSON."""
        return {"minimum": self.minimum.tolist(), "maximum": self.maximum.tolist()}

    @classmethod
    def from_dict(cls, state: Mapping[str, Any]) -> Normaliser:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(state["minimum"], dtype=np.float64), np.asarray(state["maximum"], dtype=np.float64))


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
        streams = [np.random.SeedSequence(self.seed, spawn_key=(_NOISE_STREAM, int(i), draw)) for i in indices]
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


def export(dataset: Dataset, directory: str | Path) -> list[Path]:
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


Batch = tuple[int | None, list[int]]  # (training epoch, or None for fixed noise; positions within the split)


class EpochBatches(BatchSampler):
    """Batches of positions, each tagged with the epoch whose sensor noise it reads: the training epoch
    Lightning passes to ``set_epoch`` with `augment` (noise fresh every epoch), None without (fixed)."""

    def __init__(self, sampler: torch.utils.data.Sampler[int], batch_size: int, augment: bool) -> None:
        super().__init__(sampler, batch_size, drop_last=False)
        self.augment = augment
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __iter__(self) -> Iterator[Batch]:  # type: ignore[override]
        epoch = self.epoch if self.augment else None
        for batch in super().__iter__():
            yield epoch, batch


class SplitBatches(torch.utils.data.Dataset):
    """One split served as normalised float32 batches: item (epoch, [positions]) -> (inputs, targets),
    (B, T, C) and (B, T, 18), the inputs as `sensor` reads them and only the channels a model reads.

    Indexed by a list of positions within the split (an :class:`EpochBatches` drives it), so a
    streamed dataset generates a whole batch in one call.
    """

    def __init__(self, dataset: Dataset, split: str, sensor: SensorSpec) -> None:
        self.dataset, self.sensor = dataset, sensor
        self.indices = dataset.splits[split]
        self.served = INPUT_SETS[dataset.spec.inputs]
        self.input_normaliser = dataset.input_normaliser
        self.target_normaliser = dataset.target_normaliser

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        epoch, positions = batch
        inputs, targets = self.dataset.read(self.indices[np.asarray(positions)], self.sensor, epoch)
        return (
            torch.from_numpy(self.input_normaliser.transform(inputs[..., self.served]).astype(np.float32)),
            torch.from_numpy(self.target_normaliser.transform(targets).astype(np.float32)),
        )


class SplitWindows(torch.utils.data.Dataset):
    """The training split cut into windows of `window` steps: item (epoch, [positions]) -> inputs
    (B, window, C) and targets (B, window - burn_in, 18) of the window's last steps, read through `sensor`
    as whole trajectories (a causal rate estimate needs the history before a window), the noise of the
    batch's epoch. A network is scored on the targets' steps only: the first `burn_in` steps warm it up.

    Windows start every window - burn_in steps, so their scored steps tile the trajectory: position w is
    window w mod P of trajectory w // P, P = (T - burn_in) // (window - burn_in), and one epoch of a random
    order scores every step once but the first burn_in and a last partial window.
    The split is normalised to float32 once an epoch (once, for an exact sensor).
    """

    def __init__(self, dataset: Dataset, split: str, window: int, sensor: SensorSpec) -> None:
        self.dataset, self.sensor, self.window = dataset, sensor, window
        self.burn_in = dataset.spec.burn_in
        self.stride = window - self.burn_in
        self.indices = dataset.splits[split]
        self.served = INPUT_SETS[dataset.spec.inputs]
        self.per_trajectory = (dataset.spec.n_steps - self.burn_in) // self.stride
        _, targets = dataset.fetch(self.indices)
        self.targets = torch.from_numpy(dataset.target_normaliser.transform(targets).astype(np.float32))
        self.inputs: torch.Tensor | None = None
        self.read_epoch: int | None = None

    def _read(self, epoch: int | None) -> torch.Tensor:
        inputs, _ = self.dataset.read(self.indices, self.sensor, epoch)
        self.read_epoch = epoch
        normalised = self.dataset.input_normaliser.transform(inputs[..., self.served])
        return torch.from_numpy(normalised.astype(np.float32))

    def __len__(self) -> int:
        return len(self.indices) * self.per_trajectory

    def __getitem__(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        epoch, positions = batch
        if self.inputs is None or (epoch != self.read_epoch and not self.sensor.exact):
            self.inputs = self._read(epoch)
        position = torch.as_tensor(positions)
        trajectory, slot = position // self.per_trajectory, position % self.per_trajectory
        steps = (slot * self.stride)[:, None] + torch.arange(self.window)
        rows = trajectory[:, None]
        return self.inputs[rows, steps], self.targets[rows, steps[:, self.burn_in :]]


class TrajectoryDataModule(L.LightningDataModule):
    """Train/val/test loaders of normalised float32 batches, inputs (B, T, C) as `sensor` reads them.

    Training batches shuffle trajectories (or, with ``data.window``, windows)
    every epoch from a generator seeded with `seed`, with sensor noise drawn afresh
    each epoch; time order inside a trajectory or a window is never touched.
    Validation and test batches are always whole trajectories, in order, with
    fixed noise; with windows, each holds about as many steps as a training batch.
    """

    def __init__(
        self, platform: PlatformSpec, process: TrajectorySpec, spec: DataSpec, sensor: SensorSpec, seed: int
    ) -> None:
        super().__init__()
        self.platform, self.process, self.spec, self.sensor, self.seed = platform, process, spec, sensor, seed

    @cached_property
    def dataset(self) -> Dataset:
        """The dataset, built (or loaded from the cache) on first use."""
        return build_dataset(self.platform, self.process, self.spec, self.seed)

    def setup(self, stage: str | None = None) -> None:
        self.dataset  # noqa: B018 - build it here, before Lightning asks for loaders

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        window = self.spec.window
        batches = (
            SplitWindows(self.dataset, split, window, self.sensor)
            if shuffle and window
            else SplitBatches(self.dataset, split, self.sensor)
        )
        order = (
            RandomSampler(batches, generator=torch.Generator().manual_seed(self.seed))
            if shuffle
            else SequentialSampler(batches)
        )
        size = self.spec.batch_size
        if window and not shuffle:
            size = max(1, size * window // self.spec.n_steps)
        return DataLoader(
            batches,
            sampler=EpochBatches(order, size, augment=shuffle),
            batch_size=None,
            num_workers=self.spec.num_workers,
            persistent_workers=self.spec.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)
