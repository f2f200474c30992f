"""The rate estimator after NR whose gate remembers (docs/evaluation.md, "Where learning pays"): a bank of
least-squares FIRs over NR's last poses, a fixed memory of each member's behaviour, and a gate that weighs the
members from that memory.

- **The bank.** Member k is a per-DOF FIR over the last L_k poses (offsets from the newest) giving rate and
  acceleration, fitted in closed form to one training family at one window (:func:`stewart.core.window_filter.
  fit_fir`). Its one-step prediction of the next pose is constant acceleration from its own estimates.
- **The memory.** Per member and DOF, bias-corrected exponentially weighted means of its squared acceleration
  estimate (time constants `tau_accel`, s) and of its squared one-step prediction residual (`tau_residual`), read
  as logarithms: slow motion's members differ in how much acceleration they report over seconds, which a
  window alone cannot see.
- **The gate.** Per DOF, an MLP over the standardised memory and the DOF's one-hot (and, if it was trained so,
  the memory's ages: how much of each time constant the poses so far fill, which a young memory's values alone
  do not say) gives softmax weights over the full members, one set for rates and one for accelerations. The
  recurrent gate (kind ``recurrent``) puts a GRU in the MLP's place, over a memory as short as the gate's own
  step (or the MLP's own): what it remembers beyond that, it learned. A member
  whose window is not yet full has weight 0; before the shortest is full a causal Savitzky-Golay fit over every
  pose so far stands in.
- **The correction** (optional). Per DOF, an MLP over the last C poses (offsets from the newest) and the gated
  rate and acceleration adds to both, from the C-th pose on: what no linear member can do, such as
  point-to-point's move starts and stops, which no window of fixed length fits.

State is O(1): a ring of the longest member's window and the memories. :meth:`RateGate.apply` runs the same
compiled step as :meth:`RateGate.stepper` over every sample. Torch-free: the gate is trained elsewhere
(:mod:`stewart.training.rate_gate`) and stored here as arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import ClassVar

import numpy as np

from stewart.core._jit import rate_gate as jit
from stewart.core.errors import CorruptFileError
from stewart.core.npz import read_npz, write_npz
from stewart.core.parallel import run_rows
from stewart.core.sensors import savgol_weights

FORMAT = "rate_gate/1"
STARTUP_ORDER = 2  # the Savitzky-Golay fit before the shortest member is full

GATES = {
    "memory": ("mean", "std", "w1", "b1", "w2", "b2", "w3", "b3"),  # an MLP over the fixed memory
    "recurrent": ("mean", "std", "wi", "wh", "bi", "bh", "w3", "b3"),  # a GRU over the short one
}
BODY = ("w1", "b1", "w2", "b2", "wi", "wh", "bi", "bh")  # the compiled gate's body arrays: a kind's others empty
CORRECTION = ("c_mean", "c_std", "c_w1", "c_b1", "c_w2", "c_b2", "c_w3", "c_b3", "c_scale")  # empty: none
WIDE = ("c_mean", "c_std", "c_w1", "c_w2", "c_w3", "c_scale")  # the correction's 2-D arrays
OWN_META = ("format", "kind", "dt", "window", "tau_accel", "tau_residual", "members", "gate_every", "growing")


def decays(taus: Sequence[float], dt: float) -> np.ndarray:
    """Per-step decay exp(-dt / τ) (A,) of exponentially weighted means with time constants `taus` (s)."""
    return np.exp(-dt / np.asarray(taus, dtype=np.float64))


def savgol_taps(window: int, order: int, dt: float) -> np.ndarray:
    """A Savitzky-Golay member's taps (2, 6, W): the degree-`order` fit's rate and acceleration at the newest of
    `window` samples, every DOF alike."""
    return np.stack([np.tile(savgol_weights(window, order, deriv, dt), (6, 1)) for deriv in (1, 2)])


def savgol_growth(width: int, order: int, dt: float, ready: int) -> np.ndarray:
    """A growing Savitzky-Golay member's table (width, 2, 6, width): row c - 1 the degree-`order` fit over the
    first c poses, from `ready` poses on (zero before)."""
    growth = np.zeros((width, 2, 6, width))
    for c in range(ready, width):
        for o, deriv in enumerate((1, 2)):
            growth[c - 1, o, :, :c] = savgol_weights(c, order, deriv, dt)
    return growth


def startup_weights(width: int, dt: float) -> np.ndarray:
    """(width, 2, width): row c, the rate and acceleration weights at the newest of the first c + 1 poses (a
    degree-STARTUP_ORDER Savitzky-Golay fit, zero until it has STARTUP_ORDER + 1 poses), oldest first."""
    table = np.zeros((width, 2, width))
    for c in range(STARTUP_ORDER, width):
        for o, deriv in enumerate((1, 2)):
            table[c, o, : c + 1] = savgol_weights(c + 1, STARTUP_ORDER, deriv, dt)
    return table


@dataclass(frozen=True, eq=False)
class RateGate:
    """The bank, its memory and the gate (module docstring), at sample interval `dt` s.

    lengths (K,) each member's window; taps (2, 6, sum L) its rate then acceleration weights, members one after
    another, oldest sample first; `members` their names (``family/L``). The gate: `mean`, `std` (6, K·S) standardise
    each DOF's features, S = len(tau_accel) + len(tau_residual); w1 (H, K·S + 6 + A), b1 (H,), w2 (H, H), b2 (H,),
    w3 (2K, H), b3 (2K,) its SiLU layers and its rate then acceleration logits; or, for a recurrent gate, wi
    (3H, K·S + 6 + A), wh (3H, H), bi, bh (3H,) a GRU cell (torch.nn.GRU's layout) in the SiLU layers' place;
    A (:attr:`ages`) is S for a gate that reads the memory's ages after the DOF's one-hot, else 0.
    The correction, if the gate holds one (:data:`CORRECTION`): c_mean, c_std (6, C + 1) standardise each DOF's
    C - 1 older poses' offsets from the newest (oldest first), its gated rate and acceleration; c_w1 (G, C + 7),
    c_b1 (G,), c_w2 (G, G), c_b2 (G,) two SiLU layers over them and the DOF's one-hot; c_w3 (2, G), c_b3 (2,)
    the rate and acceleration it adds, in units of c_scale (2, 6).
    Each of `growing` (member, degree, ready) names a Savitzky-Golay member that estimates before it is full
    too, from `ready` poses on, by the fit of that degree over every pose so far (:attr:`growth`)."""

    dt: float
    lengths: np.ndarray
    taps: np.ndarray
    tau_accel: tuple[float, ...]
    tau_residual: tuple[float, ...]
    members: tuple[str, ...]
    gate: dict[str, np.ndarray] = field(repr=False)
    gate_every: int = 1
    growing: tuple[tuple[int, int, int], ...] = ()
    meta: dict[str, object] = field(default_factory=dict, repr=False)

    kind: ClassVar[str] = "rate_gate"

    def __post_init__(self) -> None:
        check_gate(self)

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
    def gate_kind(self) -> str:
        """``recurrent`` for a GRU gate, ``memory`` for the MLP over the fixed memory (:data:`GATES`)."""
        return "recurrent" if "wh" in self.gate else "memory"

    @property
    def n_stats(self) -> int:
        return len(self.tau_accel) + len(self.tau_residual)

    @property
    def ages(self) -> int:
        """The memory's ages the gate reads beside it (S: each time constant's 1 - decay^count, how much of it the
        poses so far fill), or 0 for a gate that reads the memory alone: what its first layer's width says."""
        first = self.gate["wi" if self.gate_kind == "recurrent" else "w1"]
        return first.shape[1] - len(self.lengths) * self.n_stats - 6

    @property
    def correction_window(self) -> int:
        """The poses the correction reads (C), 0 without one."""
        return self.gate["c_mean"].shape[1] - 1 if "c_w1" in self.gate else 0

    def bank_features(self, poses: np.ndarray, every: int = 1, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The members' estimates (N, S, K, 2, 6) and raw memory features (N, S, 6, K, stats) of pose sequences
        (N, T, 6) at every `every`-th pose from step `first` on: what the gate reads, for training it."""
        return self._bank(poses, every, first, memory=True)

    def bank_estimates(self, poses: np.ndarray, every: int = 1, first: int = 0) -> np.ndarray:
        """The members' estimates (N, S, K, 2, 6) alone, as :meth:`bank_features` gives them, without holding the
        memory features (6 · stats times their size) that scoring the members does not read."""
        return self._bank(poses, every, first, memory=False)[0]

    def _bank(self, poses: np.ndarray, every: int, first: int, memory: bool) -> tuple[np.ndarray, np.ndarray]:
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        slots = sum(1 for t in range(first, poses.shape[1]) if (t + 1) % every == 0)
        k = len(self.lengths)
        estimates = np.empty((len(poses), slots, k, 2, 6))
        features = np.empty((len(poses), slots if memory else 0, 6, k, self.n_stats))
        run_rows(jit.bank_features, (poses, estimates, features), *self.bank_arrays(),
                 decays(self.tau_accel, self.dt), decays(self.tau_residual, self.dt), every, first,
                 min_rows=8)  # fmt: skip
        return estimates, features

    def bank_arrays(self) -> tuple[object, ...]:
        """What the compiled step reads of the bank: dt, lengths, ready, grow, growth, starts, taps, tap sums."""
        return (self.dt, self.lengths, self.ready, self.grow, self.growth, self.starts, self.step_taps, self.tap_sums)

    @cached_property
    def step_taps(self) -> np.ndarray:
        """The taps as the compiled step reads them: float32 where that holds them exactly (a trained bank's are
        stored so), which halves what a step streams from memory and changes no product; else float64."""
        narrow = self.taps.astype(np.float32)
        return narrow if np.array_equal(narrow, self.taps) else self.taps

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (…, T, 6) of pose sequences (…, T, 6), causally, each from a fresh state."""
        flat = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, *poses.shape[-2:])
        out = np.empty((*flat.shape[:2], 2, 6))
        run_rows(self._run_fresh, (flat, out), min_rows=1)  # a sequence is thousands of steps: a thread's worth
        out = out.reshape(*poses.shape[:-1], 2, 6)
        return out[..., 0, :], out[..., 1, :]

    def _run_fresh(self, sequences: np.ndarray, out: np.ndarray) -> None:
        """Each of pose sequences (N, T, 6) through a stepper of its own into `out` (N, T, 2, 6); the compiled step
        releases the GIL, so :func:`run_rows` can give threads a share of the rows each."""
        for sequence, into in zip(sequences, out, strict=True):
            self.stepper().run(sequence, into)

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
            "tau_accel": list(self.tau_accel),
            "tau_residual": list(self.tau_residual),
            "members": list(self.members),
            "gate_every": self.gate_every,
            "growing": [list(entry) for entry in self.growing],
        }
        # float32 on disk: a tap's rounding moves an estimate by about 1e-7 of its value, and the file is a quarter
        arrays = {"lengths": self.lengths, "taps": self.taps.astype(np.float32)}
        kept = GATES[self.gate_kind] + (CORRECTION if self.correction_window else ())
        arrays |= {f"gate/{k}": self.gate[k].astype(np.float32) for k in kept}
        write_npz(path, arrays, {**self.meta, **meta, **own})
        return path

    @classmethod
    def read(cls, path: Path) -> RateGate:
        """What :meth:`save` wrote; CorruptFileError naming `path` if it holds something else or is damaged."""
        arrays, meta = read_npz(path)
        if meta.get("format") != FORMAT:
            raise CorruptFileError(f"{path} is not a saved rate estimator ({FORMAT})")
        try:
            return cls(
                dt=float(meta["dt"]),
                lengths=arrays["lengths"].astype(np.int64),
                taps=arrays["taps"].astype(np.float64),
                tau_accel=tuple(meta["tau_accel"]),
                tau_residual=tuple(meta["tau_residual"]),
                members=tuple(meta["members"]),
                gate={
                    k.removeprefix("gate/"): v.astype(np.float64) for k, v in arrays.items() if k.startswith("gate/")
                },
                gate_every=int(meta["gate_every"]),
                growing=tuple(tuple(int(v) for v in entry) for entry in meta["growing"]),
                meta={k: v for k, v in meta.items() if k not in OWN_META},
            )
        except (KeyError, ValueError) as error:
            raise CorruptFileError(f"{path}: {type(error).__name__}: {error}") from error


def check_gate(estimator: RateGate) -> None:
    """ValueError naming the array that is missing or whose shape does not fit the bank."""
    k, stats, kind = len(estimator.lengths), estimator.n_stats, estimator.gate_kind
    missing = [name for name in GATES[kind] if name not in estimator.gate]
    if missing:
        raise ValueError(f"rate estimator: the {kind} gate has no {', '.join(missing)}")
    recurrent = kind == "recurrent"
    hidden = estimator.gate["bh"].shape[0] // 3 if recurrent else estimator.gate["b1"].shape[0]
    if estimator.ages not in (0, stats):
        raise ValueError(
            f"rate estimator: the gate's first layer reads {estimator.ages + k * stats + 6} inputs: {k * stats} memory"
            f" features and 6 for the DOF, then {stats} ages or none"
        )
    inputs = k * stats + 6 + estimator.ages
    expected = {"taps": (2, 6, int(estimator.lengths.sum())), "mean": (6, k * stats), "std": (6, k * stats)}
    if recurrent:
        expected |= {"wi": (3 * hidden, inputs), "wh": (3 * hidden, hidden), "bi": (3 * hidden,)}
    else:
        expected |= {"w1": (hidden, inputs), "w2": (hidden, hidden), "b2": (hidden,)}
    expected |= {"w3": (2 * k, hidden), "b3": (2 * k,)}
    arrays = {"taps": estimator.taps, **estimator.gate}
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            raise ValueError(f"rate estimator: {name} has shape {arrays[name].shape}, expected {shape}")
    if len(estimator.members) != k:
        raise ValueError(f"rate estimator: {len(estimator.members)} member names for {k} members")
    if recurrent and estimator.ready.min() % estimator.gate_every:
        raise ValueError(  # the gate's first step must be a regular one, as its training sequences begin there
            f"rate estimator: a recurrent gate steps every {estimator.gate_every} poses, so its first member must be"
            f" ready at a multiple of that, not at {estimator.ready.min()}"
        )
    check_correction(estimator)
    for member, order, ready in estimator.growing:
        if not (0 <= member < k and order + 1 < ready < estimator.lengths[member]):
            raise ValueError(
                f"rate estimator: growing member {member} (degree {order}, from {ready} poses) must be one of the"
                f" {k} members, start after degree + 1 poses and before its window is full"
            )


def check_correction(estimator: RateGate) -> None:
    """ValueError naming the correction's array that is missing or misshapen, or a window the ring cannot hold."""
    present = [name for name in CORRECTION if name in estimator.gate]
    if not present:
        return
    if len(present) < len(CORRECTION):
        raise ValueError(f"rate estimator: the correction has no {', '.join(sorted(set(CORRECTION) - set(present)))}")
    window, hidden = estimator.correction_window, estimator.gate["c_b1"].shape[0]
    if not 2 <= window <= estimator.window:
        raise ValueError(
            f"rate estimator: the correction reads {window} poses; it needs 2 to the longest member's"
            f" {estimator.window}"
        )
    expected = {"c_mean": (6, window + 1), "c_std": (6, window + 1), "c_w1": (hidden, window + 7), "c_b1": (hidden,)}
    expected |= {"c_w2": (hidden, hidden), "c_b2": (hidden,), "c_w3": (2, hidden), "c_b3": (2,), "c_scale": (2, 6)}
    for name, shape in expected.items():
        if estimator.gate[name].shape != shape:
            raise ValueError(f"rate estimator: {name} has shape {estimator.gate[name].shape}, expected {shape}")


@dataclass
class RateGateStepper:
    """The estimator's state: the ring of the last poses, each member's memories and last estimates, a recurrent
    gate's hidden state per DOF, and the gate's last weights."""

    estimator: RateGate
    state: tuple[np.ndarray, ...] = field(init=False)

    def __post_init__(self) -> None:
        e = self.estimator
        k, a, r = len(e.lengths), len(e.tau_accel), len(e.tau_residual)
        self.state = (
            np.zeros((6, 2 * e.window)),
            np.zeros(2, np.int64),
            np.zeros((k, 6, a)),
            np.zeros((k, a)),
            np.zeros((k, 6, r)),
            np.zeros((k, r)),
            np.zeros((k, 3, 6)),
            np.zeros((6, e.gate["wh"].shape[1] if e.gate_kind == "recurrent" else 0)),
            np.zeros((2, 6, k)),
        )
        body = {name: e.gate.get(name, np.zeros((0, 0) if name.startswith("w") else 0)) for name in BODY}
        self._constants = (
            *e.bank_arrays(),
            decays(e.tau_accel, e.dt),
            decays(e.tau_residual, e.dt),
            e.gate_every,
            startup_weights(int(e.ready.min()), e.dt),
            e.gate["mean"],
            e.gate["std"],
            *body.values(),
            e.gate["w3"],
            e.gate["b3"],
            *(e.gate.get(name, np.zeros((0,) * (2 if name in WIDE else 1))) for name in CORRECTION),
        )
        self._out = np.empty((1, 2, 6))

    @property
    def count(self) -> int:
        """Poses pushed so far."""
        return int(self.state[1][0])

    @property
    def warming_up(self) -> bool:
        """Whether the last estimate came before the longest member was full (fewer than W poses so far)."""
        return self.count < self.estimator.window

    def run(self, poses: np.ndarray, out: np.ndarray) -> None:
        """Push consecutive poses (T, 6); rate and acceleration (T, 2, 6) into `out`."""
        jit.run(poses, *self._constants, *self.state, out)

    def push(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The newest pose (6,) -> rate, acceleration (6,) at it."""
        self.run(np.ascontiguousarray(pose, dtype=np.float64).reshape(1, 6), self._out)
        return self._out[0, 0].copy(), self._out[0, 1].copy()
