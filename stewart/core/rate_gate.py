"""The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"): a bank of
least-squares FIRs over NR's last poses, a fixed memory of each member's behaviour, and a gate that weighs the
members from that memory.

- **The bank.** Member k is a per-DOF FIR over the last L_k poses (offsets from the newest) giving rate and
  acceleration, fitted in closed form to one training family at one window (:func:`stewart.core.window_filter.
  fit_fir`). Its one-step prediction of the next pose is constant acceleration from its own estimates.
- **The memory.** Per member and DOF, bias-corrected exponentially weighted means of the statistics of
  :data:`stewart.core._jit.rate_gate.STATISTICS` (its squared acceleration estimate and its squared one-step
  prediction residual), each at its time constants (`taus`, s), read as logarithms: slow motion's members
  differ in how much acceleration they report over seconds, which a window alone cannot see.
- **The gate** (:data:`GATE_KINDS`). Per DOF, an MLP over the standardised memory and the DOF's one-hot (and,
  with `ages`, the memory's ages: how much of each time constant the poses so far fill, which a young memory's
  values alone do not say) gives softmax weights over the full members, one set for rates and one for
  accelerations. The ``recurrent`` gate puts a GRU in the MLP's place, over a memory as short as the gate's own
  step (memory kind ``step``) or the MLP's own (``fixed``): what it remembers beyond that, it learned. A member
  whose window is not yet full has weight 0; before the shortest is full a causal Savitzky-Golay fit over every
  pose so far stands in.
- **The correction** (optional). Per DOF, an MLP over the last C poses (offsets from the newest) and the gated
  rate and acceleration adds to both, from the C-th pose on: what no linear member can do, such as
  point-to-point's move starts and stops, which no window of fixed length fits.

State is O(1): a ring of the longest member's window and the memories (:class:`stewart.core._jit.rate_gate.
State`), and the guard's ring and runs (:class:`stewart.core._jit.rate_guard.GuardState`), which the same
compiled step updates after each estimate. :meth:`RateGate.apply` runs that step as :meth:`RateGate.stepper`
does, over every sample.
Torch-free: the gate is trained elsewhere (:mod:`stewart.training.rate_gate`) and stored here as arrays; its
file says what it is (:meth:`RateGate.save`, its formats in :mod:`stewart.core.rate_gate_parts`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import ClassVar

import numpy as np

from stewart.core._jit import rate_gate as jit
from stewart.core._jit.numba import compiled
from stewart.core._jit.rate_gate import STATISTICS
from stewart.core._jit.rate_guard import GuardState, GuardStep
from stewart.core.errors import CorruptFileError
from stewart.core.npz import read_npz, write_npz
from stewart.core.parallel import run_rows
from stewart.core.rate_gate_parts import (
    CORRECTION,
    FIRST_FORMAT,
    FORMAT,
    GATE_KINDS,
    HEAD,
    MEMORY_KINDS,
    OWN_META,
    check_correction,
    check_growing,
    decays,
    first_format_kinds,
    is_step_memory,
    savgol_growth,
    startup_weights,
)
from stewart.core.rate_guard import Guard, fresh_guard_state, guard_constants


@dataclass(frozen=True, eq=False)
class RateGate:
    """The bank, its memory and the gate (module docstring), at sample interval `dt` s.

    lengths (K,) each member's window; taps (2, 6, sum L) its rate then acceleration weights, members one after
    another, oldest sample first; `members` their names (``family/L``). `taus` each statistic's time constants
    (s), in :data:`STATISTICS`' order (S of them in all). The gate, of `gate_kind` (:data:`GATE_KINDS`): `mean`,
    `std` (6, K·S) standardise each DOF's features; its body's arrays over K·S + 6 + A inputs (A = S with `ages`,
    the memory's ages after the DOF's one-hot, else 0); w3 (2K, H), b3 (2K,) its rate then acceleration logits.
    The correction, if the gate holds one (:data:`CORRECTION`): c_mean, c_std (6, C + 1) standardise each DOF's
    C - 1 older poses' offsets from the newest (oldest first), its gated rate and acceleration; c_w1 (G, C + 7),
    c_b1 (G,), c_w2 (G, G), c_b2 (G,) two SiLU layers over them and the DOF's one-hot; c_w3 (2, G), c_b3 (2,)
    the rate and acceleration it adds, in units of c_scale (2, 6).
    Each of `growing` (member, degree, ready) names a Savitzky-Golay member that estimates before it is full
    too, from `ready` poses on, by the fit of that degree over every pose so far (:attr:`growth`). With a
    `guard` (:mod:`stewart.core.rate_guard`), every estimate is held within its caps of a short adaptive window."""

    dt: float
    lengths: np.ndarray
    taps: np.ndarray
    taus: Mapping[str, tuple[float, ...]]
    members: tuple[str, ...]
    gate: dict[str, np.ndarray] = field(repr=False)
    gate_every: int = 1
    growing: tuple[tuple[int, int, int], ...] = ()
    gate_kind: str = "memory"
    memory_kind: str = "fixed"
    ages: bool = False
    guard: Guard | None = None
    meta: dict[str, object] = field(default_factory=dict, repr=False)

    kind: ClassVar[str] = "rate_gate"

    def __post_init__(self) -> None:
        check_kinds(self)
        check_gate(self)
        check_correction(self.gate, self.window)
        check_growing(self.growing, self.lengths)

    @property
    def window(self) -> int:
        """The longest member's window (samples): the estimate is at steady state from this many poses on."""
        return int(self.lengths.max())

    @property
    def starts(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(self.lengths)[:-1]]).astype(np.int64)

    @property
    def grow(self) -> np.ndarray:
        """Each member's growth table (its position in `growing`), -1 for a member that waits to be full (K,)."""
        index = np.full(len(self.lengths), -1, dtype=np.int64)
        index[[member for member, _, _ in self.growing]] = np.arange(len(self.growing))
        return index

    @cached_property
    def growth(self) -> np.ndarray:
        """The growing members' tables (G, L, 2, 6, L), L their longest window: row c - 1 the weights over the
        first c poses (:func:`savgol_growth`); (0, 1, 2, 6, 1) with none."""
        width = max((int(self.lengths[m]) for m, _, _ in self.growing), default=1)
        tables = [savgol_growth(width, order, self.dt, ready) for _, order, ready in self.growing]
        return np.stack(tables) if tables else np.zeros((0, 1, 2, 6, 1))

    @property
    def ready(self) -> np.ndarray:
        """The pose count from which each member estimates (K,): its window, or a growing one's `ready`."""
        ready = self.lengths.copy()
        for member, _, start in self.growing:
            ready[member] = start
        return ready

    @property
    def tap_sums(self) -> np.ndarray:
        """Each member's taps summed (K, 2, 6)."""
        return np.stack(
            [self.taps[..., a : a + n].sum(axis=-1) for a, n in zip(self.starts, self.lengths, strict=True)]
        )

    @property
    def all_taus(self) -> np.ndarray:
        """Every time constant (S,) s, statistic by statistic."""
        return np.concatenate([np.asarray(self.taus.get(s.name, ()), dtype=np.float64) for s in STATISTICS])

    @property
    def n_stats(self) -> int:
        """S: the memory's time constants, every statistic's."""
        return len(self.all_taus)

    @property
    def n_ages(self) -> int:
        """A: the ages the gate reads beside the memory (S with `ages`, else 0)."""
        return self.n_stats if self.ages else 0

    @property
    def units(self) -> int:
        """H: the gate's units (a recurrent gate's hidden state a DOF)."""
        return GATE_KINDS[self.gate_kind].units(self.gate)

    @property
    def correction_window(self) -> int:
        """The poses the correction reads (C), 0 without one."""
        return self.gate["c_mean"].shape[1] - 1 if "c_w1" in self.gate else 0

    @cached_property
    def step_taps(self) -> np.ndarray:
        """The taps as the compiled step reads them: float32 where that holds them exactly (a trained bank's are
        stored so), which halves what a step streams from memory and changes no product; else float64."""
        narrow = self.taps.astype(np.float32)
        return narrow if np.array_equal(narrow, self.taps) else self.taps

    @cached_property
    def step_bank(self) -> jit.Bank:
        """The bank as the compiled step reads it."""
        startup = startup_weights(int(self.ready.min()), self.dt)
        return jit.Bank(
            float(self.dt),
            self.lengths,
            self.ready,
            self.grow,
            self.growth,
            self.starts,
            self.step_taps,
            self.tap_sums,
            startup,
        )

    @cached_property
    def step_memory(self) -> jit.Memory:
        """The memory's time constants as the compiled step reads them, statistic by statistic."""
        counts = [len(self.taus.get(s.name, ())) for s in STATISTICS]
        signal = np.repeat(np.arange(len(STATISTICS)), counts).astype(np.int64)
        floor = np.array([s.floor for s in STATISTICS])[signal]
        lag = np.array([s.lag for s in STATISTICS], dtype=np.int64)[signal]
        return jit.Memory(decays(self.all_taus, self.dt), signal, floor, lag)

    @cached_property
    def step_gate(self) -> jit.Gate:
        """The gate as the compiled step reads it: the other kind's body empty."""
        g = self._arrays(("mean", "std", "w1", "b1", "w2", "b2", "wi", "wh", "bi", "bh", "w3", "b3"))
        mlp, gru = jit.Layers(g["w1"], g["b1"], g["w2"], g["b2"]), jit.GRUCell(g["wi"], g["wh"], g["bi"], g["bh"])
        recurrent = GATE_KINDS[self.gate_kind].recurrent
        return jit.Gate(
            g["mean"], g["std"], mlp, gru, g["w3"], g["b3"], int(self.gate_every), recurrent, bool(self.ages)
        )

    @cached_property
    def step_correction(self) -> jit.Correction:
        """The correction as the compiled step reads it: arrays empty and window 0 without one."""
        c = self._arrays(CORRECTION)
        mlp = jit.Layers(c["c_w1"], c["c_b1"], c["c_w2"], c["c_b2"])
        return jit.Correction(c["c_mean"], c["c_std"], mlp, c["c_w3"], c["c_b3"], c["c_scale"], self.correction_window)

    def _arrays(self, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """The gate's arrays `names`, an empty one of the right rank for each it lacks (another kind's, or a
        correction it has none of): biases 1-D, the rest 2-D."""
        return {n: self.gate.get(n, np.zeros((0,) * (1 if n.removeprefix("c_")[0] == "b" else 2))) for n in names}

    @cached_property
    def compiled_run(self) -> Callable[..., None]:
        """The compiled step's overload for this estimator's arrays (:func:`stewart.core._jit.numba.compiled`),
        found once for all its steppers."""
        state = jit.fresh_state(self.window, len(self.lengths), self.n_stats, self.hidden_units)
        states = state, fresh_guard_state(self.guard)
        out = np.empty((1, 2, 6)), np.empty(1, dtype=np.bool_)
        return compiled(jit.run, np.empty((1, 6)), *self.step_constants, *states, *out)

    @property
    def step_constants(self) -> tuple[jit.Bank, jit.Memory, jit.Gate, jit.Correction, GuardStep]:
        """What the compiled step reads and never writes."""
        return self.step_bank, self.step_memory, self.step_gate, self.step_correction, self.step_guard

    @cached_property
    def step_guard(self) -> GuardStep:
        """The guard as the compiled step reads it (one that never acts, without a guard)."""
        return guard_constants(self.guard)

    @property
    def hidden_units(self) -> int:
        """The state a DOF that the gate carries from step to step: a recurrent gate's units, else 0."""
        return self.units if GATE_KINDS[self.gate_kind].recurrent else 0

    def bank_features(self, poses: np.ndarray, every: int = 1, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The members' estimates (N, S', K, 2, 6) and raw memory features (N, S', 6, K, S) of pose sequences
        (N, T, 6) at every `every`-th pose from step `first` on: what the gate reads, for training it."""
        return self._bank(poses, every, first, memory=True)

    def bank_estimates(self, poses: np.ndarray, every: int = 1, first: int = 0) -> np.ndarray:
        """The members' estimates (N, S', K, 2, 6) alone, as :meth:`bank_features` gives them, without holding the
        memory features (6 · S times their size) that scoring the members does not read."""
        return self._bank(poses, every, first, memory=False)[0]

    def _bank(self, poses: np.ndarray, every: int, first: int, memory: bool) -> tuple[np.ndarray, np.ndarray]:
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        slots = sum(1 for t in range(first, poses.shape[1]) if (t + 1) % every == 0)
        k = len(self.lengths)
        estimates = np.empty((len(poses), slots, k, 2, 6))
        features = np.empty((len(poses), slots if memory else 0, 6, k, self.n_stats))
        run_rows(
            jit.bank_features, (poses, estimates, features), self.step_bank, self.step_memory, every, first, min_rows=8
        )
        return estimates, features

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (…, T, 6) of pose sequences (…, T, 6), causally, each from a fresh state."""
        rate, accel, _ = self.flagged(poses)
        return rate, accel

    def flagged(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`apply`, and the rows (…, T) where the guard held the estimate (none without a guard)."""
        flat = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, *poses.shape[-2:])
        out, held = np.empty((*flat.shape[:2], 2, 6)), np.zeros(flat.shape[:2], dtype=bool)
        run_rows(self._run_fresh, (flat, out, held), min_rows=1)  # a sequence is thousands of steps: a thread's worth
        out = out.reshape(*poses.shape[:-1], 2, 6)
        return out[..., 0, :], out[..., 1, :], held.reshape(poses.shape[:-1])

    def _run_fresh(self, sequences: np.ndarray, out: np.ndarray, held: np.ndarray) -> None:
        """Each of pose sequences (N, T, 6) through a stepper of its own into `out` (N, T, 2, 6), the guard's
        rows into `held` (N, T); the compiled step releases the GIL, so :func:`run_rows` can give threads a share
        of the rows each."""
        for sequence, into, rows in zip(sequences, out, held, strict=True):
            rows[:] = self.stepper().run(sequence, into)

    def stepper(self) -> RateGateStepper:
        """A stepper from a fresh state: one pose at a time."""
        return RateGateStepper(self)

    def save(self, path: Path, **meta: object) -> Path:
        """Write the estimator, and `meta` beside its own, to `path` (.npz), atomically."""
        own = {
            "format": FORMAT,
            "kind": self.kind,
            "dt": self.dt,
            "window": self.window,
            "taus": [[name, list(taus)] for name, taus in self.taus.items()],  # pairs: the meta's keys are sorted
            "members": list(self.members),
            "gate_every": self.gate_every,
            "growing": [list(entry) for entry in self.growing],
            "gate_kind": self.gate_kind,
            "memory_kind": self.memory_kind,
            "ages": self.ages,
            "guard": None if self.guard is None else self.guard.to_meta(),
        }
        # float32 on disk: a tap's rounding moves an estimate by about 1e-7 of its value, and the file is a quarter
        arrays = {"lengths": self.lengths, "taps": self.taps.astype(np.float32)}
        kept = HEAD + GATE_KINDS[self.gate_kind].body + (CORRECTION if self.correction_window else ())
        arrays |= {f"gate/{k}": self.gate[k].astype(np.float32) for k in kept}
        write_npz(path, arrays, {**self.meta, **meta, **own})
        return path

    @classmethod
    def read(cls, path: Path) -> RateGate:
        """What :meth:`save` wrote, or a file of the first format (whose kinds it infers from the arrays);
        CorruptFileError naming `path` if it holds something else, is damaged or its kinds disagree with its
        arrays."""
        arrays, meta = read_npz(path)
        if meta.get("format") not in (FORMAT, *FIRST_FORMAT):
            raise CorruptFileError(f"{path} is not a saved rate estimator ({FORMAT})")
        try:
            gate = {k.removeprefix("gate/"): v.astype(np.float64) for k, v in arrays.items() if k.startswith("gate/")}
            kinds = first_format_kinds(meta, gate) if meta["format"] in FIRST_FORMAT else meta
            return cls(
                dt=float(meta["dt"]),
                lengths=arrays["lengths"].astype(np.int64),
                taps=arrays["taps"].astype(np.float64),
                taus={name: tuple(taus) for name, taus in dict(kinds["taus"]).items()},
                members=tuple(meta["members"]),
                gate=gate,
                gate_every=int(meta["gate_every"]),
                growing=tuple(tuple(int(v) for v in entry) for entry in meta["growing"]),
                gate_kind=kinds["gate_kind"],
                memory_kind=kinds["memory_kind"],
                ages=bool(kinds["ages"]),
                guard=None if meta.get("guard") is None else Guard.from_meta(float(meta["dt"]), meta["guard"]),
                meta={k: v for k, v in meta.items() if k not in OWN_META},
            )
        except (KeyError, ValueError) as error:
            raise CorruptFileError(f"{path}: {type(error).__name__}: {error}") from error


def check_kinds(estimator: RateGate) -> None:
    """ValueError naming the kind that is unknown, or the time constants that do not fit the memory's kind."""
    if estimator.gate_kind not in GATE_KINDS:
        raise ValueError(f"rate estimator: gate kind {estimator.gate_kind!r}, expected one of {', '.join(GATE_KINDS)}")
    if estimator.memory_kind not in MEMORY_KINDS:
        raise ValueError(f"rate estimator: memory kind {estimator.memory_kind!r}, expected one of {MEMORY_KINDS}")
    names = [s.name for s in STATISTICS]
    if [name for name in names if name in estimator.taus] != list(estimator.taus) or not estimator.n_stats:
        raise ValueError(
            f"rate estimator: time constants for {list(estimator.taus)}, expected some for one or more of {names},"
            " in that order"
        )
    if (estimator.memory_kind == "step") != is_step_memory(estimator.taus, estimator.dt, estimator.gate_every):
        raise ValueError(
            f"rate estimator: a {estimator.memory_kind} memory with time constants {dict(estimator.taus)}: a step"
            f" memory's are one gate step each ({estimator.gate_every * estimator.dt:g} s), a fixed one's are not"
        )


def check_gate(estimator: RateGate) -> None:
    """ValueError naming the array that is missing or whose shape does not fit the bank, the gate's kind and
    whether it reads the ages."""
    k, stats, kind = len(estimator.lengths), estimator.n_stats, GATE_KINDS[estimator.gate_kind]
    others = [
        name for other in GATE_KINDS.values() if other is not kind for name in other.body if name in estimator.gate
    ]
    if others:
        raise ValueError(f"rate estimator: a {kind.name} gate holds another kind's {', '.join(others)}")
    missing = [name for name in HEAD + kind.body if name not in estimator.gate]
    if missing:
        raise ValueError(f"rate estimator: the {kind.name} gate has no {', '.join(missing)}")
    inputs = k * stats + 6 + estimator.n_ages
    width = estimator.gate[kind.body[0]].shape[1]
    if width != inputs:
        raise ValueError(
            f"rate estimator: the gate's first layer reads {width} inputs: {k * stats} memory features and 6 for"
            f" the DOF, then {stats} ages or none ({'ages' if estimator.ages else 'none'}, by its file)"
        )
    units = estimator.units
    expected = {"taps": (2, 6, int(estimator.lengths.sum())), "mean": (6, k * stats), "std": (6, k * stats)}
    expected |= kind.shapes(units, inputs) | {"w3": (2 * k, units), "b3": (2 * k,)}
    arrays = {"taps": estimator.taps, **estimator.gate}
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            raise ValueError(f"rate estimator: {name} has shape {arrays[name].shape}, expected {shape}")
    if len(estimator.members) != k:
        raise ValueError(f"rate estimator: {len(estimator.members)} member names for {k} members")
    if kind.recurrent and estimator.ready.min() % estimator.gate_every:
        raise ValueError(  # the gate's first step must be a regular one, as its training sequences begin there
            f"rate estimator: a recurrent gate steps every {estimator.gate_every} poses, so its first member must be"
            f" ready at a multiple of that, not at {estimator.ready.min()}"
        )


@dataclass
class RateGateStepper:
    """The estimator's state (:class:`stewart.core._jit.rate_gate.State`): the ring of the last poses, each
    member's memories and last estimates, a recurrent gate's hidden state per DOF, and the gate's last weights;
    and its guard's (:class:`stewart.core._jit.rate_guard.GuardState`)."""

    estimator: RateGate
    state: jit.State = field(init=False)
    guard_state: GuardState = field(init=False)

    def __post_init__(self) -> None:
        e = self.estimator
        self.state = jit.fresh_state(e.window, len(e.lengths), e.n_stats, e.hidden_units)
        self.guard_state = fresh_guard_state(e.guard)
        self._out, self._held = np.empty((1, 2, 6)), np.empty(1, dtype=np.bool_)
        self._constants, self._run = e.step_constants, e.compiled_run
        self.held = False

    @property
    def count(self) -> int:
        """Poses pushed so far."""
        return int(self.state.counters[0])

    @property
    def warming_up(self) -> bool:
        """Whether the last estimate came before the longest member was full (fewer than W poses so far)."""
        return self.count < self.estimator.window

    def run(self, poses: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Push consecutive poses (T, 6); rate and acceleration (T, 2, 6) into `out` (C-contiguous float64).
        Returns the rows (T,) the guard held (none without one); :attr:`held` says it of the last."""
        if not (out.flags.c_contiguous and out.dtype == np.float64):
            raise ValueError("RateGateStepper.run: out must be a C-contiguous float64 array (T, 2, 6)")
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        held = np.empty(len(poses), dtype=np.bool_)
        self._run(poses, *self._constants, self.state, self.guard_state, out, held)
        self.held = bool(held[-1]) if len(held) else self.held
        return held

    def push(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The newest pose (6,) -> rate, acceleration (6,) at it."""
        pose = np.ascontiguousarray(pose, dtype=np.float64).reshape(1, 6)
        self._run(pose, *self._constants, self.state, self.guard_state, self._out, self._held)
        self.held = bool(self._held[0])
        return self._out[0, 0].copy(), self._out[0, 1].copy()
