"""Training the rate estimator after NR whose gate remembers (``stewart-train experiment=rate_gate``) into an
MLflow run (docs/evaluation.md, "Where learning pays").

1. **The bank**, in closed form: least-squares FIRs over NR's poses of the training split (first noise draw),
   one per member family of the mixture and window in ``model.bank_windows``
   (:func:`stewart.core.window_filter.fit_fir`), and the growing Savitzky-Golay members of GROWING_SG, which
   estimate from their first poses on: the bar itself is in the bank, and the first seconds have a long fit
   before the long FIRs are full.
2. **The gate**, with Lightning: at every GATE_EVERY-th step from the rates' warm-up on, the members' estimates
   and memories (:meth:`stewart.core.rate_gate.RateGate.bank_features`) and the exact rates; the noise fresh
   every epoch, each error divided by NR + SG's RMSE of its channel on the trajectory's own family (SG tuned on
   SCALE_TRAJECTORIES of that family's training trajectories), so every family weighs as its ratio to SG does.
   For the first RANK_FRACTION of its steps the gate also learns to weigh each trajectory's members as they rank
   (:class:`stewart.model.filter_module.GateLearner`): on the mean square alone it settles on the first members
   that serve.
   ``model=rate_gate`` is the MLP over the fixed memory (each statistic's time constants of
   :data:`stewart.core._jit.rate_gate.STATISTICS`), with ``model.ages`` over its ages too (how full each time
   constant is, :attr:`stewart.core.rate_gate.RateGate.ages`); ``model=rate_gate_gru`` the recurrent gate over
   a memory one gate step long (or, with ``model.memory=fixed``, over the MLP's), trained on whole sequences of
   gate steps from the first, its loss from the warm-up on (``experiment=rate_gate_gru``). The model's spec
   names its gate's kind, and :data:`stewart.model.rate_gate.TORCH_GATES` the module that trains it.
3. **The correction**, if ``model.correction_window``: trained on its own over the bare estimator's stream
   (:mod:`stewart.training.correction`).
4. **The scores**: the generalization suite through the run's encoder, against SG tuned per family
   (:mod:`stewart.solvers.rate_scores`).
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import lightning as L
import mlflow
import numpy as np
import pandas as pd
import torch
from lightning.pytorch.callbacks import Callback
from omegaconf import DictConfig, OmegaConf
from torch.utils.data import BatchSampler, DataLoader, RandomSampler

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.rate_gate import RateGate
from stewart.core.rate_gate_parts import GATE_KINDS, decays, memory_taus, savgol_taps
from stewart.core.trajectories import MixtureSpec, SwitchingSpec
from stewart.core.window_filter import fit_fir
from stewart.data.dataset import Dataset, build_dataset
from stewart.model.filter_module import GateLearner
from stewart.model.rate_gate import TORCH_GATES, GateModule
from stewart.solvers.learned_filter import FILTER_ARTIFACT, LearnedFilterFK
from stewart.solvers.newton import FILTER_ORDERS, FILTER_WINDOWS, FilteredNewtonFK
from stewart.solvers.rate_scores import calibrated, run_resolution, score_suite
from stewart.tracking.runs import tracked_run
from stewart.tracking.store import run_tags, ui_link
from stewart.training.correction import LogLoss, blank_correction, train_correction
from stewart.training.filter_data import RATES, batch_loader, nr_poses
from stewart.training.fitting import StopOnInterrupt, Trained, fit
from stewart.training.interrupts import Interrupt, deferred_interrupts
from stewart.training.record import run_params

GROWING_SG = ((51, 2, 5), (51, 3, 6))  # Savitzky-Golay members: window, degree, and the pose count they start at
GATE_EVERY = 5  # steps: the gate runs at 10 Hz at 0.02 s, its weights held between; its memory spans seconds
FIT_STRIDE = 5  # every 5th window enters a member's least-squares fit
FIT_TRAJECTORIES = 300  # trajectories of each family a member is fitted on, at most
CHUNK_TRAJECTORIES = 256  # sequences whose gate steps are packed at once
SCALE_TRAJECTORIES = 50  # and SG is tuned on, to scale the family's errors
MOMENT_EVERY = 4  # every 4th training trajectory enters the gate's standardisation (feature_moments)
RANK_FRACTION = 0.5  # of the gate's optimiser steps that also learn the members' ranks (GateLearner)
RANK_TEMPERATURE = 0.1  # a member of twice the best's mean square weighs 2^-10 of it in the ranks' target


def families(spec: RunSpec, dataset: Dataset, split: str) -> tuple[list[str], np.ndarray]:
    """The training process's member families, and each `split` trajectory's family (position in that list)."""
    if not isinstance(spec.trajectory, MixtureSpec):
        raise ValueError(f"model=rate_gate trains on a mixture of families, got trajectory={spec.trajectory.name}")
    member = dataset.parameters.arrays["member"][dataset.splits[split]].astype(int)
    return list(spec.trajectory.members), member


def fit_bank(spec: RunSpec, poses: np.ndarray, truth: np.ndarray, member: np.ndarray, names: Sequence[str]):
    """The bank's fields of :class:`RateGate` (lengths, taps, members, growing): ``model.bank_windows`` on each
    family but the switching ones (whose trajectories the gate still trains on), from NR's poses (N, T, 6) and
    the exact targets (N, T, 18), then GROWING_SG."""
    rates, accels, dt = truth[..., channels.RATE], truth[..., channels.ACCELERATION], spec.data.dt
    lengths, taps, labels = [], [], []
    composite = {k for k, m in enumerate(spec.trajectory.members.values()) if isinstance(m, SwitchingSpec)}
    for k, name in enumerate(names):
        if k in composite:  # its motion is the other members': its own FIRs would add what theirs hold
            continue
        rows = np.flatnonzero(member == k)[:FIT_TRAJECTORIES]
        for n in spec.model.bank_windows:
            fir = fit_fir(poses[rows], rates[rows], accels[rows], n, dt, ladder=False, stride=FIT_STRIDE)
            lengths.append(n)
            taps.append(np.stack([fir.rate_weights, fir.accel_weights]))
            labels.append(f"{name}/{n}")
    growing = []
    for n, order, ready in GROWING_SG:
        growing.append((len(lengths), order, ready))
        lengths.append(n)
        taps.append(savgol_taps(n, order, dt))
        labels.append(f"savgol{order}/{n}")
    stored = np.concatenate(taps, axis=-1).astype(np.float32).astype(np.float64)  # what the file keeps: scored as such
    bank = {"lengths": np.array(lengths, dtype=np.int64), "taps": stored, "members": tuple(labels)}
    return bank | {"growing": tuple(growing)}


def savgol_scale(spec: RunSpec, poses: np.ndarray, truth: np.ndarray, member: np.ndarray, n_families: int):
    """(n_families, 12): NR + SG's RMSE of each rate and acceleration channel on each family's first
    SCALE_TRAJECTORIES, SG tuned on them (order and window with the lowest acceleration error after the
    warm-up): what the gate's errors divide by."""
    skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
    out = np.empty((n_families, 12))
    for k in range(n_families):
        rows = np.flatnonzero(member == k)[:SCALE_TRAJECTORIES]
        if not len(rows):
            raise ValueError(f"the training split has no trajectory of family {k}: raise data.n_trajectories")
        tuned = FilteredNewtonFK.tuned_on_poses(
            spec.platform, spec.data.dt, poses[rows], truth[rows], FILTER_WINDOWS, FILTER_ORDERS, skip
        )
        estimate = np.concatenate(tuned.rates_of(poses[rows]), axis=-1)[:, skip:]
        out[k] = np.sqrt(np.mean((estimate - truth[rows][:, skip:, RATES]) ** 2, axis=(0, 1))) + 1e-12
    return out


def gate_times(first: int, stop: int) -> np.ndarray:
    """The steps from `first` to `stop` (exclusive) that the gate runs at: every GATE_EVERY-th pose."""
    return np.array([t for t in range(first, stop) if (t + 1) % GATE_EVERY == 0], dtype=np.int64)


def gate_steps(
    bank: RateGate, poses: np.ndarray, truth: np.ndarray, scale: np.ndarray, first: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Packed gate steps (N·S, D) float32 of pose sequences (N, T, 6) (:class:`MemoryGate`'s input), in sequence
    order, with their exact rates and accelerations (N·S, 12); and each sequence's member ranks (N, K, 2, 6)
    float32, the log mean square of each member's error over the sequence's `scale` (N, 12) at the gate steps
    where it is full (inf where it never is: :func:`stewart.model.rate_gate.ranking_loss`). A chunk of sequences
    at a time, in float64."""
    steps = gate_times(first, poses.shape[1])
    full = steps[:, None] + 1 >= bank.ready  # (S, K)
    exact = truth[:, steps][..., RATES]
    k = len(bank.lengths)
    width = 6 * k * bank.n_stats  # then the estimates (K·12), the flags (K) and the ages (A)
    packed = np.empty((len(poses), len(steps), width + 13 * k + bank.n_ages), dtype=np.float32)  # filled in place
    packed[..., width + 12 * k : width + 13 * k] = full
    if bank.ages:
        packed[..., width + 13 * k :] = 1.0 - decays(bank.all_taus, bank.dt) ** (steps[:, None] + 1.0)
    ranks = np.empty((len(poses), k, 2, 6), dtype=np.float32)
    for rows in np.array_split(np.arange(len(poses)), max(1, len(poses) // CHUNK_TRAJECTORIES)):
        estimates, features = bank.bank_features(poses[rows], GATE_EVERY, first)
        packed[rows, :, :width] = features.reshape(len(rows), len(steps), -1)
        packed[rows, :, width : width + 12 * k] = estimates.reshape(len(rows), len(steps), -1)
        error = (estimates - exact[rows].reshape(len(rows), len(steps), 1, 2, 6)) / scale[rows].reshape(-1, 1, 1, 2, 6)
        square = np.einsum("nskod,sk->nkod", error**2, full.astype(np.float64))
        with np.errstate(divide="ignore", invalid="ignore"):
            ranks[rows] = np.log(square / full.sum(axis=0)[:, None, None])
    ranks[:, ~full.any(axis=0)] = np.inf
    return packed.reshape(-1, packed.shape[-1]), exact.reshape(-1, 12), ranks


class GateSteps(torch.utils.data.Dataset):
    """Packed gate steps (M, D), or sequences of them (N, S, D), with their exact rates and accelerations and
    their family's SG scale, and the member ranks (N, K, 2, 6) of the sequence each belongs to (`sequence`
    (M,), or each its own), served a batch of items at a time."""

    def __init__(
        self,
        packed: np.ndarray,
        targets: np.ndarray,
        scale: np.ndarray,
        ranks: np.ndarray,
        sequence: np.ndarray | None = None,
    ) -> None:
        self.packed, self.targets = torch.from_numpy(packed), torch.from_numpy(targets).float()
        self.scale, self.ranks = torch.from_numpy(scale).float(), torch.from_numpy(ranks)
        self.sequence = torch.arange(len(ranks)) if sequence is None else torch.from_numpy(sequence)

    def __len__(self) -> int:
        return len(self.packed)

    def __getitem__(self, items: list[int]) -> tuple[torch.Tensor, ...]:
        items = torch.as_tensor(items)
        return self.packed[items], self.targets[items], self.scale[items], self.ranks[self.sequence[items]]

    def release(self) -> None:
        """Drop every step, keeping their shapes' trailing axes: a spent epoch's loader holds nothing."""
        for name in ("packed", "targets", "scale", "ranks", "sequence"):
            tensor = getattr(self, name)
            setattr(self, name, tensor.new_empty((0, *tensor.shape[1:])))


def packed_steps(
    bank: RateGate, poses: np.ndarray, truth: np.ndarray, scale: np.ndarray, first: int, sequences: bool
) -> GateSteps:
    """:class:`GateSteps` of pose sequences (N, T, 6) with their exact targets (N, T, 18) and SG scale (N, 12)
    (:func:`gate_steps`): each gate step an item, or with `sequences` each sequence's steps one (N, S, ·)."""
    packed, targets, ranks = gate_steps(bank, poses, truth, scale, first)
    per = len(targets) // len(poses)
    scale = np.repeat(scale, per, axis=0)
    if sequences:
        packed, targets, scale = (a.reshape(len(poses), per, a.shape[-1]) for a in (packed, targets, scale))
        return GateSteps(packed, targets, scale, ranks)
    return GateSteps(packed, targets, scale, ranks, np.repeat(np.arange(len(poses)), per))


class ChunkedGateSteps(torch.utils.data.IterableDataset):
    """An epoch's :func:`packed_steps` built `chunk` sequences at a time, the sequences in random order and each
    chunk's items shuffled, `batch_size` a batch: an epoch holds one chunk's steps at once, not the whole split's
    (``model.epoch_chunk``); batches never mix two chunks, and a chunk that holds every sequence serves the
    batches the whole epoch's loader would."""

    def __init__(
        self,
        bank: RateGate,
        poses: np.ndarray,
        truth: np.ndarray,
        scale: np.ndarray,
        first: int,
        sequences: bool,
        chunk: int,
        batch_size: int,
    ) -> None:
        super().__init__()
        self.bank, self.poses, self.truth, self.scale, self.first = bank, poses, truth, scale, first
        self.sequences, self.chunk, self.batch_size = sequences, chunk, batch_size
        self.per = 1 if sequences else len(gate_times(first, poses.shape[1]))

    def __len__(self) -> int:
        sizes = [min(self.chunk, len(self.poses) - start) for start in range(0, len(self.poses), self.chunk)]
        return sum(-(-size * self.per // self.batch_size) for size in sizes)

    def __iter__(self) -> Iterator[tuple[torch.Tensor, ...]]:
        n = len(self.poses)
        order = torch.randperm(n) if n > self.chunk else torch.arange(n)  # one chunk: the whole epoch's batches
        for rows in order.split(self.chunk) if n else ():
            rows = rows.numpy()
            steps = packed_steps(
                self.bank, self.poses[rows], self.truth[rows], self.scale[rows], self.first, self.sequences
            )
            for items in BatchSampler(RandomSampler(steps), self.batch_size, drop_last=False):
                yield steps[items]

    def release(self) -> None:
        """Drop the epoch's poses: a spent epoch's loader holds nothing."""
        self.poses, self.truth, self.scale = self.poses[:0], self.truth[:0], self.scale[:0]


class GateData(L.LightningDataModule):
    """Gate steps of the training split under fresh noise each epoch, and of validation under fixed noise, each
    with its target, its family's SG scale and its trajectory's member ranks (:class:`GateSteps`); with
    `sequences`, a trajectory's steps are one sample (N, S, ·); with ``model.epoch_chunk``, an epoch's built and
    shuffled that many trajectories at a time (:class:`ChunkedGateSteps`)."""

    def __init__(
        self, spec: RunSpec, dataset: Dataset, bank: RateGate, scale: np.ndarray, first: int, sequences: bool = False
    ) -> None:
        super().__init__()
        self.spec, self.dataset, self.bank, self.scale, self.first = spec, dataset, bank, scale, first
        self.sequences = sequences
        self._validation: DataLoader | None = None
        self._train: GateSteps | ChunkedGateSteps | None = None

    def _loader(self, split: str, epoch: int | None) -> DataLoader:
        poses, truth = nr_poses(self.spec, self.dataset, split, epoch)
        _, member = families(self.spec, self.dataset, split)
        chunk, batch = self.spec.model.epoch_chunk, self.spec.data.batch_size
        if chunk and epoch is not None:
            steps = ChunkedGateSteps(
                self.bank, poses, truth, self.scale[member], self.first, self.sequences, chunk, batch
            )
            return DataLoader(steps, batch_size=None)
        steps = packed_steps(self.bank, poses, truth, self.scale[member], self.first, self.sequences)
        return batch_loader(steps, batch, epoch is not None)

    def train_dataloader(self) -> DataLoader:
        if self._train is not None:  # the trainer holds the spent epoch's loader while this one is built: it goes
            self._train.release()  # first, so an epoch's steps (gigabytes at full scale) are held once, not twice
        loader = self._loader("train", self.trainer.current_epoch if self.trainer else 0)
        self._train = loader.dataset
        return loader

    def val_dataloader(self) -> DataLoader:
        if self._validation is None:
            self._validation = self._loader("val", None)
        return self._validation


def feature_moments(bank: RateGate, poses: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and spread (6, K·S) of each DOF's raw memory features over the ready members' gate steps: the gate's
    standardisation."""
    features = bank.bank_features(poses, GATE_EVERY, first)[1]
    flat = features.reshape(-1, 6, len(bank.lengths), bank.n_stats)
    steps = gate_times(first, poses.shape[1])
    full = np.tile(steps[:, None] + 1 >= bank.ready, (len(poses), 1))  # (N·S, K)
    mean, std = np.zeros((6, len(bank.lengths), bank.n_stats)), np.ones((6, len(bank.lengths), bank.n_stats))
    for k in range(len(bank.lengths)):
        values = flat[full[:, k], :, k]  # (rows, 6, S)
        mean[:, k], std[:, k] = values.mean(axis=0), values.std(axis=0) + 1e-6
    return mean.reshape(6, -1), std.reshape(6, -1)


def estimator_kinds(spec: RunSpec) -> dict[str, object]:
    """The fields of :class:`RateGate` that the model's spec fixes: its gate's kind and step, its memory's kind
    and time constants (each statistic's own for ``fixed``, the memory gate's and a recurrent one's with
    ``model.memory=fixed``; one gate step each for ``step``: a recurrent gate learns all the rest), and whether
    the gate reads the memory's ages."""
    memory = spec.model.statistics()
    taus = memory_taus(memory, spec.data.dt, GATE_EVERY)
    return {
        "taus": taus,
        "gate_every": GATE_EVERY,
        "gate_kind": spec.model.gate,
        "memory_kind": memory,
        "ages": spec.model.ages,
    }


def train_gate(
    spec: RunSpec, dataset: Dataset, bank: RateGate, poses: np.ndarray, scale: np.ndarray, fitting: FitContext
) -> GateModule:
    """The gate of `bank`'s kind trained with Lightning over its gate steps (:class:`GateData`), standardised
    over NR's `poses` (N, T, 6) of the training split, loaded at its best checkpoint."""
    first = spec.eval.first_step(channels.RATE.start, spec.data.dt)
    recurrent = GATE_KINDS[bank.gate_kind].recurrent
    start = int(bank.ready.min()) - 1 if recurrent else first  # a sequence starts at the gate's first step
    mean, std = feature_moments(bank, poses[::MOMENT_EVERY], first)
    torch.manual_seed(spec.seed)
    warm_up = len(gate_times(start, first))  # its steps out of the loss
    k, stats, hidden = len(bank.lengths), bank.n_stats, spec.model.hidden_size
    learner = GateLearner(
        TORCH_GATES[bank.gate_kind](k, stats, hidden, mean, std, bank.ages),
        spec.optim,
        warm_up,
        RANK_FRACTION,
        RANK_TEMPERATURE,
    )
    data = GateData(spec, dataset, bank, scale, start, sequences=recurrent)
    fitted = fit(spec, data, learner, fitting.run_id, fitting.callbacks, fitting.resume, reload_every_epoch=True)
    fitting.ctrl_c.check()
    state = torch.load(fitted.best_checkpoint, map_location="cpu", weights_only=True)["state_dict"]
    learner.load_state_dict(state)
    return learner.net


@dataclass(frozen=True)
class FitContext:
    """What every stage of a run's training shares: its MLflow run, its callbacks (Ctrl-C's among them), whether
    it continues that run, and the Ctrl-C it checks between stages."""

    run_id: str
    callbacks: list[Callback]
    resume: bool
    ctrl_c: Interrupt


def train_estimator(spec: RunSpec, dataset: Dataset, fitting: FitContext, no_correction: dict) -> tuple[RateGate, int]:
    """The bank fitted, the gate and, if the model has one, the correction trained: the estimator and its
    parameters."""
    names, member = families(spec, dataset, "train")
    poses, truth = nr_poses(spec, dataset, "train", epoch=0)
    fields = fit_bank(spec, poses, truth, member, names) | estimator_kinds(spec)
    scale = savgol_scale(spec, poses, truth, member, len(names))
    k, stats = len(fields["lengths"]), sum(len(taus) for taus in fields["taus"].values())
    blank = TORCH_GATES[spec.model.gate](
        k, stats, spec.model.hidden_size, np.zeros((6, k * stats)), np.ones((6, k * stats)), spec.model.ages
    ).arrays()
    bank = RateGate(spec.data.dt, **fields, gate=blank | no_correction)  # refuses a correction the ring cannot hold
    gate = train_gate(spec, dataset, bank, poses, scale, fitting)
    arrays, size = gate.arrays(), sum(p.numel() for p in gate.parameters())
    if spec.model.correction_window:
        bare = RateGate(spec.data.dt, **fields, gate=arrays)
        poses, truth = nr_poses(spec, dataset, "train", epoch=None)  # a draw no epoch of the gate's uses
        watch = [StopOnInterrupt(fitting.ctrl_c), LogLoss(fitting.run_id)]
        first = spec.eval.first_step(channels.RATE.start, spec.data.dt)
        correction = train_correction(spec, bare, poses, truth, scale[member], first, watch)
        fitting.ctrl_c.check()
        arrays |= correction.arrays()
        size += sum(p.numel() for p in correction.parameters())
    meta = {"resolution_um": getattr(spec.sensor, "resolution_um", None), "run_id": fitting.run_id}
    return RateGate(spec.data.dt, **fields, gate=arrays, meta=meta), fields["taps"].size + size


def log_estimator(spec: RunSpec, estimator: RateGate, metrics: dict[str, float], table: pd.DataFrame) -> None:
    """The estimator (as the filter run's artifact), its suite's scores and its metrics into the active run."""
    mlflow.log_metrics(metrics)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        LearnedFilterFK(spec.platform, estimator).save(folder / Path(FILTER_ARTIFACT).name)
        mlflow.log_artifact(str(folder / Path(FILTER_ARTIFACT).name), str(Path(FILTER_ARTIFACT).parent))
        table.to_csv(folder / "suite_scores.csv", index=False, float_format="%.6g")
        (folder / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
        mlflow.log_artifacts(str(folder))


def train_rate_gate(
    cfg: DictConfig,
    callbacks: Sequence[Callback] = (),
    tags: Mapping[str, str] | None = None,
    run_id: str | None = None,
    name: str | None = None,
    on_start: Callable[[str], None] | None = None,
) -> Trained:
    """Fit the bank, train the gate (continuing run `run_id` if given), score the estimator on the
    generalization suite through the run's encoder; log it all to one MLflow run; return it with its metrics."""
    spec = RunSpec.from_config(cfg)
    L.seed_everything(spec.seed, workers=True, verbose=False)
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    families(spec, dataset, "train")  # refuses a run that is no mixture, before it starts
    all_tags = run_tags(spec.preset) | dict(tags or {})
    no_correction = blank_correction(spec)  # refuses a correction that would not train, before the run starts
    with (
        tracked_run(spec.logger, name, None if run_id else run_params(cfg), all_tags, run_id, on_start) as run,
        deferred_interrupts() as ctrl_c,
    ):
        if not run_id:
            mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        fitting = FitContext(run.info.run_id, [*callbacks, StopOnInterrupt(ctrl_c)], bool(run_id), ctrl_c)
        estimator, size = train_estimator(spec, dataset, fitting, no_correction)
        first = spec.eval.first_step(channels.RATE.start, spec.data.dt)
        estimator = calibrated(spec.platform, estimator, run_resolution(spec), first, spec.eval.suite_trajectories)
        metrics, table = score_suite(spec, estimator)
        ctrl_c.check()
        metrics["model/parameters"] = float(size)
        log_estimator(spec, estimator, metrics, table)
        print(
            f"\nMLflow run {run.info.run_id} ({spec.logger.uri}); browse the runs at {ui_link(run.info.experiment_id)}"
        )
        print(table.to_string(index=False))
        return Trained(run.info.run_id, metrics)
